"""Regular and perturbed particle lattices in a periodic box.

Positions are cell-centred, ``(i + 1/2) * L / n_side`` along each axis, and
always lie in ``[0, L)`` (the convention of ``cosmo_spmhd.neighbours``). ``box``
is a scalar side length or three side lengths; the lattice is then
``n_side`` per axis in each direction (anisotropic spacing for a non-cubic box).
"""
from __future__ import annotations

import numpy as np


def box_sides(box) -> np.ndarray:
    """The three side lengths of ``box`` (a scalar or three lengths), checked positive and
    finite; a new float64 array."""
    b = np.broadcast_to(np.asarray(box, dtype=np.float64), (3,)).copy()
    if not np.all(np.isfinite(b)) or np.any(b <= 0.0):
        raise ValueError(f"box must be positive and finite, got {box!r}")
    return b


def check_n_side(n_side) -> int:
    """``n_side`` as an int, checked to be a positive integer."""
    if int(n_side) != n_side or int(n_side) < 1:
        raise ValueError(f"n_side must be a positive integer, got {n_side!r}")
    return int(n_side)


def wrap(pos: np.ndarray, box) -> np.ndarray:
    """Map positions into [0, L) in place (also fixes values that round up to L)."""
    b = box_sides(box)
    np.mod(pos, b, out=pos)
    # np.mod can return exactly L for tiny negative inputs.
    over = pos >= b
    if over.any():
        pos[over] = 0.0
    return pos


def cubic_lattice(n_side: int, box) -> np.ndarray:
    """n_side^3 cell-centred lattice points, shape (n_side^3, 3), float64, in [0, L).

    Ordering is x slowest, z fastest (C order of the (ix, iy, iz) index).
    """
    n = check_n_side(n_side)
    b = box_sides(box)
    c = (np.arange(n, dtype=np.float64) + 0.5) / n
    gx, gy, gz = np.meshgrid(c, c, c, indexing="ij")
    pos = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1) * b
    return np.ascontiguousarray(pos)


def perturbed_lattice(n_side: int, box, amplitude: float, seed: int) -> np.ndarray:
    """Cubic lattice with independent uniform offsets in [-a, a] * spacing per coordinate.

    The random stream is ``numpy.random.Generator(PCG64(seed))``; positions are
    wrapped into [0, L). With ``amplitude = 0.5`` this is one uniformly placed
    particle per lattice cell, whose structure factor has no Bragg peaks at all
    (every reciprocal-lattice vector is suppressed by sinc(pi n) = 0).
    """
    n = check_n_side(n_side)
    b = box_sides(box)
    if not (amplitude >= 0.0):
        raise ValueError(f"amplitude must be >= 0, got {amplitude!r}")
    rng = np.random.Generator(np.random.PCG64(seed))
    pos = cubic_lattice(n, b)
    spacing = b / n
    pos += rng.uniform(-amplitude, amplitude, size=pos.shape) * spacing
    return wrap(pos, b)


def random_positions(n: int, box, seed: int) -> np.ndarray:
    """n uniformly random (Poisson) positions in [0, L), Generator(PCG64(seed))."""
    b = box_sides(box)
    rng = np.random.Generator(np.random.PCG64(seed))
    return wrap(rng.uniform(0.0, 1.0, size=(int(n), 3)) * b, b)
