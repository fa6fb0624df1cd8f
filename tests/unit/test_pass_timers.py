"""Per-pass wall timers: exclusive, so the per-rank wall columns add up to the timed time."""
import time

from cosmo_spmhd.engine import PassTimers


def test_nested_passes_are_counted_once():
    timers = PassTimers()
    t0 = time.perf_counter()
    with timers("force"):
        time.sleep(0.01)
        with timers("induction"):
            time.sleep(0.01)
            with timers("ghosts"):
                time.sleep(0.1)
        with timers("gravity"):
            time.sleep(0.1)
    total = time.perf_counter() - t0
    assert set(timers) == {"force", "induction", "ghosts", "gravity"}
    assert abs(sum(timers.values()) - total) < 1e-3
    # Each entry holds its own sleep, not its children's (inclusive: >= 0.22 and >= 0.11).
    assert 0.01 <= timers["force"] < 0.1
    assert 0.01 <= timers["induction"] < 0.1
    assert timers["ghosts"] >= 0.1 and timers["gravity"] >= 0.1
