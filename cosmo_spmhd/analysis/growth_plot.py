"""The picture a person looks at after a kinematic run: ln B_rms(t) from statistics.txt,
the measured growth over the fit window and the exact rate drawn from the same start, so
that a wrong slope or a window on a transient shows at a glance."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def plot_growth(output_dir, window, gamma: float, exact: float | None, path=None,
                exact_label: str = "exact") -> Path:
    """Write ``OUTPUT_DIR/growth.png`` (or ``path``): ln B_rms against t, the window
    shaded, a line of slope ``gamma`` (the measurement) and one of slope ``exact``, both
    through ln B_rms at the window's start. Returns the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io.statistics import TIME_COLUMN, read_statistics

    table = read_statistics(os.path.join(os.fspath(output_dir), "statistics.txt"))
    t = np.asarray(table[TIME_COLUMN], dtype="f8")
    lnb = np.log(np.asarray(table["B_rms"], dtype="f8"))
    t0, t1 = window
    anchor = float(np.interp(t0, t, lnb))
    span = np.array([t0, t1])
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(t, lnb, color="k", lw=1.2, label="run")
    ax.axvspan(t0, t1, color="0.9", zorder=0, label=f"fit window [{t0:g}, {t1:g}]")
    ax.plot(span, anchor + gamma * (span - t0), color="C0", lw=2, ls="--",
            label=f"measured gamma = {gamma:.5f}")
    if exact is not None:
        ax.plot(span, anchor + exact * (span - t0), color="C3", lw=1.5, ls=":",
                label=f"{exact_label} = {exact:.5f}")
    ax.set_xlabel("t")
    ax.set_ylabel("ln B_rms")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    out = Path(path) if path is not None else Path(output_dir) / "growth.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
