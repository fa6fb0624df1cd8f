"""Periodic cell grid and Verlet pair lists (numba).

Every pass of the code runs over a compressed pair list (CSR: ``offsets``,
``nbr``) that holds, for each owned particle i, every other particle j with
minimum-image distance r_ij < max(Hb_i, Hb_j), where Hb is the kernel support
widened by a skin. The same list serves gather terms (r < H_i) and symmetric
terms (r < max(H_i, H_j)), and stays valid while every particle satisfies
H_now + d + D <= Hb, with d its own displacement since the build and D the largest of
any particle (see ``PairList.support_limit``): any pair that can interact now was within
its build radius then.

Periodicity is handled one way everywhere: positions live in [0, L) and pair
separations use the minimum image, which is exact while supports stay below L/2.

Under MPI the positions are a rank's owned particles followed by its ghosts (at
their true wrapped positions, so the minimum image serves them unchanged); the list
has rows only for the first ``n_rows`` (owned) particles, whose partners range over
all. A pass sums over a row in list order, so that order must not depend on the rank
count: with ``ids`` the cells hold their particles in ID order and every particle scans
the cells in the same order relative to its own, on a grid fixed by global quantities
(``GridChoice``). A row is then the same sequence of IDs on any number of ranks, and
the sums, hence the results, are the same bitwise. (Sorting every row by ID after the
build gave the same guarantee at the cost of the whole neighbour search again.)
"""
from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np


# Search cells as a fraction of the mean build radius. Measured on a 32^3 glass (one
# process, alternating builds): 0.5, 0.6, 0.75 and 1.0 cost 1.15, 1.0, 1.03 and 1.4 times
# on one thread; finer cells pay for the per-cell bookkeeping, coarser ones for the
# candidates outside the sphere.
_CELL_FRACTION = 0.6
# ... but never so small that the largest radius reaches more than this many cells: where
# supports spread (a clustered cosmological box: largest / mean build radius 3.0 at z = 0.5,
# 2 x 64^3) every particle visits (2 reach + 1)^3 cells, most of them empty of partners.
# Builds of that box's list (1 process, 2 threads, medians of 3 alternating): cells of 0.6,
# 0.75, 0.9, 1.0, 1.2 mean radii (reach 5, 4, 4, 3, 3) took 4.97, 3.50, 3.26, 3.10, 3.20 s;
# at z = 2.4 (ratio 2.2) 0.6 / 0.8 / 1.0 took 3.38 / 3.08 / 3.18 s. On a glass (ratio ~1.1)
# the rule leaves the 0.6 cells.
_MAX_REACH = 3


@nb.njit(inline="always", cache=True)
def min_image(d, L):
    if d > 0.5 * L:
        return d - L
    if d < -0.5 * L:
        return d + L
    return d


@nb.njit(cache=True)
def bin_particles(pos, box, ncell):
    """Counting sort of particles into cells: (cell_start[ncells+1], order[N], cell of each)."""
    n = pos.shape[0]
    nc = ncell[0] * ncell[1] * ncell[2]
    cell = np.empty(n, dtype=np.int64)
    counts = np.zeros(nc + 1, dtype=np.int64)
    for i in range(n):
        c = 0
        for d in range(3):
            k = int(pos[i, d] / box[d] * ncell[d])
            if k >= ncell[d]:
                k = ncell[d] - 1
            elif k < 0:
                k = 0
            c = c * ncell[d] + k
        cell[i] = c
        counts[c + 1] += 1
    for c in range(nc):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return counts, order, cell


@nb.njit(inline="always", cache=True)
def _neighbour_cells(c, n, out):
    """Indices of the cells adjacent to c along one axis (each once, even for n < 3)."""
    if n >= 3:
        out[0] = (c - 1) % n
        out[1] = c
        out[2] = (c + 1) % n
        return 3
    for k in range(n):
        out[k] = k
    return n


@nb.njit(inline="always", cache=True)
def _scan_cell(i, cc, xi, yi, zi, Hi, pos, Hb, box, cell_start, order, nbr, k, cap, cnt, fill):
    """Count the partners of particle i in cell cc; with ``fill`` write them from
    nbr[k] on, as long as they fit in its capacity ``cap``."""
    for s in range(cell_start[cc], cell_start[cc + 1]):
        j = order[s]
        if j == i:
            continue
        dx = min_image(pos[j, 0] - xi, box[0])
        dy = min_image(pos[j, 1] - yi, box[1])
        dz = min_image(pos[j, 2] - zi, box[2])
        r2 = dx * dx + dy * dy + dz * dz
        Hm = Hi if Hi > Hb[j] else Hb[j]
        if r2 < Hm * Hm:
            if fill and cnt < cap:
                nbr[k + cnt] = j
            cnt += 1
    return cnt


@nb.njit(parallel=True, cache=True)
def _pair_scan(pos, Hb, box, ncell, cell_start, order, cell, offsets, counts, nbr, fill):
    """Count the neighbours of every particle into ``counts``; with ``fill`` also write
    them into nbr[offsets[i]:offsets[i+1]] (as many as fit), for the first len(counts)."""
    n = counts.shape[0]
    n_yz = ncell[1] * ncell[2]
    for i in nb.prange(n):
        cx_list = np.empty(3, dtype=np.int64)
        cy_list = np.empty(3, dtype=np.int64)
        cz_list = np.empty(3, dtype=np.int64)
        ci = cell[i]
        cx = ci // n_yz
        cy = (ci // ncell[2]) % ncell[1]
        cz = ci % ncell[2]
        nx = _neighbour_cells(cx, ncell[0], cx_list)
        ny = _neighbour_cells(cy, ncell[1], cy_list)
        nz = _neighbour_cells(cz, ncell[2], cz_list)
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        Hi = Hb[i]
        k = offsets[i]
        cap = offsets[i + 1] - k if fill else 0
        cnt = 0
        for a in range(nx):
            for b in range(ny):
                for c in range(nz):
                    cc = (cx_list[a] * ncell[1] + cy_list[b]) * ncell[2] + cz_list[c]
                    cnt = _scan_cell(i, cc, xi, yi, zi, Hi, pos, Hb, box, cell_start, order,
                                     nbr, k, cap, cnt, fill)
        counts[i] = cnt


@nb.njit(cache=True)
def _cell_max(Hb, cell, nc):
    out = np.zeros(nc)
    for i in range(Hb.shape[0]):
        if Hb[i] > out[cell[i]]:
            out[cell[i]] = Hb[i]
    return out


@nb.njit(parallel=True, cache=True)
def _pair_scan_pruned(pos, Hb, box, ncell, reach, cell_start, order, cell, cell_hmax,
                      pos_c, Hb_c, offsets, counts, nbr, fill):
    """Like _pair_scan on cells smaller than the largest support: each particle visits the
    cells within ``reach`` cells and skips those whose nearest point is farther than both
    its own radius and the largest radius held in the cell.

    ``pos_c`` and ``Hb_c`` are the positions and radii in cell order (pos[order]), so a
    cell's candidates are read contiguously. The reach spans fewer cells than the grid,
    so each visited cell is one periodic image: its offset, added to x_j - x_i, is the
    minimum image of every candidate in it (with the same rounding). A scan of whole
    cells at a time, rows tested together against each candidate, was no faster."""
    n = counts.shape[0]
    cs0 = box[0] / ncell[0]
    cs1 = box[1] / ncell[1]
    cs2 = box[2] / ncell[2]
    for i in nb.prange(n):
        ci = cell[i]
        cx = ci // (ncell[1] * ncell[2])
        cy = (ci // ncell[2]) % ncell[1]
        cz = ci % ncell[2]
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        Hi = Hb[i]
        k = offsets[i]
        cap = offsets[i + 1] - k if fill else 0
        cnt = 0
        # The z row of cells is the same for every (x, y) column: its wrapped indices,
        # image offsets and squared gaps once per particle.
        nz = 2 * reach[2] + 1
        gz2 = np.empty(nz)
        azs = np.empty(nz, dtype=np.int64)
        szs = np.empty(nz)
        for q in range(nz):
            uz = cz + q - reach[2]
            lo = uz * cs2 - zi
            gz = max(0.0, lo, -(lo + cs2))
            gz2[q] = gz * gz
            azs[q] = uz % ncell[2]
            szs[q] = (uz - azs[q]) // ncell[2] * box[2]
        for dxc in range(-reach[0], reach[0] + 1):
            ux = cx + dxc
            lo = ux * cs0 - xi
            gx = max(0.0, lo, -(lo + cs0))
            ax = ux % ncell[0]
            sx = (ux - ax) // ncell[0] * box[0]
            for dyc in range(-reach[1], reach[1] + 1):
                uy = cy + dyc
                lo = uy * cs1 - yi
                gy = max(0.0, lo, -(lo + cs1))
                gxy2 = gx * gx + gy * gy
                ay = uy % ncell[1]
                sy = (uy - ay) // ncell[1] * box[1]
                row = (ax * ncell[1] + ay) * ncell[2]
                for q in range(nz):
                    cc = row + azs[q]
                    R = Hi if Hi > cell_hmax[cc] else cell_hmax[cc]
                    if gxy2 + gz2[q] >= R * R:
                        continue
                    sz = szs[q]
                    for t in range(cell_start[cc], cell_start[cc + 1]):
                        dx = (pos_c[t, 0] - xi) + sx
                        dy = (pos_c[t, 1] - yi) + sy
                        dz = (pos_c[t, 2] - zi) + sz
                        r2 = dx * dx + dy * dy + dz * dz
                        Hm = Hi if Hi > Hb_c[t] else Hb_c[t]
                        if r2 < Hm * Hm:
                            j = order[t]
                            if j == i:
                                continue
                            if fill and cnt < cap:
                                nbr[k + cnt] = j
                            cnt += 1
        counts[i] = cnt


@nb.njit(parallel=True, cache=True)
def _compact(room, offsets, counts, new_offsets):
    out = np.empty(new_offsets[-1], dtype=np.int32)
    for i in nb.prange(counts.shape[0]):
        src = offsets[i]
        dst = new_offsets[i]
        for k in range(counts[i]):
            out[dst + k] = room[src + k]
    return out


@nb.njit(cache=True)
def _order_cells_by_id(cell_start, order, ids):
    """Sort each cell's slice of ``order`` by particle ID (cells hold a few particles)."""
    for c in range(cell_start.shape[0] - 1):
        for s in range(cell_start[c] + 1, cell_start[c + 1]):
            j = order[s]
            key = ids[j]
            t = s - 1
            while t >= cell_start[c] and ids[order[t]] > key:
                order[t + 1] = order[t]
                t -= 1
            order[t + 1] = j


@dataclass(frozen=True)
class GridChoice:
    """What fixes the cell grid of a build: the mean and the largest build radius.

    The engine passes values reduced over all ranks, so that every rank bins on the
    same grid and scans the same cells in the same order (rank-invariant rows)."""

    mean_Hb: float
    max_Hb: float

    @classmethod
    def local(cls, Hb: np.ndarray) -> "GridChoice":
        return cls(float(np.mean(Hb)), float(Hb.max()))


@dataclass
class PairList:
    """A Verlet pair list with the state needed to decide when it must be rebuilt."""

    offsets: np.ndarray  # int64 [n+1]
    nbr: np.ndarray  # int32/int64 [n_pairs]
    Hb: np.ndarray  # build radii
    pos_build: np.ndarray  # positions at build time
    ncell: np.ndarray
    builds: int = 1
    # Bound on |d_i - d_j| / r_ij(build) for the displacements d since the build, from a
    # prescribed flow's velocity-gradient bound (``note_flow_drift``); None otherwise.
    strain: float | None = None
    _growth: float = 1.0
    # Each row's displacement since the build, from the last ``max_displacement``.
    moved: np.ndarray | None = None

    @property
    def n_pairs(self) -> int:
        return int(self.offsets[-1])

    def counts(self) -> np.ndarray:
        return np.diff(self.offsets)

    @property
    def n_rows(self) -> int:
        return self.offsets.shape[0] - 1

    def max_displacement(self, pos: np.ndarray, box: np.ndarray) -> float:
        """Largest distance any row particle has moved since the list was built; keeps
        each row's own in ``moved`` for ``support_limit``."""
        self.moved = _displacements(pos[:self.n_rows], self.pos_build, box)
        return float(self.moved.max()) if self.n_rows else 0.0

    def note_flow_drift(self, dt: float, L: float) -> None:
        """Account for one midpoint-rule drift x -> x + dt v(x + dt/2 v(x)) along a
        steady flow whose velocity gradient is bounded by L (operator norm).

        The step map moves the separation of two particles by at most
        dt L (1 + dt L / 2) times that separation and stretches it by at most
        1 + dt L + (dt L)^2 / 2, so the bound on |d_i - d_j| / r_ij(build) grows by the
        first factor times the accumulated stretch (exactly so, step by step)."""
        a = dt * L
        self.strain = (self.strain or 0.0) + a * (1.0 + 0.5 * a) * self._growth
        self._growth *= 1.0 + a + 0.5 * a * a

    def support_limit(self, dmax: float) -> np.ndarray:
        """Largest support H of each row particle for which the list still holds every
        pair that can interact; ``dmax``: the largest displacement of any particle of any
        rank, the maximum of the last ``max_displacement`` (0 right after a build).

        A pair left out had r_ij >= max(Hb_i, Hb_j) at the build; it now has r_ij at
        least that minus d_i + d_j, and, under a prescribed flow, at least (1 - strain)
        times it. With H_i >= H_j the pair is safe once Hb_i - d_i - dmax >= H_i, with
        H_j > H_i once the same holds for j, which its own row (on its own rank) checks:
        so H_i <= Hb_i - d_i - dmax for every particle, not the Hb_i - 2 dmax of the
        fastest one everywhere. In a clustered box the fastest particles are not those of
        the smallest supports: on the 2 x 64^3 segments of runs/cosmo/bins_vs_global.py
        (z 2.48 -> 2.15 and 0.52 -> 0.46) the time bins build 15 and 19 lists instead of
        21 and 24, the global step 16 and 18 instead of 19 and 21.
        Whichever bound is larger applies."""
        Hb = self.Hb[:self.n_rows]
        own = dmax if self.moved is None or dmax == 0.0 else self.moved
        limit = Hb - own - dmax
        if self.strain is not None:
            limit = np.maximum(limit, Hb * (1.0 - self.strain))
        return limit

    def in_support(self, pos: np.ndarray, H: np.ndarray, box: np.ndarray) -> SupportRows:
        """The rows cut to the pairs with r_ab < max(H_a, H_b) at these positions and
        supports (row particles then ghosts, as the list's partners).

        A gather pass over a pair of settled supports touches nothing else, so it reads the
        same terms in the same order from these rows, bitwise the same sums, and every
        array it writes per pair (an operator the split integrators reuse) is free of the
        skin's empty pairs: about a third of the list at the default skin."""
        n = self.n_rows
        counts = np.empty(n, dtype=np.int64)
        room = np.empty(self.nbr.shape[0], dtype=np.int32)
        _support_scan(self.offsets, self.nbr, pos, H, np.ascontiguousarray(box, dtype=np.float64),
                      room, counts)
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts, out=offsets[1:])
        return SupportRows(offsets, _compact(room, self.offsets, counts, offsets))

    def valid(self, H: np.ndarray, dmax: float) -> bool:
        """True while every pair of a row particle that can interact at supports H
        (of the row particles) was in the list."""
        return bool(np.all(H[:self.n_rows] <= self.support_limit(dmax)))


@nb.njit(parallel=True, cache=True)
def _displacements(pos, pos0, box):
    n = pos.shape[0]
    d = np.empty(n)
    for i in nb.prange(n):
        dx = min_image(pos[i, 0] - pos0[i, 0], box[0])
        dy = min_image(pos[i, 1] - pos0[i, 1], box[1])
        dz = min_image(pos[i, 2] - pos0[i, 2], box[2])
        d[i] = np.sqrt(dx * dx + dy * dy + dz * dz)
    return d


@nb.njit(inline="always", cache=True)
def _in_support(a, b, pos, H, box):
    dx = min_image(pos[b, 0] - pos[a, 0], box[0])
    dy = min_image(pos[b, 1] - pos[a, 1], box[1])
    dz = min_image(pos[b, 2] - pos[a, 2], box[2])
    r2 = dx * dx + dy * dy + dz * dz
    return r2 < H[a] * H[a] or r2 < H[b] * H[b]


@nb.njit(parallel=True, cache=True)
def _support_scan(offsets, nbr, pos, H, box, room, counts):
    """Each row's supported partners, packed at the start of its own slot of ``room``."""
    for a in nb.prange(offsets.shape[0] - 1):
        j = offsets[a]
        for k in range(offsets[a], offsets[a + 1]):
            b = nbr[k]
            if _in_support(a, b, pos, H, box):
                room[j] = b
                j += 1
        counts[a] = j - offsets[a]


@dataclass(frozen=True)
class SupportRows:
    """The pairs of a list inside a support now, r_ab < max(H_a, H_b), each row's in the
    list's order (``PairList.in_support``)."""

    offsets: np.ndarray
    nbr: np.ndarray

    @property
    def n_pairs(self) -> int:
        return int(self.offsets[-1])


def build_pair_list(pos: np.ndarray, H: np.ndarray, box: np.ndarray, skin: float = 0.2,
                    capacity_hint: np.ndarray | None = None, *, n_rows: int | None = None,
                    ids: np.ndarray | None = None, grid: GridChoice | None = None) -> PairList:
    """Pairs with r_ij < max(Hb_i, Hb_j), Hb = (1 + skin) H, in a periodic box.

    Rows for the first ``n_rows`` particles (default all); partners from all of them.
    With ``ids`` (and a ``grid`` taken over all particles of the run) a row's order is
    the same sequence of IDs on any number of ranks; without ``grid`` it is taken from
    these particles' own build radii.
    ``capacity_hint`` (per-particle neighbour counts of a previous list of the same
    particles) lets the build run one pass instead of a counting pass and a filling pass.

    Raises if a support reaches half the box, where the minimum image is no
    longer the only image inside the kernel.
    """
    box = np.ascontiguousarray(box, dtype=np.float64)
    Hb = np.ascontiguousarray(H * (1.0 + skin), dtype=np.float64)
    hmax = float(Hb.max())
    if hmax >= 0.5 * box.min():
        raise ValueError(
            f"kernel support {hmax:.4g} (with skin) reaches half the box {box.min():.4g}: "
            "too few particles for this neighbour number")
    if grid is not None and grid.max_Hb < hmax:
        raise ValueError(f"grid max_Hb = {grid.max_Hb:.6g} below the largest build radius "
                         f"{hmax:.6g}: the grid must be taken over all particles")
    n = pos.shape[0] if n_rows is None else int(n_rows)
    if not 0 <= n <= pos.shape[0]:
        raise ValueError(f"n_rows = {n_rows} outside [0, {pos.shape[0]}]")
    if ids is not None and len(ids) != pos.shape[0]:
        raise ValueError(f"ids has {len(ids)} entries for {pos.shape[0]} positions")

    def finish(offsets, nbr):
        return PairList(offsets=offsets, nbr=nbr, Hb=Hb, pos_build=pos[:n].copy(), ncell=ncell)

    def binned(ncell):
        cell_start, order, cell = bin_particles(pos, box, ncell)
        if ids is not None:
            _order_cells_by_id(cell_start, order, ids)
        return cell_start, order, cell

    # Cells of a fraction of the mean support, pruned against each particle's and each
    # cell's largest radius: no blow-up of candidates where supports vary a lot (a prescribed
    # flow clumps particles).
    g = grid if grid is not None else GridChoice.local(Hb)
    cell_size = max(_CELL_FRACTION * g.mean_Hb, g.max_Hb / _MAX_REACH)
    ncell = np.maximum(1, np.minimum(256, np.floor(box / cell_size))).astype(np.int64)
    reach = np.ceil(g.max_Hb / (box / ncell)).astype(np.int64)
    if np.all(2 * reach + 1 <= ncell):
        cell_start, order, cell = binned(ncell)
        cmax = _cell_max(Hb, cell, int(ncell.prod()))
        pos_c = np.ascontiguousarray(pos[order])
        Hb_c = Hb[order]

        def scan(offsets, counts, nbr, fill):
            _pair_scan_pruned(pos, Hb, box, ncell, reach, cell_start, order, cell, cmax,
                              pos_c, Hb_c, offsets, counts, nbr, fill)
    else:
        ncell = np.maximum(1, np.minimum(256, np.floor(box / g.max_Hb))).astype(np.int64)
        cell_start, order, cell = binned(ncell)

        def scan(offsets, counts, nbr, fill):
            _pair_scan(pos, Hb, box, ncell, cell_start, order, cell, offsets, counts, nbr, fill)
    counts = np.zeros(n, dtype=np.int64)
    if capacity_hint is not None and len(capacity_hint) == n:
        # One pass into room sized from the previous list; a second only if it overflows.
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(capacity_hint + capacity_hint // 4 + 8, out=offsets[1:])
        room = np.empty(int(offsets[-1]), dtype=np.int32)
        scan(offsets, counts, room, True)
        if np.all(counts <= np.diff(offsets)):
            new_offsets = np.zeros(n + 1, dtype=np.int64)
            np.cumsum(counts, out=new_offsets[1:])
            return finish(new_offsets, _compact(room, offsets, counts, new_offsets))
    else:
        scan(np.zeros(n + 1, dtype=np.int64), counts, np.empty(0, dtype=np.int32), False)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    nbr = np.empty(int(offsets[-1]), dtype=np.int32)
    scan(offsets, counts, nbr, True)
    return finish(offsets, nbr)


def spatial_order(pos: np.ndarray, box: np.ndarray, cell_size: float) -> np.ndarray:
    """A permutation that sorts particles by cell, for memory locality in the passes."""
    ncell = np.maximum(1, np.minimum(1024, np.floor(box / cell_size))).astype(np.int64)
    _, order, _ = bin_particles(pos, np.ascontiguousarray(box, dtype=np.float64), ncell)
    return order


def brute_force_pairs(pos: np.ndarray, R: np.ndarray, box: np.ndarray) -> list[set[int]]:
    """Reference O(N^2) search: j != i with minimum-image r_ij < max(R_i, R_j)."""
    d = pos[None, :, :] - pos[:, None, :]
    d -= box * np.round(d / box)
    r = np.sqrt((d * d).sum(axis=-1))
    Rm = np.maximum(R[:, None], R[None, :])
    hit = r < Rm
    np.fill_diagonal(hit, False)
    return [set(np.nonzero(row)[0].tolist()) for row in hit]
