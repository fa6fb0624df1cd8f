"""The active rows of a time-bin step as a store of their own (TimeBins:scheme = 'bins',
docs/time_bins.md section 6): copies of the rows' fields followed by their partners', with
the pair list cut to the rows (``time_bins.gather_rows``), so that the global step's passes
run over the rows alone and sum, row by row, what a pass over the whole store would sum.
When every particle is a row the set is the store itself (no copy, nothing to scatter)."""
from __future__ import annotations

import numpy as np

from .mhd.fields import INDUCTION_TERM_FIELDS
from .neighbours import PairList
from .particles import ParticleStore
from .time_bins import PAIR_LIST_FIELDS, PREDICTED, TIME_BIN_FIELDS, gather_rows

# Fields a pass never writes: the kicked state, the identity, the bins. The other fields'
# rows come back from an ActiveSet after its passes.
_KEPT = {"pos", "mass", "ids"} | {src for src, _ in PREDICTED} | \
    {dst for _, dst in PREDICTED} | {s.name for s in TIME_BIN_FIELDS + PAIR_LIST_FIELDS} | \
    {"grav_accel", "grav_mesh", "grav_short", "accel_hydro"}  # binned_gravity's, after the passes
# Fields only the rows of a pass write and no pass reads at a neighbour: the induction
# pass keeps its terms only when they have one row per row of the list.
_ROWS_ONLY = {s.name for s in INDUCTION_TERM_FIELDS}


class RowList:
    """Offsets and partners over an ActiveSet's members, rows first: what a pass reads of a
    pair list (``in_support`` is the pair list's own cut, so the rows match its bit for bit)."""

    def __init__(self, offsets: np.ndarray, nbr: np.ndarray):
        self.offsets, self.nbr = offsets, nbr

    @property
    def n_rows(self) -> int:
        return self.offsets.shape[0] - 1

    in_support = PairList.in_support


class ActiveSet:
    """The active rows of a store and their partners, as a store of their own (``store``: n =
    rows + partners, rows first; ``vel`` and ``u`` are the predicted values) and the pair
    list cut to the rows (``pairs``)."""

    def __init__(self, store: ParticleStore, pairs: PairList, rows: np.ndarray, names=None,
                 neighbours=None):
        """``neighbours``: the fields a pass or a per-particle update reads at a partner
        (default every field); the others are copied for the rows alone, as the global
        step's passes see them for the owned rows alone under MPI (``PassView``)."""
        self.rows = rows
        self._rows_only = set(_ROWS_ONLY)
        # Every particle a row (rows ascending, so the identity): gather_rows would return
        # the list itself, so the set is the store, read and written in place (no copy, and
        # nothing to scatter); vel and u still read the predicted values.
        self.identity = rows.size == store.n
        if self.identity:
            self.members = rows
            self.pairs = RowList(pairs.offsets[:store.n + 1], pairs.nbr)
            arrays = dict(store.arrays)
            for name in ("vel", "u"):
                if f"{name}_pred" in arrays:
                    arrays[name] = arrays[f"{name}_pred"]
            self.store = ParticleStore(n=store.n, specs=dict(store.specs), arrays=arrays)
            return
        self.members, offsets, nbr = gather_rows(pairs.offsets, pairs.nbr, rows, store.n)
        self.pairs = RowList(offsets, nbr)
        arrays = {}
        for name in (store.arrays if names is None else names):
            if neighbours is not None and name not in neighbours:
                self._rows_only.add(name)
            if name in self._rows_only:
                arrays[name] = store.arrays[name][rows]
            elif name in ("vel", "u") and f"{name}_pred" in store.arrays:
                arrays[name] = store.arrays[f"{name}_pred"][self.members]
            else:
                arrays[name] = store.arrays[name][self.members]
        self.store = ParticleStore(n=len(self.members), specs=dict(store.specs), arrays=arrays)

    @property
    def n_rows(self) -> int:
        return len(self.rows)

    def row_store(self) -> ParticleStore:
        """The rows alone, as views into ``store`` (a per-particle update writes through)."""
        n = self.n_rows
        return ParticleStore(n=n, specs=self.store.specs,
                             arrays={k: v[:n] for k, v in self.store.arrays.items()})

    def written_fields(self) -> list[str]:
        """Names of the fields a pass writes for the rows and a neighbour may read (every
        field but the kept ones and those with rows alone), sorted: what the time bins send
        to the ranks holding the rows as ghosts between two passes."""
        return sorted(k for k in self.store.arrays if k not in _KEPT and k not in self._rows_only)

    def support_rows(self, gamma: float, box: np.ndarray):
        return self.pairs.in_support(self.store.pos, gamma * self.store.h, box)

    def scatter(self, store: ParticleStore, names=None) -> None:
        """The rows' values of ``names`` (default: every field a pass writes) into ``store``."""
        n = self.n_rows
        for name in (self.store.arrays if names is None else names):
            if name in _KEPT:
                continue
            mine = self.store.arrays[name]
            if not self.identity:
                store.arrays[name][self.rows] = mine[:n]
            elif mine is not store.arrays[name]:  # a pass rebound the array
                store.arrays[name][...] = mine
