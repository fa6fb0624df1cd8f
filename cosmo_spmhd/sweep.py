"""Resumable sweeps of runs: each run is one ``cosmo-spmhd run`` subprocess.

A finished run (a ``DONE`` file beside its statistics) is never redone; an interrupted
one restarts from its last snapshot; a run that another live sweep process holds (its
``RUNNING`` file) is skipped, so two sweeps sharing run directories never write the same
snapshots. A finished run is also archived beside the report (``REPORT/runs/NAME``: its
``DONE``, run record and gzipped statistics, ~0.1 MB, no snapshots), so a report and the
skipping of finished runs survive the loss of the output directories: the archive can be
committed, the outputs cannot. Runs go through a small pool, each with a fixed
numba thread count (and ``mpiexec -n ranks`` when a run asks for more than one rank), so
that single-threaded runs share the cores of a small machine.

Sweep files (``cosmo-spmhd report SWEEP.toml``)::

    [Sweep]
    scene = "roberts_beltrami.toml"        # relative to the sweep file
    output = "output/wp_eta0.15"           # run directories (relative to the sweep file)
    report = "results/wp_eta0.15"          # the report folder
    error = "growth_rate"                  # what to measure: see ERROR_MEASURES
    set = ["MHD:resistive_eta=0.15"]       # overrides shared by every run
    workers = 2                            # runs at once
    threads = 1                            # numba threads per run (per rank)
    levels = [0.1, 0.03, 0.01]             # relative errors whose cost the report states

    [Grid]                                 # the cartesian product of these lists
    "InitialConditions:n_side" = [16, 24, 32]
    "SPH:CFL_condition" = [0.1, 0.2]
    ranks = [1]
"""
from __future__ import annotations

import gzip
import itertools
import os
import shutil
import socket
import subprocess
import threading
import sys
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from .run_control import EXIT_RESTARTABLE

#: error measures the report knows (analysis.work_precision implements them)
ERROR_MEASURES = ("growth_rate", "growth_rate_and_frequency", "divergence")
_SWEEP_KEYS = {"scene": str, "output": str, "report": str, "error": str, "set": list,
               "workers": int, "threads": int, "levels": list}
_REQUIRED = ("scene", "output", "report", "error")


class SweepError(ValueError):
    pass


@dataclass
class Run:
    name: str
    scene: Path
    overrides: list[str] = field(default_factory=list)
    ranks: int = 1
    values: dict = field(default_factory=dict)  # the grid values that define this run

    def output(self, root: Path) -> Path:
        return Path(root) / self.name


def last_restart_point(out: Path) -> Path | None:
    """The latest restart point: the last snapshot, or the restart file a stopped run
    (signal, wall-clock limit) wrote after it."""
    snaps = sorted(out.glob("snapshot_*.hdf5"))
    last = snaps[-1] if snaps else None
    restart = out / "restart.hdf5"
    if restart.exists():
        from .io.snapshot import snapshot_step

        if last is None or snapshot_step(restart) > snapshot_step(last):
            return restart
    return last


def _mpiexec() -> str:
    # The mpich wheel installs mpiexec beside the interpreter of the virtual environment.
    here = Path(sys.executable).parent / "mpiexec"
    found = str(here) if here.exists() else shutil.which("mpiexec")
    if not found:
        raise SweepError("a run asks for ranks > 1 but no mpiexec was found (pip install mpich)")
    return found


LOCK = "RUNNING"
#: a lock written on another host counts as abandoned when its run has been silent this long
STALE_LOCK_SECONDS = 900.0


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _take_lock(out: Path) -> bool:
    """Claim a run directory for this process: OUT/RUNNING holds the pid of the sweep that
    runs it. Two sweeps (or two sessions of one) that reach the same run would write the
    same snapshots; the second one skips it instead. A lock whose process is gone (a killed
    sweep, a session that ended) is taken over."""
    path = out / LOCK
    me = f"{os.getpid()} {socket.gethostname()}\n"
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid, host = path.read_text().split()[:2]
                if host == socket.gethostname():
                    stale = not _pid_alive(int(pid))
                else:
                    # No pid to check on another machine: a live run appends a progress
                    # line to run.log every few seconds.
                    log = out / "run.log"
                    newest = max(p.stat().st_mtime for p in (path, log) if p.exists())
                    stale = time.time() - newest > STALE_LOCK_SECONDS
            except (OSError, ValueError):
                stale = True
            if not stale:
                return False
            path.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w") as fh:
            fh.write(me)
        return True
    return False


def archive_run(out: Path, dest: Path) -> Path:
    """Copy what a report reads of a finished run (DONE, run record, statistics gzipped)
    to ``dest``; every file lands whole (written beside, then renamed), DONE last."""
    from .run_record import RECORD

    out, dest = Path(out), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    stats = out / "statistics.txt"
    tmp = dest / "statistics.txt.gz.tmp"
    # No name or time in the gzip header: the same run archived for several reports is
    # byte-identical, so the repository stores it once.
    with open(stats, "rb") as src, open(tmp, "wb") as raw, \
            gzip.GzipFile(filename="", mode="wb", fileobj=raw, compresslevel=9, mtime=0) as dst:
        shutil.copyfileobj(src, dst)
    os.replace(tmp, dest / "statistics.txt.gz")
    for name in (RECORD, "DONE"):
        if (out / name).exists():
            shutil.copyfile(out / name, dest / (name + ".tmp"))
            os.replace(dest / (name + ".tmp"), dest / name)
    return dest


class SweepProgress:
    """Where a sweep stands: runs finished out of all, and the time left estimated from the
    runs this call has finished (mean wall time x runs left / workers)."""

    def __init__(self, runs: list[Run], root: Path, archive: Path | None = None,
                 workers: int = 1, log=print):
        self.total = len(runs)
        self.finished = sum(1 for r in runs if _is_finished(r, root, archive))
        self.workers = max(1, workers)
        self.walls: list[float] = []
        self._log = log
        self._lock = threading.Lock()

    def run_done(self, wall: float) -> None:
        with self._lock:
            self.finished += 1
            self.walls.append(wall)

    def log(self, message: str) -> None:
        with self._lock:
            left = self.total - self.finished
            eta = ""
            if self.walls and left:
                eta = f", about {sum(self.walls) / len(self.walls) * left / self.workers / 3600:.2f} h left"
            self._log(f"[{self.finished}/{self.total} runs done{eta}] {message}")


def _is_finished(run: Run, root: Path, archive: Path | None) -> bool:
    return (run.output(root) / "DONE").exists() or (
        archive is not None and (Path(archive) / run.name / "DONE").exists())


def execute(run: Run, root: Path, threads: int = 1, log=print, archive: Path | None = None,
            progress: SweepProgress | None = None) -> Path:
    """Run ``run`` to its end under ``root`` (restarting it from its last snapshot or
    restart file), unless it has finished or another sweep holds it; archive it when done."""
    if progress is not None:
        log = progress.log
    out = run.output(root)
    done = out / "DONE"
    kept = None if archive is None else Path(archive) / run.name
    if kept is not None and (kept / "DONE").exists():
        return kept
    if done.exists():
        return out if kept is None else _keep(out, kept)
    out.mkdir(parents=True, exist_ok=True)
    if not _take_lock(out):
        log(f"[{run.name}] skipped: another sweep is running it ({(out / LOCK).read_text().strip()})")
        return out
    try:
        _execute_locked(run, out, threads, log, progress)
    finally:
        (out / LOCK).unlink(missing_ok=True)
    if kept is not None:
        _keep(out, kept)
    return out


def _execute_locked(run: Run, out: Path, threads: int, log, progress=None) -> Path:
    done = out / "DONE"
    cmd = [sys.executable, "-m", "cosmo_spmhd.cli", "run", str(run.scene), "--output-dir", str(out),
           "--threads", str(threads)]
    if run.ranks > 1:
        cmd = [_mpiexec(), "-n", str(run.ranks)] + cmd
    for o in run.overrides:
        cmd += ["--set", o]
    snap = last_restart_point(out)
    if snap is not None:
        cmd += ["--restart", str(snap)]
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    t0 = time.perf_counter()
    log(f"[{run.name}] start{' (restart from ' + snap.name + ')' if snap else ''}")
    with open(out / "run.log", "a") as fh:
        rc = subprocess.call(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env)
    wall = time.perf_counter() - t0
    if rc == EXIT_RESTARTABLE:
        # Stopped cleanly before its end (signal, wall-clock limit): the next call restarts it.
        log(f"[{run.name}] interrupted after {wall:.0f} s; state in its restart file")
        return out
    if rc != 0:
        # A run that stopped itself (NaN, runaway step) is a result, not a crash of the sweep:
        # the report lists it as unstable. It is retried on the next call.
        (out / "FAILED").write_text(f"exit {rc}\n")
        log(f"[{run.name}] FAILED (exit {rc}) after {wall:.0f} s; see {out / 'run.log'}")
        return out
    (out / "FAILED").unlink(missing_ok=True)
    done.write_text(f"{wall:.1f}\n")
    if progress is not None:
        progress.run_done(wall)
    log(f"[{run.name}] done in {wall:.0f} s")
    return out


def _keep(out: Path, kept: Path) -> Path:
    """Archive the run at ``out`` into ``kept`` if it has finished and is not archived yet."""
    if (out / "DONE").exists() and not (kept / "DONE").exists():
        archive_run(out, kept)
    return kept


def finished_dir(run: Run, root: Path, archive: Path) -> Path:
    """The run's output directory, or its archived copy once the output is gone."""
    out, kept = run.output(root), Path(archive) / run.name
    if not (out / "DONE").exists() and (kept / "DONE").exists():
        return kept
    return out


def execute_all(runs: list[Run], root: Path, workers: int = 2, threads: int = 1,
                archive: Path | None = None) -> list[Path]:
    progress = SweepProgress(runs, root, archive, workers)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda r: execute(r, root, threads, archive=archive,
                                               progress=progress), runs))


def wall_seconds(out: Path) -> float:
    """Wall time of the finished run: the sum over its invocations (run_info.json), or
    the DONE file of runs older than those records; NaN if unfinished."""
    from .run_record import run_cost

    cost = run_cost(out)["wall_s"]
    if cost == cost:
        return cost
    try:
        return float((Path(out) / "DONE").read_text().split()[0])
    except (FileNotFoundError, ValueError, IndexError):
        return float("nan")


@dataclass
class Sweep:
    path: Path
    scene: Path
    output: Path
    report: Path
    error: str
    overrides: list[str]
    workers: int
    threads: int
    levels: list[float]
    grid: dict[str, list]

    @property
    def archive(self) -> Path:
        """Where finished runs are kept for the report (see the module docstring)."""
        return self.report / "runs"

    def run_dir(self, run: Run) -> Path:
        return finished_dir(run, self.output, self.archive)

    def archive_finished(self) -> None:
        """Archive every finished run not archived yet (runs finished by an older sweep)."""
        for run in self.runs():
            _keep(run.output(self.output), self.archive / run.name)

    def runs(self) -> list[Run]:
        keys = list(self.grid)
        out = []
        for combo in itertools.product(*(self.grid[k] for k in keys)):
            values = dict(zip(keys, combo))
            ranks = int(values.get("ranks", 1))
            over = list(self.overrides) + [f"{k}={v}" for k, v in values.items() if k != "ranks"]
            name = "_".join(f"{k.split(':')[-1]}{v:g}" if isinstance(v, (int, float))
                            else f"{k.split(':')[-1]}-{v}" for k, v in values.items()) or "run"
            out.append(Run(name, self.scene, over, ranks=ranks, values=values))
        return out


def load_sweep(path) -> Sweep:
    """Read and validate a sweep file; every problem is named before any run starts."""
    from .config import SceneError, load_scene

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as err:
        raise SweepError(f"sweep file {path}: cannot read it ({err})") from None
    except tomllib.TOMLDecodeError as err:
        raise SweepError(f"sweep file {path}: invalid TOML ({err})") from None
    problems = []
    extra = sorted(set(data) - {"Sweep", "Grid"})
    if extra:
        problems.append(f"unknown section(s) {extra}; allowed: [Sweep], [Grid]")
    sw = data.get("Sweep", {})
    for k, v in sw.items():
        if k not in _SWEEP_KEYS:
            problems.append(f"[Sweep] {k} = {v!r}: unknown key; allowed: {sorted(_SWEEP_KEYS)}")
        elif not isinstance(v, _SWEEP_KEYS[k]) or isinstance(v, bool):
            problems.append(f"[Sweep] {k} = {v!r}: must be a {_SWEEP_KEYS[k].__name__}")
    for k in _REQUIRED:
        if k not in sw:
            problems.append(f"[Sweep] {k}: missing (required: {', '.join(_REQUIRED)})")
    if isinstance(sw.get("error"), str) and sw["error"] not in ERROR_MEASURES:
        problems.append(f"[Sweep] error = {sw['error']!r}: allowed: {', '.join(ERROR_MEASURES)}")
    for k in ("workers", "threads"):
        if isinstance(sw.get(k), int) and sw[k] < 1:
            problems.append(f"[Sweep] {k} = {sw[k]}: must be >= 1")
    levels = sw.get("levels", [0.1, 0.03, 0.01])
    if isinstance(levels, list) and not all(isinstance(x, (int, float)) and 0 < x < 1
                                            for x in levels):
        problems.append(f"[Sweep] levels = {levels!r}: relative errors in (0, 1)")
    grid = data.get("Grid", {})
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            problems.append(f"[Grid] {k!r} = {v!r}: must be a non-empty list of values")
        elif k == "ranks" and not all(isinstance(r, int) and r >= 1 for r in v):
            problems.append(f"[Grid] ranks = {v!r}: positive integers")
        elif k != "ranks" and ":" not in k:
            problems.append(f"[Grid] {k!r}: a grid key is 'Section:key' or 'ranks'")
    if problems:
        raise SweepError(f"invalid sweep file {path}:\n" + "\n".join("  " + p for p in problems))
    scene = (path.parent / sw["scene"]).resolve()
    sweep = Sweep(path=path, scene=scene, output=(path.parent / sw["output"]).resolve(),
                  report=(path.parent / sw["report"]).resolve(), error=sw["error"],
                  overrides=[str(x) for x in sw.get("set", [])], workers=sw.get("workers", 1),
                  threads=sw.get("threads", 1), levels=[float(x) for x in levels], grid=grid)
    # Every run's scene must be valid before the first one starts.
    for run in sweep.runs():
        try:
            load_scene(scene, overrides=run.overrides)
        except (SceneError, FileNotFoundError) as err:
            raise SweepError(f"sweep file {path}: run {run.name}: {err}") from None
    return sweep
