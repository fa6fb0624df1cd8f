"""Initial magnetic fields (paper section 3.1.1, eq. 26, 39, 40; section 3.5).

Every field is normalised to a target volume-weighted rms,

    B_rms = sqrt( sum_a V_a |B_a|^2 / sum_a V_a ),   V_a = m_a / rho_a,

and the paper sets B_rms(t=0) = 1e-4 B_eq with the equipartition estimate of
eq. 40, eps_mag = B_eq^2 / (2 mu0) = eps_kin. The paper writes
eps_kin = v_rms^2 / 2 for its rho = 1 set-up; per unit volume the kinetic energy
density is rho v_rms^2 / 2, so ``equipartition_field`` returns
B_eq = sqrt(mu0 rho) v_rms (= v_rms for the dimensionless rho = mu0 = 1 scenes).

Kinds (``make_magnetic_field``):

* ``beltrami``: eq. 39 as printed,
      Bx = B0 (sin ky + sin kz), By = B0 (cos kx - cos kz), Bz = B0 (sin kx + cos ky).
  Note: this field satisfies curl B = -k B (not +k B) and div B = 0 exactly;
  it is a Beltrami field of negative helicity for k > 0. ``beltrami(pos, -k, B0)``
  is the positive-eigenvalue field (curl B = +|k| B). We keep the paper's printed
  formula so runs reproduce the paper's set-up; the growth-rate physics (Roberts
  flow) does not depend on the sign of the eigenvalue of the seed field.
* ``random_potential``: B = SPH curl (eq. 26) of a random vector potential
  (random isotropic directions, lengths uniform in [0, A0]);
* ``random_potential_no_bulk``: the same with the volume-averaged B subtracted
  ("random ICs without bulk MF");
* ``random_field``: random B vectors, a deliberate monopole (section 3.5);
* ``abc_eigenmode``: the leading eigenmode of the ABC flow at the run's resistivity, from
  the Fourier-Galerkin reference (``cosmo_spmhd.reference_solver.abc_leading_mode``, through
  ``leading_eigenmode``), sampled at the particles: a seed without transient, for
  measuring the numerical growth-rate error;
* ``roberts_eigenmode``: the same for Roberts flow I (``reference_solver.roberts_leading_mode``,
  kz = 1);
* ``none``: B = 0.

SPH curl, eq. 26: B_a = sum_b m_b / rho_b (A_a - A_b) x grad_a W_ab(h_a), with
grad_a W_ab(h_a) = dW/dr(r_ab, H_a) r_ab / r_ab, r_ab = r_a - r_b, H_a = gamma h_a.
With this convention for r_ab the printed sign is the one that reproduces
curl A (Taylor expansion: sum_b V_b (A_b - A_a)_k d_j W_ab -> d_j A_k, and
(A_a - A_b) x grad W = grad W x (A_b - A_a)); ``tests/unit/test_ics.py`` checks it
against A = (0, 0, sin x), curl A = (0, -cos x, 0).

Under MPI (``comm``) the rms and the mean are exact global sums, and random values
are drawn per particle ID (``ids``), so the field is the same on any number of ranks;
arrays may then hold a rank's owned particles (the first ``n_own`` rows) followed by
its ghosts, which the SPH curl reads as neighbours.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from cosmo_spmhd.kernels import Kernel, kernel_terms
from cosmo_spmhd.neighbours import min_image

from .lattice import box_sides

KINDS = ("beltrami", "random_potential", "random_potential_no_bulk", "random_field", "abc_eigenmode", "roberts_eigenmode",
         "none")
# The eigenmode kinds and the prescribed flow each is the leading mode of.
EIGENMODE_FLOWS = {"abc_eigenmode": "abc", "roberts_eigenmode": "roberts"}


def _kernel(kernel) -> Kernel:
    return kernel if isinstance(kernel, Kernel) else Kernel.from_name(kernel)


def equipartition_field(v_rms: float, rho: float = 1.0, mu0: float = 1.0) -> float:
    """B_eq from eq. 40 per unit volume: B_eq^2 / (2 mu0) = rho v_rms^2 / 2."""
    return math.sqrt(mu0 * rho) * v_rms


def _sums(columns: np.ndarray, comm) -> np.ndarray:
    """Column sums: plain on one process, exact and global with a communicator."""
    return columns.sum(axis=0) if comm is None else comm.exact_sum(columns)


def volume_rms(B: np.ndarray, volume: np.ndarray, comm=None) -> float:
    """sqrt(sum V |B|^2 / sum V)."""
    V = np.broadcast_to(np.asarray(volume, dtype=np.float64), (B.shape[0],))
    vb2, v = _sums(np.column_stack([V * np.einsum("ij,ij->i", B, B), V]), comm)
    return float(np.sqrt(vb2 / v))


def volume_mean(B: np.ndarray, volume: np.ndarray, comm=None) -> np.ndarray:
    V = np.broadcast_to(np.asarray(volume, dtype=np.float64), (B.shape[0],))
    s = _sums(np.column_stack([V[:, None] * B, V]), comm)
    return s[:3] / s[3]


def normalise_rms(B: np.ndarray, volume, target: float, comm=None) -> np.ndarray:
    """B scaled so that its volume-weighted rms equals ``target`` (a new array)."""
    if not (target >= 0.0):
        raise ValueError(f"target rms must be >= 0, got {target!r}")
    B = np.asarray(B, dtype=np.float64)
    if target == 0.0:
        return np.zeros_like(B)
    rms = volume_rms(B, volume, comm)
    if not (rms > 0.0 and np.isfinite(rms)):
        raise ValueError(f"cannot normalise a field of rms {rms!r} to {target!r}")
    return B * (target / rms)


def beltrami(pos: np.ndarray, k: float, B0: float) -> np.ndarray:
    """Eq. 39 as printed; curl B = -k B, div B = 0 (see the module docstring)."""
    x, y, z = (k * pos[:, 0], k * pos[:, 1], k * pos[:, 2])
    B = np.empty((pos.shape[0], 3))
    B[:, 0] = B0 * (np.sin(y) + np.sin(z))
    B[:, 1] = B0 * (np.cos(x) - np.cos(z))
    B[:, 2] = B0 * (np.sin(x) + np.cos(y))
    return B


def _random_vectors(n: int, amplitude: float, seed: int) -> np.ndarray:
    """Isotropic random directions with lengths uniform in [0, amplitude]."""
    rng = np.random.Generator(np.random.PCG64(seed))
    d = rng.standard_normal((n, 3))
    norm = np.sqrt((d * d).sum(axis=1))
    norm[norm == 0.0] = 1.0
    length = rng.uniform(0.0, amplitude, size=n)
    return d * (length / norm)[:, None]


def _random_per_particle(n: int, amplitude: float, seed: int, ids, n_total) -> np.ndarray:
    """Row by row, or (with ``ids`` 1..n_total) drawn for every ID and picked by ID."""
    if ids is None:
        return _random_vectors(n, amplitude, seed)
    return _random_vectors(int(n_total), amplitude, seed)[np.asarray(ids, dtype=np.int64) - 1]


def random_vector_potential(pos: np.ndarray, A0: float, seed: int, ids=None,
                            n_total=None) -> np.ndarray:
    """Random A per particle: isotropic direction, length uniform in [0, A0]."""
    return _random_per_particle(pos.shape[0], A0, seed, ids, n_total)


def random_field(pos: np.ndarray, seed: int, B0: float = 1.0, ids=None,
                 n_total=None) -> np.ndarray:
    """Random B per particle (isotropic direction, length uniform in [0, B0]): a monopole field."""
    return _random_per_particle(pos.shape[0], B0, seed, ids, n_total)


@nb.njit(parallel=True, cache=True)
def _sph_curl(kid, gamma, pos, mass, rho, h, A, box, offsets, nbr, out):
    """Eq. 26, gather form: out_a = sum_b m_b/rho_b (A_a - A_b) x grad_a W_ab(h_a)."""
    n = offsets.shape[0] - 1
    for a in nb.prange(n):
        Ha = gamma * h[a]
        H2 = Ha * Ha
        bx = 0.0
        by = 0.0
        bz = 0.0
        for k in range(offsets[a], offsets[a + 1]):
            b = nbr[k]
            # r_ab = r_a - r_b (minimum image)
            dx = min_image(pos[a, 0] - pos[b, 0], box[0])
            dy = min_image(pos[a, 1] - pos[b, 1], box[1])
            dz = min_image(pos[a, 2] - pos[b, 2], box[2])
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < H2 and r2 > 0.0:
                r = math.sqrt(r2)
                _, dWdr, _ = kernel_terms(kid, r, Ha)
                f = mass[b] / rho[b] * dWdr / r
                gx = f * dx
                gy = f * dy
                gz = f * dz
                ax = A[a, 0] - A[b, 0]
                ay = A[a, 1] - A[b, 1]
                az = A[a, 2] - A[b, 2]
                bx += ay * gz - az * gy
                by += az * gx - ax * gz
                bz += ax * gy - ay * gx
        out[a, 0] = bx
        out[a, 1] = by
        out[a, 2] = bz


def _check_pairs(pairs, h, gamma):
    if pairs is None:
        raise ValueError("a pair list (cosmo_spmhd.neighbours.PairList) is required for the SPH curl")
    if np.any(gamma * np.asarray(h) > pairs.Hb[:len(h)] * (1.0 + 1e-12)):
        raise ValueError("pair list build radii Hb are smaller than the kernel supports gamma*h")


def sph_curl(pos, mass, rho, h, A, pairs, kernel, box) -> np.ndarray:
    """SPH curl of A (eq. 26) for the rows of ``pairs``; (rows, 3) float64. ``pairs``
    must cover r < gamma h_a."""
    K = _kernel(kernel)
    n = pos.shape[0]
    h = np.ascontiguousarray(np.broadcast_to(h, (n,)), dtype=np.float64)
    _check_pairs(pairs, h[:pairs.n_rows], K.gamma)
    out = np.empty((pairs.n_rows, 3))
    _sph_curl(K.kid, K.gamma, np.ascontiguousarray(pos, dtype=np.float64),
              np.ascontiguousarray(np.broadcast_to(mass, (n,)), dtype=np.float64),
              np.ascontiguousarray(np.broadcast_to(rho, (n,)), dtype=np.float64),
              h, np.ascontiguousarray(A, dtype=np.float64), box_sides(box),
              pairs.offsets, pairs.nbr, out)
    return out


def random_potential_field(pos, mass, rho, h, pairs, kernel, box, seed: int,
                           subtract_bulk: bool, A0: float = 1.0, *, ids=None, n_total=None,
                           comm=None) -> np.ndarray:
    """B = SPH curl of a random A (lengths in [0, A0]); optionally minus its volume mean."""
    A = random_vector_potential(pos, A0, seed, ids, n_total)
    B = sph_curl(pos, mass, rho, h, A, pairs, kernel, box)
    if subtract_bulk:
        n = B.shape[0]
        V = np.broadcast_to(mass, (pos.shape[0],))[:n] / np.broadcast_to(rho, (pos.shape[0],))[:n]
        B -= volume_mean(B, V, comm)
    return B


@nb.njit(parallel=True, cache=True)
def _fourier_sum(pos, kf, lattice, b_re, b_im, nmax, out):
    n = pos.shape[0]
    m = lattice.shape[0]
    for a in nb.prange(n):
        # Per-axis phases exp(i j kf x) for j = -nmax..nmax, then products per mode.
        cr = np.empty((3, 2 * nmax + 1))
        ci = np.empty((3, 2 * nmax + 1))
        for d in range(3):
            for j in range(-nmax, nmax + 1):
                ph = j * kf * pos[a, d]
                cr[d, j + nmax] = math.cos(ph)
                ci[d, j + nmax] = math.sin(ph)
        bx = by = bz = 0.0
        for q in range(m):
            i0 = lattice[q, 0] + nmax
            i1 = lattice[q, 1] + nmax
            i2 = lattice[q, 2] + nmax
            xr = cr[0, i0] * cr[1, i1] - ci[0, i0] * ci[1, i1]
            xi = cr[0, i0] * ci[1, i1] + ci[0, i0] * cr[1, i1]
            er = xr * cr[2, i2] - xi * ci[2, i2]
            ei = xr * ci[2, i2] + xi * cr[2, i2]
            bx += b_re[q, 0] * er - b_im[q, 0] * ei
            by += b_re[q, 1] * er - b_im[q, 1] * ei
            bz += b_re[q, 2] * er - b_im[q, 2] * ei
        out[a, 0] = bx
        out[a, 1] = by
        out[a, 2] = bz


def fourier_field(pos: np.ndarray, lattice: np.ndarray, b: np.ndarray, box) -> np.ndarray:
    """B(x) = Re sum_k b_k exp(i k . x) at the particles, k = 2 pi lattice / box (cubic)."""
    L = float(box_sides(box)[0])
    lattice = np.ascontiguousarray(lattice, dtype=np.int64)
    b = np.asarray(b, dtype=complex)
    out = np.empty((pos.shape[0], 3))
    _fourier_sum(np.ascontiguousarray(pos, dtype=np.float64), 2.0 * math.pi / L, lattice,
                 np.ascontiguousarray(b.real), np.ascontiguousarray(b.imag),
                 int(np.abs(lattice).max()), out)
    return out


def _check_periodic_k(k: float, box) -> None:
    b = box_sides(box)
    waves = k * b / (2.0 * math.pi)
    if not np.allclose(waves, np.round(waves), rtol=0.0, atol=1e-6) or np.any(np.round(waves) == 0):
        raise ValueError(
            f"Beltrami wavenumber k={k!r} is not periodic in box {b.tolist()}: "
            f"k L / 2 pi = {waves.tolist()} must be nonzero integers")


def leading_eigenmode(kind: str, eta: float, flow_coeffs) -> tuple[np.ndarray, np.ndarray]:
    """(lattice, b) of the eigenmode kind ``kind`` (``EIGENMODE_FLOWS``): the Fourier mode
    (``fourier_field``) of the leading eigenmode of the prescribed flow at resistivity
    ``eta``, from the reference solver. ``flow_coeffs``: the flow's coefficients in the
    order of ``cosmo_spmhd.forcing.PrescribedFlow`` (ABC: A, B, C; Roberts: v0, w0)."""
    from cosmo_spmhd import reference_solver

    if kind == "abc_eigenmode":
        A, B, C = (float(c) for c in flow_coeffs[:3])
        return reference_solver.abc_leading_mode(eta, A, B, C)[:2]
    if kind == "roberts_eigenmode":
        v0, w0 = (float(c) for c in flow_coeffs[:2])
        return reference_solver.roberts_leading_mode(eta, v0=v0, w0=w0)[:2]
    raise ValueError(f"{kind!r} is not an eigenmode kind; allowed: {list(EIGENMODE_FLOWS)}")


def make_magnetic_field(kind: str, pos, mass, rho, h, pairs, kernel, box, *, k: float = 1.0,
                        B_rms_target: float, seed: int = 1, n_own: int | None = None,
                        ids=None, comm=None, eta: float | None = None,
                        flow_coeffs=None) -> np.ndarray:
    """The initial B of one of ``KINDS``, normalised to a volume-weighted rms of B_rms_target.

    ``h`` and ``pairs`` (and ``kernel``) are only used by the random-potential kinds;
    the eigenmode kinds need the resistivity ``eta`` and the coefficients of the prescribed
    flow (``leading_eigenmode``).
    ``k`` is the Beltrami wavenumber in inverse length units (paper: k = 2 pi / L);
    it must fit the periodic box. Returns B for the first ``n_own`` rows (default all);
    the rows after them (ghosts) are read as neighbours only. With ``ids`` random values
    go by particle ID, with ``comm`` the normalisation is global and exact.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown magnetic field kind {kind!r}; allowed: {list(KINDS)}")
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    n_all = pos.shape[0]
    n = n_all if n_own is None else int(n_own)
    if kind == "none":
        return np.zeros((n, 3))
    V = (np.broadcast_to(np.asarray(mass, dtype=np.float64), (n_all,)) /
         np.broadcast_to(np.asarray(rho, dtype=np.float64), (n_all,)))[:n]
    n_total = None
    if ids is not None:
        ids = np.asarray(ids)
        n_total = int(ids.max()) if comm is None else int(comm.max(int(ids.max())))
    if kind == "beltrami":
        _check_periodic_k(k, box)
        B = beltrami(pos[:n], k, 1.0)
    elif kind in EIGENMODE_FLOWS:
        if eta is None or flow_coeffs is None:
            raise ValueError(f"magnetic field kind {kind!r} needs the resistivity eta and the "
                             f"coefficients of the {EIGENMODE_FLOWS[kind]} flow")
        lattice, b = leading_eigenmode(kind, eta, flow_coeffs)
        if comm is not None:  # one mode for all ranks, whatever each solver returned
            lattice, b = comm.bcast((lattice, b))
        B = fourier_field(pos[:n], lattice, b, box)
    elif kind == "random_field":
        B = random_field(pos[:n], seed, ids=None if ids is None else ids[:n], n_total=n_total)
    else:
        B = random_potential_field(pos, mass, rho, h, pairs, kernel, box, seed,
                                   subtract_bulk=(kind == "random_potential_no_bulk"),
                                   ids=ids, n_total=n_total, comm=comm)
    return normalise_rms(B, V, B_rms_target, comm)
