"""When a run stops early or writes a restart file: signals and the wall clock.

Batch systems send SIGTERM some time before they kill a job at its wall-clock limit,
and a person at a terminal presses Ctrl-C (SIGINT). Either only sets a flag here; the
engine looks at it between steps, writes a restart file and returns, so no step or
output is ever cut in half by the signal itself. A second SIGINT interrupts at once
(the first one has restored Python's default handler).

``Restarts:max_run_time`` stops a run before a step could take it past the limit: the
margin is twice the longest step or output write seen so far plus 2 % of the limit, since
on a shared machine one step can take longer than any before it. ``Restarts:delta_hours``
asks for a restart file at that wall-clock interval between snapshots.

No MPI here: every rank polls its own flags and the engine combines the answers with a
maximum over ranks, so all ranks stop (or write) at the same step even when the signal
reached only one of them.
"""
from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager

# Exit status of a run that stopped early but cleanly, its state in a restart file
# (SIGTERM/SIGINT, Restarts:max_run_time): sysexits' EX_TEMPFAIL, "try again later".
EXIT_RESTARTABLE = 75

# Answers of poll(), ordered so that the maximum over ranks is the strongest request.
CONTINUE, WRITE_RESTART, STOP_TIME_LIMIT, STOP_SIGNAL = 0, 1, 2, 3
STOP_REASONS = {STOP_TIME_LIMIT: "Restarts:max_run_time reached",
                STOP_SIGNAL: "signal received"}
_CAUGHT = (signal.SIGTERM, signal.SIGINT)
_SLACK = 0.02  # fraction of Restarts:max_run_time kept free beyond the step-based margin


class RunControl:
    def __init__(self, max_run_time_h: float = 0.0, delta_hours: float = 0.0,
                 wall_start: float | None = None):
        self.limit = 3600.0 * max_run_time_h if max_run_time_h > 0 else None
        self.every = 3600.0 * delta_hours if delta_hours > 0 else None
        self.wall_start = time.perf_counter() if wall_start is None else wall_start
        self._last_restart = self.wall_start
        self._longest = 0.0  # longest step or output write so far, seconds
        self.signal_name = ""

    @classmethod
    def from_scene(cls, scene, wall_start: float | None = None) -> "RunControl":
        r = scene["Restarts"]
        return cls(r.max_run_time, r.delta_hours, wall_start)

    def note_work(self, seconds: float) -> None:
        """A step or an output took ``seconds``: the time-limit margin grows to cover it."""
        self._longest = max(self._longest, seconds)

    def wrote_restart(self) -> None:
        self._last_restart = time.perf_counter()

    def poll(self) -> int:
        if self.signal_name:
            return STOP_SIGNAL
        now = time.perf_counter()
        if self.limit is not None and \
                now - self.wall_start + 2.0 * self._longest + _SLACK * self.limit >= self.limit:
            return STOP_TIME_LIMIT
        if self.every is not None and now - self._last_restart >= self.every:
            return WRITE_RESTART
        return CONTINUE

    @contextmanager
    def catching_signals(self):
        """SIGTERM and SIGINT set the stop flag while the block runs (main thread only:
        elsewhere Python cannot install handlers, and the caller's handling stays)."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        previous = {s: signal.getsignal(s) for s in _CAUGHT}

        def on_signal(signum, frame):
            self.signal_name = signal.Signals(signum).name
            if signum == signal.SIGINT:
                signal.signal(signal.SIGINT, signal.default_int_handler)

        for s in _CAUGHT:
            signal.signal(s, on_signal)
        try:
            yield
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
