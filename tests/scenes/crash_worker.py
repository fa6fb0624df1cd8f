"""Run ``cosmo-spmhd`` with a fault injected, for tests/scenes/test_crash_safety.py:

    python -m tests.scenes.crash_worker [--kill-in-snapshot K] [--signal NAME --at-step S
                                        [--on-rank R]] -- run SCENE --output-dir OUT ...

``--kill-in-snapshot K``: rank 0 SIGKILLs itself in the middle of writing snapshot K
(after the first slice reached the temporary file), as a power cut or an OOM killer
would. ``--signal TERM|INT --at-step S``: rank R (default 0) sends itself the signal at
the end of step S, as a batch system or a person at the terminal would; the run must
stop cleanly. Everything after ``--`` goes to ``cosmo_spmhd.cli.main`` unchanged, and
the exit status is the CLI's.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path


def _kill_in_snapshot(index: int, rank: int) -> None:
    from cosmo_spmhd.io import snapshot

    original = snapshot.SnapshotWriter.write_slice

    def write_slice(self, *args, **kwargs):
        out = original(self, *args, **kwargs)
        if rank == 0 and Path(self.path).name.endswith(f"_{index:04d}.hdf5"):
            os.kill(os.getpid(), signal.SIGKILL)
        return out

    snapshot.SnapshotWriter.write_slice = write_slice


def _signal_at_step(name: str, step: int, on_rank: int, rank: int) -> None:
    from cosmo_spmhd.engine import Simulation

    original = Simulation.step
    signum = signal.Signals[f"SIG{name}"]

    def step_then_signal(self, *args, **kwargs):
        out = original(self, *args, **kwargs)
        if rank == on_rank and self.state.step == step:
            os.kill(os.getpid(), signum)
        return out

    Simulation.step = step_then_signal


def main(argv: list[str]) -> int:
    split = argv.index("--")
    p = argparse.ArgumentParser()
    p.add_argument("--kill-in-snapshot", type=int)
    p.add_argument("--signal", choices=("TERM", "INT"))
    p.add_argument("--at-step", type=int, default=1)
    p.add_argument("--on-rank", type=int, default=0)
    a = p.parse_args(argv[:split])
    from cosmo_spmhd.cli import main as cli_main
    from cosmo_spmhd.parallel.comm import world

    rank = world().rank
    if a.kill_in_snapshot is not None:
        _kill_in_snapshot(a.kill_in_snapshot, rank)
    if a.signal:
        _signal_at_step(a.signal, a.at_step, a.on_rank, rank)
    return cli_main(argv[split + 1:])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
