"""The rows of a sweep's report, one per run (its grid values, cost and measured error),
and their grouping by grid values: shared by the work-precision report
(``work_precision``) and its rate figures (``rate_curves``)."""
from __future__ import annotations

#: grid keys the report treats apart: resolution (convergence) and resistivity (rate curves)
N_SIDE = "InitialConditions:n_side"
ETA = "MHD:resistive_eta"


def group_rows(rows, grid, drop) -> dict[tuple, list]:
    """Rows grouped by the grid values other than the keys in ``drop``; each key is a
    tuple of (grid key, value) pairs."""
    keys = [k for k in grid if k not in drop]
    groups: dict[tuple, list] = {}
    for r in rows:
        groups.setdefault(tuple((k, r[k]) for k in keys), []).append(r)
    return groups


def group_label(key) -> str:
    """A legend or report label for a group key of ``group_rows``."""
    return ", ".join(f"{k.split(':')[-1]} = {v:g}" if isinstance(v, (int, float))
                     else f"{k.split(':')[-1]} = {v}" for k, v in key) or "all runs"
