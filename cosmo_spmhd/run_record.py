"""What a run cost: one record per invocation of ``cosmo-spmhd run`` in OUTPUT/run_info.json.

A run restarted from a snapshot is several invocations; its cost is their sum. Sweeps and
the work-precision report read these records instead of timing subprocesses themselves,
so that a restarted run is charged exactly once for every step it took.
"""
from __future__ import annotations

import json
import os
import resource
import time
from pathlib import Path

RECORD = "run_info.json"


def _peak_rss_mb() -> float:
    # ru_maxrss is in kilobytes on Linux.
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def record_invocation(out: Path, sim, *, wall: float, step_begin: int, restart) -> None:
    """Append this invocation (global over ranks) to OUTPUT/run_info.json, atomically."""
    c = sim.comm
    peak = c.max(_peak_rss_mb())
    peak_total = c.sum(_peak_rss_mb())
    n = c.sum(float(sim.n_local))
    wall = c.max(wall)
    if c.rank != 0:
        return
    import numba

    path = Path(out) / RECORD
    data = read_run_record(out) or {"invocations": []}
    data["invocations"].append({
        "finished": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "wall_s": wall, "step_begin": int(step_begin), "step_end": int(sim.state.step),
        "time_end": float(sim.state.time), "particles": int(n), "ranks": int(c.size),
        "threads": int(numba.get_num_threads()), "peak_rss_mb_max_rank": peak,
        "peak_rss_mb_all_ranks": peak_total, "restart": str(restart) if restart else None,
        "stopped": sim.state.stopped or None})
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def read_run_record(out) -> dict | None:
    try:
        return json.loads((Path(out) / RECORD).read_text())
    except FileNotFoundError:
        return None


def run_cost(out) -> dict:
    """Totals over the invocations: wall seconds, steps, particle-steps per second, peak MB."""
    rec = read_run_record(out)
    if not rec or not rec["invocations"]:
        return {"wall_s": float("nan"), "steps": 0, "particle_steps_per_s": float("nan"),
                "peak_rss_mb": float("nan"), "ranks": 0, "threads": 0}
    inv = rec["invocations"]
    wall = sum(i["wall_s"] for i in inv)
    steps = sum(i["step_end"] - i["step_begin"] for i in inv)
    psteps = sum((i["step_end"] - i["step_begin"]) * i["particles"] for i in inv)
    return {"wall_s": wall, "steps": steps,
            "particle_steps_per_s": psteps / wall if wall > 0 else float("nan"),
            "peak_rss_mb": max(i["peak_rss_mb_all_ranks"] for i in inv),
            "ranks": inv[-1]["ranks"], "threads": inv[-1]["threads"]}
