"""The slab domain of one rank: ownership, migration, and the ghost layer.

Local index space: the owned particles live in the ``ParticleStore`` (rows
``[0, n)``); the ghosts, copies of other ranks' particles, follow them in the
arrays a pass reads (``view``). Ghosts sit at their true wrapped positions, so the
periodic minimum image of the neighbour search treats them like any particle;
a particle is never a ghost of its own rank (the minimum image already covers its
periodic images there), and one copy serves both sides of a slab when the left
and the right neighbour are the same rank.

Ghost selection. At a pair-list build every particle j is sent to every other
rank r whose slab lies within max(Hb_max(r), Hb_j) of x_j along x (periodic), Hb
being the build radius (support times the Verlet skin) and Hb_max(r) the largest of
rank r's owned particles. Every pair the list can hold (r_ij < max(Hb_i, Hb_j)) then
has its partner on the rank. Ownership and the ghost set stay fixed until the next
build, and the list's validity test (the largest displacement and supports, reduced
over all ranks) covers the ghosts as well as the owned particles.

Migration happens at every pair-list build (not at every drift): between builds a
particle that crossed a slab edge stays with its rank, which is correct because the
ghost set of that rank was chosen, at the build, for every pair that can form before
the next one. Moving particles at every drift would renumber them and force a
rebuild of every list at every step. At a build the slabs are re-balanced first
when the work imbalance exceeds ``rebalance_threshold``.

Ghost refresh: each pass declares the fields it reads at neighbours
(``ghost_fields``); ``view`` sends exactly those before the pass runs. The reverse,
ghost values back to their owners (``lower_owned``), serves the time bins' wake-up of
neighbours, where a ghost woken on one rank wakes its owner.

A time-bin restart rebuilds the file's last pair list (engine ``restore_pair_list``): on
the slabs the file recorded (``restore_slabs``) the particles migrate by the positions of
that build (``migrate(x=...)``), which puts each back on the rank that wrote it, in its
store order, and the ghosts are selected by those positions (``select_ghosts(x=...)``) and
the build radii, as the build selected them.
"""
from __future__ import annotations

import numpy as np

from .slabs import Slabs, balanced_slabs, imbalance

# Fields every pair-list build needs of the ghosts: where they are, their build
# radii, and the IDs that order each row.
PAIR_LIST_FIELDS = ("pos", "h", "ids")


class PassView:
    """What a pass sees: owned+ghost arrays for the fields read at neighbours, the
    owned store arrays for the rest (which the pass writes)."""

    def __init__(self, store, extended: dict[str, np.ndarray], n_ghost: int):
        self.__dict__["_store"] = store
        self.__dict__["_extended"] = extended
        self.__dict__["n"] = store.n
        self.__dict__["n_ghost"] = n_ghost

    def __getattr__(self, name: str) -> np.ndarray:
        ext = self.__dict__["_extended"]
        if name in ext:
            return ext[name]
        return getattr(self.__dict__["_store"], name)

    def __setattr__(self, name: str, value) -> None:
        if name in self.__dict__["_extended"]:
            raise AttributeError(f"{name!r} includes ghosts in this view: a pass writes only "
                                 "owned fields")
        setattr(self.__dict__["_store"], name, value)


class SlabDomain:
    """Slab ownership along x for one rank of ``comm`` in a periodic box."""

    def __init__(self, comm, box: np.ndarray, rebalance_threshold: float = 0.1):
        if not rebalance_threshold > 0.0:
            raise ValueError(f"rebalance_threshold must be > 0, got {rebalance_threshold!r}")
        self.comm = comm
        self.box = np.asarray(box, dtype=np.float64)
        self.rebalance_threshold = float(rebalance_threshold)
        self.slabs = Slabs(np.linspace(0.0, float(self.box[0]), comm.size + 1))
        self.send_idx = [np.empty(0, dtype=np.int64)] * comm.size
        self.n_ghost = 0
        self.ghost: dict[str, np.ndarray] = {}
        self.ghost_counts = [0] * comm.size  # ghosts from each source rank, in rank order
        self.rebalances = 0
        self.migrated = 0  # particles that changed rank, summed over ranks and migrations
        self.lowered = 0  # owned values lowered by other ranks' ghost copies (lower_owned)

    # ------------------------------------------------------------- ownership
    def balance(self, store, weights: np.ndarray | None = None,
                x: np.ndarray | None = None) -> None:
        """New slab edges for equal work over the particles held now (any split); ``x``:
        the positions along x to balance (default the store's)."""
        w = np.ones(store.n) if weights is None else np.asarray(weights, dtype=np.float64)
        x = store.pos[:, 0] if x is None else x
        self.slabs = balanced_slabs(x, w, float(self.box[0]), self.comm)
        self.rebalances += 1

    def restore_slabs(self, edges) -> bool:
        """Take the slab edges a run recorded (a restart: the edges of its last build, so
        that every particle goes back to the rank that owned it). Edges of another rank
        count (or none) set nothing: returns False, and the caller balances afresh."""
        if edges is None:
            return False
        e = np.asarray(edges, dtype=np.float64).ravel()
        if e.size != self.comm.size + 1 or e[-1] != float(self.box[0]):
            return False
        self.slabs = Slabs(e)
        return True

    def work_imbalance(self, store, weights: np.ndarray | None = None) -> float:
        """Imbalance of the work per rank if every particle were with its slab owner."""
        w = np.ones(store.n) if weights is None else np.asarray(weights, dtype=np.float64)
        dest = self.slabs.owner(store.pos[:, 0])
        work = self.comm.sum(np.bincount(dest, weights=w, minlength=self.comm.size))
        return imbalance(work)

    def migrate(self, store, passengers: dict[str, np.ndarray] | None = None,
                weights: np.ndarray | None = None, rebalance: bool = True,
                x: np.ndarray | None = None):
        """Send every particle (all its fields, and its rows of the ``passengers``) to its
        slab's owner, re-balancing first when the imbalance exceeds the threshold.
        Returns the new store and passengers. Ghosts are dropped (select them anew).

        ``rebalance=False`` keeps the slab edges and the ghosts: for a second particle
        type (dark matter beside gas), whose particles follow the slabs the first sets,
        and for a restart on restored edges. ``x``: the positions along x that choose each
        owner (default the store's; a time-bin restart places its gas by the positions of
        the last pair-list build, where that build migrated it).

        Each rank receives its particles in the senders' rank order, each sender's in its
        row order: rows read from a file written rank after rank come back in the writer's
        order wherever the owners are the writer's."""
        passengers = dict(passengers or {})
        comm = self.comm
        if rebalance:
            self._drop_ghosts()
        if comm.size == 1:
            return store, passengers  # one slab: every particle stays where it is
        if rebalance and self.work_imbalance(store, weights) > self.rebalance_threshold:
            self.balance(store, weights)
        dest = self.slabs.owner(store.pos[:, 0] if x is None else x)
        self.migrated += int(comm.sum(int(np.count_nonzero(dest != comm.rank))))
        # The arrays travel in the order of their names, the same on every rank whatever
        # the order in which the fields or passengers were added.
        fields = sorted(store.arrays)
        riders = sorted(passengers)
        columns = [store.arrays[f] for f in fields] + [passengers[k] for k in riders]
        rows = [np.nonzero(dest == r)[0] for r in range(comm.size)]
        got = comm.alltoallv_groups([[c[idx] for c in columns] for idx in rows])
        parts = [dict(zip(fields, g)) for g in got]
        new = type(store).from_rows(store.specs.values(), parts)
        moved = {k: np.concatenate([g[len(fields) + j] for g in got])
                 for j, k in enumerate(riders)}
        return new, moved

    # ---------------------------------------------------------------- ghosts
    def _drop_ghosts(self) -> None:
        self.send_idx = [np.empty(0, dtype=np.int64)] * self.comm.size
        self.n_ghost = 0
        self.ghost = {}
        self.ghost_counts = [0] * self.comm.size

    def select_ghosts(self, store, Hb: np.ndarray, x: np.ndarray | None = None) -> None:
        """Choose which owned particles every other rank needs (see the module docstring)
        for build radii ``Hb`` of the owned particles, and send their PAIR_LIST_FIELDS.
        ``x``: the positions along x of the build (default the store's; a time-bin restart
        selects the layer of the file's last build from its recorded positions)."""
        comm = self.comm
        local_max = float(Hb.max()) if Hb.size else 0.0
        Hb_max = comm.gather(local_max)
        x = store.pos[:, 0] if x is None else x
        send = []
        for r in range(comm.size):
            if r == comm.rank:
                send.append(np.empty(0, dtype=np.int64))
                continue
            reach = np.maximum(Hb_max[r], Hb)
            send.append(np.nonzero(self.slabs.distance(x, r) < reach)[0])
        self.send_idx = send
        self.ghost = {}
        self.n_ghost = 0
        self.refresh(store, PAIR_LIST_FIELDS)

    def refresh(self, store, names) -> None:
        """Bring the ghosts' ``names`` fields up to date from their owners."""
        comm = self.comm
        names = tuple(names)
        if comm.size == 1:
            return
        send = [[store.arrays[n][idx] for n in names] for idx in self.send_idx]
        recv = comm.alltoallv_groups(send)
        for k, n in enumerate(names):
            self.ghost[n] = np.concatenate([part[k] for part in recv])
        if names:
            self.ghost_counts = [len(part[0]) for part in recv]
            self.n_ghost = sum(self.ghost_counts)

    def extend(self, name: str, owned: np.ndarray) -> np.ndarray:
        """Owned values followed by the ghosts' (as last refreshed) for field ``name``."""
        if self.n_ghost == 0:
            return owned
        return np.concatenate([owned, self.ghost[name]])

    def ghost_values(self, owned: np.ndarray) -> np.ndarray:
        """Rows of a per-particle array that is no store field (a stage of an integrator),
        owned ones followed by the ghosts', sent now in the ghost layer's order."""
        comm = self.comm
        if comm.size == 1:
            return owned
        recv = comm.alltoallv_arrays([owned[idx] for idx in self.send_idx])
        return np.concatenate([owned] + recv)

    def lower_owned(self, owned: np.ndarray, ghost: np.ndarray) -> int:
        """The reverse of a refresh, for a per-particle array that is no store field (the
        time bins' wake-up of neighbours): ``ghost`` holds a value per ghost (the ghost
        layer's order); every owner takes ``owned[i] = min(owned[i], any rank's value of
        its ghost copy of i)``, in place. Returns how many owned values went down."""
        comm = self.comm
        if comm.size == 1:
            return 0
        ends = np.cumsum([0] + list(self.ghost_counts))
        back = comm.alltoallv_arrays([ghost[ends[r]:ends[r + 1]] for r in range(comm.size)])
        before = owned.copy()
        for r, values in enumerate(back):
            idx = self.send_idx[r]
            if r != comm.rank and idx.size:
                np.minimum.at(owned, idx, values)
        n = int(np.count_nonzero(owned < before))
        self.lowered += n
        return n

    def view(self, store, names) -> PassView:
        """Refresh the ghosts' ``names`` and return the arrays a pass reads."""
        names = tuple(names)
        self.refresh(store, names)
        return PassView(store, {n: self.extend(n, store.arrays[n]) for n in names},
                        self.n_ghost)

    def ghost_ids(self) -> np.ndarray:
        return self.ghost.get("ids", np.empty(0, dtype=np.uint64))
