"""Exact (spectral) reference for kinematic dynamo growth rates and eigenmodes.

Fourier-Galerkin eigenvalue solver of the linear induction equation

    dB/dt = curl(v x B) + eta Laplacian(B)

for a prescribed steady, incompressible velocity ``v`` in a periodic box of
side 2*pi (integer wavenumbers).  The eigenvalue ``lambda`` with the largest
real part gives the growth rate of B_rms (``Re lambda``) and its angular
frequency (``Im lambda``).

Representation
--------------
B(r) = sum_k b_k exp(i k.r), v(r) = sum_q v_q exp(i q.r).  In Fourier space

    d b_k / dt = i k x sum_q ( v_q x b_{k-q} ) - eta |k|^2 b_k .

The right-hand side is a curl, so it is exactly perpendicular to k: the
induction operator maps solenoidal fields to solenoidal fields.  We therefore
expand every b_k (k != 0) on two real unit vectors e_1(k), e_2(k) orthogonal
to k (a solenoidal basis).  div B = 0 holds identically and no longitudinal
(spurious) eigenvalues exist at all.  The truncation keeps the modes with
|k_i| <= nmax (cube) or |k| <= nmax (sphere, the default for ABC); the
Galerkin projection simply drops the couplings that leave the truncated set.

The k = 0 (uniform, mean) field
-------------------------------
<curl(v x B)> = 0 and the Laplacian kills k = 0, so d b_0/dt = 0 exactly: in
the full operator the three uniform-field components form a zero row block,
while their column block (v x B_0 has k = q components) feeds the k != 0
modes.  The operator is block triangular,

    [ 0  0 ] [b_0]
    [ c  L'] [b'] ,

hence its spectrum is {0, 0, 0} U spec(L').  The three exact zeros are the
invariant mean fields (each dressed with its steady, distorted response
-L'^{-1} c b_0); they are not dynamo modes.  We solve for spec(L') only, i.e.
in the zero-mean subspace; the "leading eigenvalue" returned is the leading
eigenvalue of L' and may be negative (decaying dynamo mode) even though the
full problem always has the neutral mean-field eigenvalue 0.  For the
Roberts flow with kz != 0 there is no k = 0 mode at all.

Flows (paper conventions, v_rms = 1)
------------------------------------
* Roberts flow I: v = (v0 sin k0x cos k0y, -v0 cos k0x sin k0y,
  w0 sin k0x sin k0y).  z-independent, so modes separate by kz:
  B ~ exp(i kz z) sum_{m,n} b_mn exp(i k0 (m x + n y)).  The couplings
  q = k0(+-1, +-1) conserve the parity of m + n, which splits the problem in
  two independent blocks (both are solved).
* ABC flow (paper eq. 43): v = (A sin z + C cos y, B sin x + A cos z,
  C sin y + B cos x).  Couplings change k by a unit vector; the operator is a
  7-point stencil in k-space.  For A = B = C it commutes with a 24-element
  group of isometries (cube rotations combined with translations by
  multiples of pi/2, found numerically by :func:`flow_symmetries`); the
  operator is block-diagonalised by the irreducible representations
  (A1, A2, E, T1, T2) and by reality (real B), giving five real sparse
  blocks of ~1/24 .. 1/8 of the full size (:class:`SymmetryReduction`).

Eigenvalues: small blocks are diagonalised densely; large ones by ARPACK in
shift-invert mode about a real shift sigma, with the number of computed
eigenvalues enlarged until the disc around sigma that is certified free of
unlisted eigenvalues covers every eigenvalue with a larger real part than the
reported ones and a frequency below ``omega_cover`` (see
:func:`_shift_invert_eigenvalues`).

Time units: with A = B = C = 1/sqrt(3) (v_rms = 1, ours) versus the
A = B = C = 1 literature: gamma_ours = gamma_ref / sqrt(3) and
Rm_ours = Rm_ref * sqrt(3) (Rm = 1/eta in both conventions).

Users: the eigenmode seeds of the initial conditions (``ics.magnetic``) and the
analysis (``cosmo_spmhd.analysis.reference`` re-exports this module's names and adds
what needs the growth-rate analysis, and the command line)::

    python -m cosmo_spmhd.analysis.reference roberts --eta 0.1 0.15 0.2
    python -m cosmo_spmhd.analysis.reference abc --rm 20 60
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import itertools
import math
import os

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

__all__ = [
    "induction_operator",
    "roberts_eigenvalues",
    "roberts_growth_rate",
    "roberts_critical_eta",
    "abc_eigenvalues",
    "abc_growth_rate_and_frequency",
    "abc_window_onset",
    "abc_window_close",
    "abc_mode_transition",
    "ROBERTS_NMAX",
    "roberts_default_nmax",
    "roberts_operator",
    "roberts_initial_value_brms",
    "roberts_leading_mode",
    "abc_operator",
    "abc_spectrum",
    "abc_default_nmax",
    "flow_symmetries",
    "SymmetryReduction",
    "abc_leading_mode",
    "abc_lattice",
    "abc_velocity",
    "roberts_velocity",
    "fourier_coefficients",
    "solenoidal_basis",
    "dense_eigenvalues",
    "evolve_modes",
    "SQRT3",
]

SQRT3 = math.sqrt(3.0)
#: truncation |m|,|n| <= ROBERTS_NMAX of roberts_operator() when not given
#: (roberts_eigenvalues picks roberts_default_nmax(eta) instead)
ROBERTS_NMAX = 12


# ---------------------------------------------------------------------------
# BLAS threads
# ---------------------------------------------------------------------------
# The problems here are small-to-medium (dense <= ~1000, sparse LU of ~1e4
# unknowns, ARPACK with tall-skinny bases): multithreaded OpenBLAS gains
# nothing and, on a shared machine, loses a factor 5-10 (measured).  The
# computations therefore run with BLAS limited to
# $COSMO_SPMHD_REFERENCE_BLAS_THREADS threads (default 1); the previous
# setting is restored afterwards.

@functools.lru_cache(maxsize=1)
def _openblas_handles():
    handles = []
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh
                     if "openblas" in line.rsplit("/", 1)[-1].lower()}
    except OSError:
        return handles
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for stem in ("openblas", "scipy_openblas"):
            for suffix in ("", "64_"):
                try:
                    get = getattr(lib, f"{stem}_get_num_threads{suffix}")
                    put = getattr(lib, f"{stem}_set_num_threads{suffix}")
                except AttributeError:
                    continue
                put.argtypes = [ctypes.c_int]
                handles.append((get, put))
    return handles


@contextlib.contextmanager
def _limited_blas_threads():
    try:
        nthreads = int(os.environ.get("COSMO_SPMHD_REFERENCE_BLAS_THREADS", "1"))
    except ValueError:
        nthreads = 1
    handles = _openblas_handles() if nthreads > 0 else []
    saved = []
    for get, put in handles:
        try:
            saved.append((put, int(get())))
            put(nthreads)
        except Exception:                      # pragma: no cover
            pass
    try:
        yield
    finally:
        for put, old in saved:
            put(old)


def _blas_limited(func):
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with _limited_blas_threads():
            return func(*args, **kwargs)
    return wrapper


# ---------------------------------------------------------------------------
# generic Fourier-Galerkin machinery
# ---------------------------------------------------------------------------

def fourier_coefficients(func, ngrid=8, tol=1e-12):
    """Fourier coefficients of a 2*pi-periodic vector field ``func(x, y, z)``.

    Returns integer wavevectors ``q`` (M, 3) and complex amplitudes ``vq``
    (M, 3) with ``v(r) = sum_j vq[j] exp(i q[j].r)``.  ``ngrid`` must exceed
    twice the largest wavenumber of the field (exact for trigonometric
    polynomials of low degree such as the Roberts and ABC flows).
    """
    x = 2.0 * np.pi * np.arange(ngrid) / ngrid
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    comps = func(X, Y, Z)
    hat = np.stack([np.fft.fftn(np.asarray(c, dtype=float) * np.ones_like(X))
                    for c in comps], axis=-1) / ngrid**3
    mag = np.abs(hat).max(axis=-1)
    idx = np.argwhere(mag > tol)
    q = np.where(idx > ngrid // 2, idx - ngrid, idx)
    if np.any(np.abs(q) >= ngrid // 2):
        raise ValueError("velocity field not resolved by the coefficient grid")
    vq = hat[idx[:, 0], idx[:, 1], idx[:, 2]]
    # clean round-off
    vq.real[np.abs(vq.real) < tol] = 0.0
    vq.imag[np.abs(vq.imag) < tol] = 0.0
    return q.astype(np.int64), vq


def solenoidal_basis(k):
    """Two real orthonormal vectors perpendicular to each row of ``k``."""
    k = np.asarray(k, dtype=float)
    kn = np.linalg.norm(k, axis=1)
    if np.any(kn == 0.0):
        raise ValueError("k = 0 has no solenoidal basis (excluded by design)")
    khat = k / kn[:, None]
    ref = np.zeros_like(k)
    # reference axis: z unless k is (nearly) parallel to z, then x
    par = np.abs(khat[:, 2]) > 0.9
    ref[~par, 2] = 1.0
    ref[par, 0] = 1.0
    e1 = np.cross(khat, ref)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(khat, e1)
    return e1, e2


def induction_operator(lattice, kphys, qlat, qphys, vq, eta):
    """Sparse Galerkin matrix of curl(v x B) + eta Lap B on a solenoidal basis.

    Parameters
    ----------
    lattice : (N, 3) int array
        integer labels of the retained Fourier modes (used for look-up of the
        coupled mode ``label + qlat``); must not contain the k = 0 mode.
    kphys : (N, 3) float array
        physical wavevectors of the modes.
    qlat, qphys, vq : (M, 3)
        velocity modes: integer label shift, physical wavevector, amplitude.
    eta : float
        magnetic diffusivity.

    Returns
    -------
    scipy.sparse.csc_matrix of shape (2N, 2N); unknown ``2*i + a`` is the
    amplitude of mode ``i`` along ``e_a(k_i)``.
    """
    lattice = np.asarray(lattice, dtype=np.int64)
    kphys = np.asarray(kphys, dtype=float)
    n = lattice.shape[0]
    e = np.stack(solenoidal_basis(kphys), axis=1)          # (N, 2, 3)

    lo = lattice.min(axis=0) - 1
    shape = lattice.max(axis=0) - lo + 2
    lookup = -np.ones(shape, dtype=np.int64)
    lookup[tuple((lattice - lo).T)] = np.arange(n)

    rows, cols, vals = [], [], []
    for ql, qp, v in zip(np.asarray(qlat), np.asarray(qphys, dtype=float),
                         np.asarray(vq)):
        tgt = lattice + ql                                   # k = k' + q
        inside = np.all((tgt - lo >= 0) & (tgt - lo < shape), axis=1)
        src = np.nonzero(inside)[0]
        dst = lookup[tuple((tgt[src] - lo).T)]
        ok = dst >= 0
        src, dst = src[ok], dst[ok]
        if src.size == 0:
            continue
        kt = kphys[dst]                                      # (P, 3)
        for b in range(2):
            vxe = np.cross(np.broadcast_to(v, (src.size, 3)), e[src, b])
            w = 1j * np.cross(kt, vxe)                       # i k x (v_q x e_b)
            for a in range(2):
                rows.append(2 * dst + a)
                cols.append(2 * src + b)
                vals.append(np.einsum("ij,ij->i", e[dst, a], w))
    k2 = np.einsum("ij,ij->i", kphys, kphys)
    diag = np.repeat(-eta * k2, 2).astype(complex)
    rows.append(np.arange(2 * n))
    cols.append(np.arange(2 * n))
    vals.append(diag)
    mat = scipy.sparse.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(2 * n, 2 * n))
    return mat.tocsc()


def _sort_order(ev):
    """Indices sorting eigenvalues by real part descending; conjugate pairs
    (equal real parts up to round-off) with the positive frequency first."""
    ev = np.asarray(ev)
    scale = max(1.0, float(np.max(np.abs(ev)))) if ev.size else 1.0
    re = np.round(ev.real / (1e-11 * scale))
    return np.lexsort((-ev.imag, -re))


def _sort_desc(ev):
    ev = np.asarray(ev)
    return ev[_sort_order(ev)]


def _clean(ev, rtol=1e-10):
    """Zero imaginary parts that are round-off (real eigenvalues)."""
    ev = np.array(ev, dtype=complex)
    small = np.abs(ev.imag) <= rtol * np.maximum(1.0, np.abs(ev))
    ev.imag[small] = 0.0
    return ev


@_blas_limited
def dense_eigenvalues(mat):
    """Every eigenvalue of ``mat`` (dense or sparse), real part descending."""
    a = mat.toarray() if scipy.sparse.issparse(mat) else np.asarray(mat)
    return _clean(_sort_desc(scipy.linalg.eigvals(a, check_finite=False)))


def _shift_invert_eigenvalues(mat, n_modes, sigma, omega_cover, floor=None,
                              nev=None, max_nev=400, tol=1e-9):
    """Leading eigenvalues (largest real part) by ARPACK in shift-invert mode.

    ARPACK returns the ``nev`` eigenvalues closest to the real shift
    ``sigma``, so the disc |lambda - sigma| <= r (r: distance of the farthest
    one returned) contains no other eigenvalue.  ``nev`` is enlarged until
    that disc covers the rectangle  T <= Re(lambda) <= sigma,
    |Im(lambda)| <= omega_cover, where T is the real part of the
    ``n_modes``-th eigenvalue found (or ``floor`` if that is lower): then no
    eigenvalue with a larger real part than the ``n_modes`` returned ones and
    a frequency below omega_cover can have been missed (the disc also covers
    Re(lambda) up to 2 sigma - T).  Returns the eigenvalues sorted (real part
    descending) and the certified radius.
    """
    n = mat.shape[0]
    lu = scipy.sparse.linalg.splu(
        (mat - sigma * scipy.sparse.identity(n, format="csc")).tocsc(),
        permc_spec="COLAMD")
    # real matrices (real symmetry sectors) use real LU and real ARPACK
    dtype = float if not np.iscomplexobj(mat.data) else complex
    op = scipy.sparse.linalg.LinearOperator((n, n), matvec=lu.solve,
                                            dtype=dtype)
    nev = nev or max(2 * n_modes + 6, 16)
    v0 = _start(mat)  # a fixed start: the same eigenvalues to the last digit in every process
    while True:
        nev = min(nev, n - 2)
        try:
            mu, vecs = scipy.sparse.linalg.eigs(
                op, k=nev, which="LM", tol=tol, v0=v0,
                ncv=min(n - 1, 2 * nev + 20))
        except scipy.sparse.linalg.ArpackNoConvergence:
            mu, vecs = scipy.sparse.linalg.eigs(
                op, k=nev, which="LM", tol=tol, v0=v0,
                ncv=min(n - 1, 4 * nev + 40), maxiter=50 * n)
        lam = _clean(_sort_desc(sigma + 1.0 / mu))
        radius = float(np.max(np.abs(lam - sigma)))
        thr = lam[min(n_modes, lam.size) - 1].real
        if floor is not None:
            thr = min(thr, floor)
        need = math.hypot(max(sigma - thr, 0.0), omega_cover)
        if radius >= need or nev >= min(max_nev, n - 2):
            break
        # eigenvalue count in a disc grows like its area: jump straight to
        # the expected requirement (plus margin) instead of doubling
        v0 = vecs.sum(axis=1)
        v0 = v0.real.copy() if dtype is float else v0
        nev = max(int(1.3 * nev), int(math.ceil(1.2 * nev * (need / radius) ** 2)) + 4)
    return lam, radius


# ---------------------------------------------------------------------------
# Roberts flow I
# ---------------------------------------------------------------------------

def roberts_velocity(v0, w0):
    """Roberts flow I (k0 = 1) as a function ``v(x, y, z)`` for ``fourier_coefficients``."""
    def f(x, y, z):
        return (v0 * np.sin(x) * np.cos(y),
                -v0 * np.cos(x) * np.sin(y),
                w0 * np.sin(x) * np.sin(y))
    return f


def roberts_default_nmax(eta, k0=1.0):
    """Truncation |m|, |n| <= nmax used by default for the Roberts flow.

    nmax = max(12, ceil(3.6 / sqrt(eta k0^2 / v0))): the magnetic boundary
    layers are ~ sqrt(eta) thick; converged to better than 1e-6 in gamma
    for 0.005 <= eta (kz = 1; see docs/reference_solver.md).
    """
    if not eta > 0:
        raise ValueError(f"eta = {eta!r}: the spectral reference needs eta > 0 (at eta = 0 the "
                         "induction operator has no dissipative scale and no finite truncation)")
    return max(12, int(math.ceil(3.6 / math.sqrt(eta * k0 * k0))))


def roberts_operator(eta, kz=1.0, nmax=ROBERTS_NMAX, v0=1.0, w0=math.sqrt(2.0),
                     k0=1.0, parity=None):
    """Sparse operator for Roberts flow I at vertical wavenumber ``kz``.

    Modes: k = (k0 m, k0 n, kz), |m|, |n| <= nmax, optionally restricted to
    ``(m + n) % 2 == parity``.  The k = 0 mode (only present for kz = 0) is
    excluded (see module docstring).
    """
    ql, vq = fourier_coefficients(roberts_velocity(v0, w0))
    lattice, kphys = _roberts_lattice(nmax, kz, k0, parity)
    qphys = ql * np.array([k0, k0, 0.0])
    return induction_operator(lattice, kphys, ql, qphys, vq, eta)


def _roberts_lattice(nmax, kz, k0, parity):
    """Mode labels (m, n, 0) and wavevectors (k0 m, k0 n, kz) of one Roberts block."""
    m, n = np.meshgrid(np.arange(-nmax, nmax + 1), np.arange(-nmax, nmax + 1),
                       indexing="ij")
    m, n = m.ravel(), n.ravel()
    keep = np.ones(m.size, dtype=bool)
    if parity is not None:
        keep &= (m + n) % 2 == parity
    if kz == 0:
        keep &= (m != 0) | (n != 0)
    m, n = m[keep], n[keep]
    lattice = np.stack([m, n, np.zeros_like(m)], axis=1)
    kphys = np.stack([k0 * m, k0 * n, np.full(m.size, float(kz))], axis=1)
    return lattice, kphys


def evolve_modes(mat, amp, t):
    """exp(mat t_i) amp for every t_i (rows)."""
    expm = scipy.sparse.linalg.expm_multiply
    if t[0] > 0:
        amp = expm(mat * t[0], amp)
    dt = np.diff(t)
    if np.allclose(dt, dt[0], rtol=1e-9, atol=0.0):
        return expm(mat, amp, start=0.0, stop=t[-1] - t[0], num=t.size, endpoint=True)
    out = np.empty((t.size, amp.size), dtype=complex)
    out[0] = amp
    for i, d in enumerate(dt):
        out[i + 1] = expm(mat * d, out[i])
    return out


def roberts_initial_value_brms(field, eta, t, nmax=None, v0=1.0, w0=math.sqrt(2.0)):
    """Exact B_rms(t) of Roberts flow I started from the field ``field(x, y, z)``.

    The growth rate measured from a finite run is not the leading eigenvalue:
    the seed projects on every mode, and over a finite window the decaying
    ones still bend ln B_rms (for the Beltrami seed of eq. 39 the kz = 0 half
    of the field decays as a 2-D anti-dynamo while the kz = +-1 half feeds the
    dynamo mode).  This evolves the seed's Fourier coefficients (a
    trigonometric polynomial with integer wavenumbers |k_i| <= 3, box 2 pi,
    zero mean) exactly under the Galerkin operator, block by block (kz,
    parity of m + n), and returns B_rms at the times ``t`` (increasing,
    starting at t[0] >= 0), so that a run and the exact solution can be
    fitted over the same window.  ``nmax=None`` uses :func:`roberts_default_nmax`.
    """
    nmax = roberts_default_nmax(eta / v0) if nmax is None else nmax
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0) or t[0] < 0:
        raise ValueError("t must be an increasing 1-d array of at least two times >= 0")
    kq, bq = fourier_coefficients(lambda x, y, z: field(x, y, z))
    if np.any(np.all(kq == 0, axis=1) & (np.abs(bq).max(axis=1) > 1e-12)):
        raise ValueError("the seed field has a mean (k = 0) component; "
                         "it is invariant and not part of the dynamo problem")
    power = np.zeros(t.size)
    for kz in np.unique(kq[:, 2]):
        for parity in (0, 1):
            sel = (kq[:, 2] == kz) & ((kq[:, 0] + kq[:, 1]) % 2 == parity)
            sel &= ~np.all(kq == 0, axis=1)
            if not np.any(sel):
                continue
            lattice, kphys = _roberts_lattice(nmax, kz, 1.0, parity)
            lookup = {tuple(l[:2]): i for i, l in enumerate(lattice)}
            e1, e2 = solenoidal_basis(kphys)
            amp = np.zeros(2 * lattice.shape[0], dtype=complex)
            for k, b in zip(kq[sel], bq[sel]):
                i = lookup[(k[0], k[1])]
                if abs(np.dot(kphys[i], b)) > 1e-10 * max(1.0, np.abs(b).max()):
                    raise ValueError("the seed field is not solenoidal")
                amp[2 * i], amp[2 * i + 1] = np.dot(e1[i], b), np.dot(e2[i], b)
            mat = roberts_operator(eta, kz=kz, nmax=nmax, v0=v0, w0=w0, parity=parity)
            traj = evolve_modes(mat, amp, t)
            power += np.sum(np.abs(traj) ** 2, axis=1)
    return np.sqrt(power)


def _field_coefficients(vec, kphys):
    """Fourier coefficients b_k (M, 3) of a field given in the solenoidal basis of kphys."""
    e1, e2 = solenoidal_basis(kphys)
    return vec[0::2, None] * e1 + vec[1::2, None] * e2


def _adjoint_field(mat, lam, kphys, b):
    """The left eigenvector at ``lam`` as a field w (M, 3), normalised to sum conj(w) . b = 1.

    In the orthonormal solenoidal basis the field inner product is the coefficient one, so
    w is the eigenvector of mat^H at conj(lam). First-order perturbation theory for this
    non-normal operator weights an operator error dL by w: d lam = <w, dL b> / <w, b>
    (analysis.mode_rates)."""
    mu, vec = scipy.sparse.linalg.eigs(mat.conj().T.tocsc(), k=1, sigma=np.conj(lam), tol=1e-12)
    if abs(mu[0] - np.conj(lam)) > 1e-8 * max(1.0, abs(lam)):
        raise RuntimeError(f"adjoint mode: found {mu[0]}, expected {np.conj(lam)}")
    w = _field_coefficients(vec[:, 0], kphys)
    return w / np.conj(np.sum(np.conj(w) * b))


def _start(mat) -> np.ndarray:
    """ARPACK's starting vector for an eigenmode. Without one it draws a random vector
    from OS entropy, and every process (every MPI rank) gets the mode with another phase:
    each rank then sampled a differently rotated field."""
    return np.ones(mat.shape[0], dtype=complex if np.iscomplexobj(mat.data) else float)


def _unit_mode(b: np.ndarray) -> np.ndarray:
    """``b`` scaled to unit norm with a fixed phase: its largest coefficient (the first of
    equal ones, compared to 10 digits) real and positive, so the mode is the same whatever
    phase the eigensolver returned."""
    b = b / math.sqrt(float((np.abs(b) ** 2).sum()))
    mag = np.round(np.abs(b).ravel(), 10)
    top = b.ravel()[int(np.argmax(mag))]
    return b * (np.conj(top) / abs(top))


def roberts_leading_mode(eta, kz=1, nmax=None, v0=1.0, w0=math.sqrt(2.0), adjoint=False):
    """The leading eigenmode of Roberts flow I at vertical wavenumber ``kz`` (box 2 pi, k0 = 1).

    Returns (lattice, b, lam) as :func:`abc_leading_mode`: integer wavevectors (m, n, kz),
    complex coefficients with B(x) = Re sum_k b_k exp(i k . x), sum |b_k|^2 = 1, and the
    eigenvalue (real for the leading Roberts mode), so that the B_rms of Re of the mode
    grows as exp(gamma t) from t = 0. The Beltrami seed (eq. 39) puts two thirds of its
    energy at kz = 0, which decays for ~15 time units before the growth rate is the
    eigenvalue's; seeded with the mode, a run measures the eigenvalue from its first units.
    With ``adjoint`` a fourth item is the adjoint mode w on the same lattice
    (``_adjoint_field``).
    """
    nmax = roberts_default_nmax(eta / v0) if nmax is None else int(nmax)
    lam = complex(roberts_eigenvalues(eta, kz=kz, nmax=nmax, v0=v0, w0=w0, n_modes=1)[0])
    best = None
    for parity in (0, 1):
        mat = roberts_operator(eta, kz=kz, nmax=nmax, v0=v0, w0=w0, parity=parity).tocsc().astype(complex)
        mu, vec = scipy.sparse.linalg.eigs(mat, k=1, sigma=lam, tol=1e-12, v0=_start(mat))
        if best is None or abs(mu[0] - lam) < abs(best[0] - lam):
            best = (mu[0], vec[:, 0], parity, mat)
    mu, v, parity, mat = best
    if abs(mu - lam) > 1e-8 * max(1.0, abs(lam)):
        raise RuntimeError(f"Roberts eigenmode at eta = {eta}: found {mu}, expected {lam}")
    lattice, kphys = _roberts_lattice(nmax, kz, 1.0, parity)
    lattice = lattice.copy()
    lattice[:, 2] = int(round(kz))
    b = _field_coefficients(v, kphys)
    # Every wavevector has kz > 0, so Re of the mode never mixes k with -k: its shape and
    # B_rms are those of the complex mode whatever its phase.
    b = _unit_mode(b)
    out = [lattice, b, lam]
    if adjoint:
        out.append(_adjoint_field(mat, lam, kphys, b))
    for arr in out[:2] + out[3:]:
        arr.setflags(write=False)
    return tuple(out)


@functools.lru_cache(maxsize=1024)
@_blas_limited
def _roberts_eigenvalues_cached(eta, kz, nmax, v0, w0, k0, n_modes,
                                dense_below, sigma, omega_cover):
    ev = []
    for parity in (0, 1):
        mat = roberts_operator(eta, kz=kz, nmax=nmax, v0=v0, w0=w0, k0=k0,
                               parity=parity)
        if mat.shape[0] <= dense_below:
            ev.append(dense_eigenvalues(mat)[:n_modes])
        else:
            ev.append(_shift_invert_eigenvalues(mat, n_modes, sigma,
                                                omega_cover)[0][:n_modes])
    out = _sort_desc(np.concatenate(ev))[:n_modes]
    out.setflags(write=False)
    return out


def roberts_eigenvalues(eta, kz=1, nmax=None, v0=1.0, w0=math.sqrt(2.0),
                        k0=1.0, n_modes=4, dense_below=300, sigma=None,
                        omega_cover=None):
    """Leading eigenvalues of the Roberts flow I induction operator.

    Complex array of length ``n_modes`` sorted by real part (descending); the
    real part is the growth rate of B_rms, the imaginary part the angular
    frequency.  The two parity blocks (m + n even / odd) are solved
    separately: densely (all eigenvalues) when a block has at most
    ``dense_below`` unknowns, otherwise (default for nmax >= 9) by certified
    shift-invert Arnoldi
    (real shift ``sigma``, default 0.3 v0, frequency band ``omega_cover``,
    default 1.0 v0 k0).  ``nmax=None`` uses :func:`roberts_default_nmax`.
    Cached in-process.
    """
    if nmax is None:
        nmax = roberts_default_nmax(eta / max(v0, 1e-300), k0)
    sigma = 0.3 * v0 if sigma is None else sigma
    omega_cover = 1.0 * v0 * k0 if omega_cover is None else omega_cover
    return np.array(_roberts_eigenvalues_cached(
        float(eta), float(kz), int(nmax), float(v0), float(w0), float(k0),
        int(n_modes), int(dense_below), float(sigma), float(omega_cover)))


def roberts_growth_rate(eta, kz=1, **kw):
    """Growth rate (real part of the leading eigenvalue), Roberts flow I."""
    kw.setdefault("n_modes", 1)
    return float(roberts_eigenvalues(eta, kz=kz, **kw)[0].real)


def roberts_critical_eta(kz=1, bracket=(0.1, 0.3), xtol=1e-10, **kw):
    """eta at which the leading Roberts growth rate crosses zero (brentq)."""
    return scipy.optimize.brentq(lambda e: roberts_growth_rate(e, kz=kz, **kw),
                                 *bracket, xtol=xtol)


# ---------------------------------------------------------------------------
# symmetry reduction (used for the ABC flow)
# ---------------------------------------------------------------------------

def _proper_signed_permutations():
    out = []
    for perm in itertools.permutations(range(3)):
        for sg in itertools.product((1, -1), repeat=3):
            R = np.zeros((3, 3), dtype=np.int64)
            for i, p in enumerate(perm):
                R[i, p] = sg[i]
            if round(np.linalg.det(R)) == 1:
                out.append(R)
    return out


def flow_symmetries(func, nsample=64, tol=1e-10, seed=12345):
    """Isometries of the 2*pi torus that leave the velocity field invariant.

    Candidates are g: r -> R r + s with R a proper signed permutation (the
    induction operator (B.grad)v - (v.grad)B is equivariant under any such
    map when v and B transform as vectors) and s in (pi/2) Z^3.  A candidate
    is a symmetry when R v(R^T (r - s)) = v(r) at random sample points.
    Returns a list of (R, s) with R an int 3x3 matrix and s an int 3-vector
    in units of pi/2 (so s is defined modulo 4).
    """
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.0, 2.0 * np.pi, (3, nsample))
    v = np.array(func(*r), dtype=float)
    els = []
    for R in _proper_signed_permutations():
        for s in itertools.product(range(4), repeat=3):
            s = np.array(s, dtype=np.int64)
            w = R @ np.array(func(*(R.T @ (r - 0.5 * np.pi * s[:, None]))))
            if np.allclose(w, v, atol=tol, rtol=0.0):
                els.append((R, s))
    return els


def _group_tables(els):
    """Multiplication table, element orders, characters of a finite group.

    Characters are obtained without any tabulated input: the regular
    representation is built from the multiplication table, a random complex
    combination of class sums (a normal element of the centre of the group
    algebra) is Schur-decomposed, and each eigenspace (an isotypic component of
    dimension d^2) gives chi(g) = tr(P U_reg(g)) / d.
    """
    n = len(els)
    key = {(R.tobytes(), tuple(s % 4)): i for i, (R, s) in enumerate(els)}
    mult = np.empty((n, n), dtype=np.int64)
    for i, (R1, s1) in enumerate(els):
        for j, (R2, s2) in enumerate(els):
            k = (R1 @ R2, (R1 @ s2 + s1) % 4)
            mult[i, j] = key[(k[0].tobytes(), tuple(k[1]))]
    ident = int(np.nonzero([(R == np.eye(3)).all() and not s.any()
                            for R, s in els])[0][0])
    inv = np.array([int(np.nonzero(mult[i] == ident)[0][0]) for i in range(n)])
    cls = -np.ones(n, dtype=np.int64)
    nc = 0
    for g in range(n):
        if cls[g] < 0:
            conj = mult[mult[:, g], inv]          # x g x^-1 for all x
            cls[np.unique(conj)] = nc
            nc += 1
    # regular representation: U_reg(g) e_h = e_{gh}
    ureg = np.zeros((n, n, n))
    for g in range(n):
        ureg[g, mult[g], np.arange(n)] = 1.0
    rng = np.random.default_rng(7)
    c = rng.normal(size=nc) + 1j * rng.normal(size=nc)
    Z = np.einsum("g,gij->ij", c[cls], ureg)
    T, Zs = scipy.linalg.schur(Z, output="complex")
    lam = np.diag(T)
    chars, done = [], np.zeros(n, dtype=bool)
    for i in range(n):
        if done[i]:
            continue
        idx = np.nonzero(np.abs(lam - lam[i]) < 1e-8 * max(1.0, abs(lam[i])))[0]
        done[idx] = True
        P = Zs[:, idx] @ Zs[:, idx].conj().T
        d = int(round(math.sqrt(idx.size)))
        if d * d != idx.size:
            raise RuntimeError("character computation failed")
        chi = np.einsum("ij,gji->g", P, ureg) / d
        chars.append((d, chi))
    chars.sort(key=lambda t: (t[0], -t[1].real.sum()))
    if sum(d * d for d, _ in chars) != n:
        raise RuntimeError("irreducible characters incomplete")
    order = np.ones(n, dtype=np.int64)
    for g in range(n):
        x = g
        while x != ident:
            x = mult[x, g]
            order[g] += 1
    return mult, inv, ident, order, chars


class SymmetryReduction:
    """Block-diagonalisation of a Fourier-Galerkin operator by flow symmetries.

    For every irreducible representation chi (dimension d) of the symmetry
    group G, the basis of one "row" of the irrep is the range of
    P = P_chi P_psi, with P_chi = (d/|G|) sum_g chi(g)* U(g) the isotypic
    projector and P_psi the projector on a character psi of a cyclic subgroup
    H that occurs once in chi restricted to H.  The operator L commutes with
    every U(g), so M = Q^H L Q (Q an orthonormal basis of range(P)) carries
    the chi-sector eigenvalues of L, a d-fold degenerate eigenvalue once.

    Reality: B is real, i.e. invariant under the antiunitary C: b_k ->
    conj(b_{-k}).  L commutes with C, and so does P when chi and psi are real
    (true for every irrep of the 24-element ABC group).  Q is then chosen
    C-invariant, which makes M a *real* matrix (half the storage, real LU).

    Q is assembled locally on the unions of a k-orbit with its mirror image
    (U(g) and C only move k inside such a set), batched over sets of equal
    size.
    """

    def __init__(self, lattice, els):
        lattice = np.asarray(lattice, dtype=np.int64)
        self.lattice = lattice
        n = lattice.shape[0]
        self.els = els
        mult, inv, ident, order, chars = _group_tables(els)
        self.chars = chars
        ng = len(els)
        e = np.stack(solenoidal_basis(lattice.astype(float)), axis=1)
        lo = lattice.min(axis=0)
        shape = lattice.max(axis=0) - lo + 1

        def index_of(kk):
            if np.any(kk - lo < 0) or np.any(kk - lo >= shape):
                raise ValueError("truncation not invariant under the symmetry")
            j = lookup[tuple((kk - lo).T)]
            if np.any(j < 0):
                raise ValueError("truncation not invariant under the symmetry")
            return j

        lookup = -np.ones(shape, dtype=np.int64)
        lookup[tuple((lattice - lo).T)] = np.arange(n)
        # image of each mode and its 2x2 transformation block for every g:
        # (gB)(r) = R B(R^T (r - s))  maps  b_k -> R b_k exp(-i Rk.s) at Rk
        imgs = np.empty((ng, n), dtype=np.int64)
        blocks = np.empty((ng, n, 2, 2), dtype=complex)
        for gi, (R, s) in enumerate(els):
            kr = lattice @ R.T
            j = index_of(kr)
            imgs[gi] = j
            phase = (-1j) ** ((kr @ s) % 4)
            Re = np.einsum("ab,nkb->nka", R.astype(float), e)   # R e_beta(k)
            blk = np.einsum("nak,nbk->nab", e[j], Re)           # e_a(Rk).R e_b(k)
            blocks[gi] = blk * phase[:, None, None]
        self.imgs, self.blocks = imgs, blocks
        # conjugation C: b_k -> conj(b_k) placed at -k, in the e(-k) basis
        neg = index_of(-lattice)
        self.neg = neg
        self.cblock = np.einsum("nak,nbk->nab", e[neg], e)       # real 2x2
        rep = np.minimum(imgs.min(axis=0), imgs[:, neg].min(axis=0))
        _, orbit = np.unique(rep, return_inverse=True)
        self.orbit = orbit
        # cyclic subgroup of maximal order, its characters exp(2 pi i j m/nh)
        h = int(np.argmax(order))
        nh = int(order[h])
        powers = [ident]
        for _ in range(nh - 1):
            powers.append(int(mult[powers[-1], h]))
        self.sectors = []
        for d, chi in chars:
            mults = np.rint([np.sum(chi[powers] * np.exp(
                -2j * np.pi * jj * np.arange(nh) / nh)).real / nh
                for jj in range(nh)]).astype(int)
            real_psi = [0] + ([nh // 2] if nh % 2 == 0 else [])
            cand = [jj for jj in real_psi if mults[jj] == 1] or \
                [jj for jj in range(nh) if mults[jj] == 1] or \
                [int(np.argmin(np.where(mults > 0, mults, 10 ** 6)))]
            jj = cand[0]
            coef = np.zeros(ng, dtype=complex)
            for m, pw in enumerate(powers):
                psi = np.exp(2j * np.pi * jj * m / nh)
                coef[mult[:, pw]] += (d / ng) * np.conj(chi) * np.conj(psi) / nh
            real = bool(np.all(np.abs(coef.imag) < 1e-12))
            if real:
                coef = coef.real.astype(complex)
            self.sectors.append((d, int(mults[jj]), coef, real))
        self._q = [None] * len(self.sectors)

    @_blas_limited
    def basis(self, isec):
        """Sparse orthonormal basis Q (2N x n_sector) of sector ``isec``;
        C-invariant (so that Q^H L Q is real) when the sector is real."""
        if self._q[isec] is not None:
            return self._q[isec]
        _, _, coef, real = self.sectors[isec]
        n = self.lattice.shape[0]
        orbit = self.orbit
        sizes = np.bincount(orbit)
        order = np.argsort(orbit, kind="stable")
        starts = np.concatenate([[0], np.cumsum(sizes)])
        pos = np.empty(n, dtype=np.int64)
        pos[order] = np.arange(n) - starts[orbit[order]]
        rows, cols, vals = [], [], []
        ncol = 0
        for s in np.unique(sizes):
            obs = np.nonzero(sizes == s)[0]
            loc = -np.ones(orbit.max() + 1, dtype=np.int64)
            loc[obs] = np.arange(obs.size)
            members = order[(starts[obs][:, None] + np.arange(s)[None, :])]
            sel = members.ravel()                       # modes in this class
            o = loc[orbit[sel]]
            p = pos[sel]
            nb = obs.size
            P = np.zeros((nb, 2 * s, 2 * s), dtype=complex)
            for gi in np.nonzero(np.abs(coef) > 1e-14)[0]:
                q = pos[self.imgs[gi, sel]]
                blk = coef[gi] * self.blocks[gi, sel]
                for a in range(2):
                    for b in range(2):
                        P[o, 2 * q + a, 2 * p + b] += blk[:, a, b]
            if real:
                # unitary W whose columns are C-invariant: for each pair
                # (k, -k) and component a, s+ = (e_ka + T e_ka)/sqrt2 and
                # i s- = i (e_ka - T e_ka)/sqrt2, T the real 2x2 map of C.
                # P' = W^H P W is then real; its real eigenvectors V' give
                # the C-invariant orthonormal basis W V' of range(P).
                W = np.zeros((nb, 2 * s, 2 * s), dtype=complex)
                q = pos[self.neg[sel]]
                first = p < q
                of, pf, qf = o[first], p[first], q[first]
                cb = self.cblock[sel][first]
                r2 = 1.0 / math.sqrt(2.0)
                for a in range(2):
                    W[of, 2 * pf + a, 2 * pf + a] = r2
                    W[of, 2 * pf + a, 2 * qf + a] = 1j * r2
                    for c in range(2):
                        W[of, 2 * qf + c, 2 * pf + a] = r2 * cb[:, c, a]
                        W[of, 2 * qf + c, 2 * qf + a] = -1j * r2 * cb[:, c, a]
                Pr = np.conj(np.swapaxes(W, 1, 2)) @ P @ W
                if np.abs(Pr.imag).max(initial=0.0) > 1e-10:
                    raise RuntimeError("sector projector does not commute "
                                       "with complex conjugation")
                Pr = 0.5 * (Pr.real + np.swapaxes(Pr.real, 1, 2))
                w, V = np.linalg.eigh(Pr)
                B = W @ V
            else:
                P = 0.5 * (P + np.conj(np.swapaxes(P, 1, 2)))
                w, B = np.linalg.eigh(P)
            if np.any((w > 1e-8) & (w < 1 - 1e-8)):
                raise RuntimeError("symmetry projector is not a projector")
            keep = w > 0.5
            oi, ji = np.nonzero(keep)
            if oi.size == 0:
                continue
            colid = ncol + np.arange(oi.size)
            ncol += oi.size
            grow = (2 * members[:, :, None] + np.arange(2)[None, None, :])
            grow = grow.reshape(nb, 2 * s)
            rows.append(grow[oi].ravel())
            cols.append(np.repeat(colid, 2 * s))
            vals.append(B[oi, :, ji].ravel())
        if ncol == 0:
            Q = scipy.sparse.csc_matrix((2 * n, 0), dtype=complex)
        else:
            Q = scipy.sparse.csc_matrix(
                (np.concatenate(vals),
                 (np.concatenate(rows), np.concatenate(cols))),
                shape=(2 * n, ncol))
            Q.data[np.abs(Q.data) < 1e-14] = 0.0
            Q.eliminate_zeros()
        self._q[isec] = Q
        return Q

    def reduce(self, mat, isec):
        """Q^H mat Q for sector ``isec`` (real when the sector is real)."""
        Q = self.basis(isec)
        m = (Q.conj().T @ (mat @ Q)).tocsc()
        if self.sectors[isec][3]:
            if m.nnz and np.abs(m.data.imag).max() > 1e-10 * max(
                    1.0, np.abs(m.data).max()):
                raise RuntimeError("reduced operator of a real sector is "
                                   "not real")
            m = m.real.tocsc()
        m.eliminate_zeros()
        return m


# ---------------------------------------------------------------------------
# ABC flow
# ---------------------------------------------------------------------------

def abc_velocity(A, B, C):
    """The ABC flow (eq. 43) as a function ``v(x, y, z)`` for ``fourier_coefficients``."""
    def f(x, y, z):
        return (A * np.sin(z) + C * np.cos(y),
                B * np.sin(x) + A * np.cos(z),
                C * np.sin(y) + B * np.cos(x))
    return f


def abc_lattice(nmax, truncation):
    """Integer wavevectors k != 0 of the ABC truncation: |k| <= nmax ("sphere") or
    |k_i| <= nmax ("cube"), shape (M, 3)."""
    r = np.arange(-nmax, nmax + 1)
    k = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    if truncation == "sphere":
        k = k[np.einsum("ij,ij->i", k, k) <= nmax * nmax]
    elif truncation != "cube":
        raise ValueError("truncation must be 'sphere' or 'cube'")
    return k[np.any(k != 0, axis=1)]          # zero-mean subspace


def abc_operator(eta, A=1 / SQRT3, B=1 / SQRT3, C=1 / SQRT3, nmax=12,
                 truncation="sphere"):
    """Full sparse ABC induction operator on the zero-mean solenoidal space."""
    ql, vq = fourier_coefficients(abc_velocity(A, B, C))
    lattice = abc_lattice(nmax, truncation)
    return induction_operator(lattice, lattice.astype(float), ql,
                              ql.astype(float), vq, eta)


def abc_default_nmax(rm):
    """Spherical truncation |k| <= nmax used by default at Rm = v_rms/eta.

    nmax = max(12, ceil(2 sqrt(Rm))): converged to better than 5e-5 in gamma
    for Rm <= 100 (v_rms = 1 units; see docs/reference_solver.md).
    """
    return max(12, int(math.ceil(2.0 * math.sqrt(rm))))


def _sector_names(red):
    names = []
    els = red.els
    o4 = [i for i, (R, s) in enumerate(els)
          if not np.array_equal(np.linalg.matrix_power(R, 2), np.eye(3))
          and np.array_equal(np.linalg.matrix_power(R, 4), np.eye(3))]
    for i, (d, chi) in enumerate(red.chars):
        if len(els) == 24 and o4:
            if d == 1:
                names.append("A1" if np.allclose(chi, 1) else "A2")
            elif d == 2:
                names.append("E")
            else:
                names.append("T1" if chi[o4[0]].real > 0 else "T2")
        else:
            names.append(f"chi{i}(d={d})")
    return names


@functools.lru_cache(maxsize=8)
@_blas_limited
def _abc_setup(A, B, C, nmax, truncation, use_symmetry):
    """eta-independent pieces: advection operator per symmetry sector and the
    |k|^2 of each sector basis vector (cached in-process)."""
    lattice = abc_lattice(nmax, truncation)
    ladv = abc_operator(0.0, A, B, C, nmax=nmax, truncation=truncation)
    k2 = np.repeat(np.einsum("ij,ij->i", lattice, lattice).astype(float), 2)
    sectors = []
    if use_symmetry:
        red = SymmetryReduction(lattice, flow_symmetries(abc_velocity(A, B, C)))
        names = _sector_names(red)
        for isec, (d, mult, _, _) in enumerate(red.sectors):
            Q = red.basis(isec)
            if Q.shape[1] == 0:
                continue
            m = red.reduce(ladv, isec)
            k2q = np.asarray((abs(Q).power(2).T @ k2)).ravel()
            sectors.append(dict(d=d, mult=mult, name=names[isec], adv=m,
                                k2=k2q))
    else:
        sectors.append(dict(d=1, mult=1, name="full", adv=ladv, k2=k2))
    # largest sectors first: they carry the leading mode at large Rm, which
    # makes the certification threshold for the others tighter
    sectors.sort(key=lambda s: -s["adv"].shape[0])
    return tuple(sectors)


def abc_spectrum(eta, A=1 / SQRT3, B=1 / SQRT3, C=1 / SQRT3, nmax=None,
                 n_modes=4, truncation="sphere", use_symmetry=True, sigma=None,
                 omega_cover=None, dense_below=600, sectors=None):
    """Leading zero-mean ABC eigenvalues with their symmetry sector.

    Returns (eigenvalues, sector names, degeneracies), ``n_modes`` entries
    sorted by real part (descending).  With ``use_symmetry`` the operator is
    block-diagonalised by the symmetry group of the flow (24 elements for
    A = B = C); each distinct eigenvalue appears once, its degeneracy d (the
    dimension of its irreducible representation, A1/A2: 1, E: 2, T1/T2: 3)
    is its multiplicity in the full operator.  Without symmetry degenerate
    eigenvalues are repeated.  ``sectors`` (e.g. ("A2",)) restricts the
    computation to some symmetry sectors.  ``nmax=None`` picks
    :func:`abc_default_nmax`.  Cached in-process (functools.lru_cache).
    """
    urms = math.sqrt(A * A + B * B + C * C)
    if nmax is None:
        nmax = abc_default_nmax(urms / eta)
    return _abc_spectrum_cached(
        float(eta), float(A), float(B), float(C), int(nmax), int(n_modes),
        truncation, bool(use_symmetry),
        0.15 * urms if sigma is None else float(sigma),
        0.6 * urms if omega_cover is None else float(omega_cover),
        int(dense_below), None if sectors is None else tuple(sectors))


@functools.lru_cache(maxsize=1024)
@_blas_limited
def _abc_spectrum_cached(eta, A, B, C, nmax, n_modes, truncation, use_symmetry,
                         sigma, omega_cover, dense_below, only):
    lam_all, sec_all, deg_all = [], [], []
    floor = None
    for sec in _abc_setup(A, B, C, nmax, truncation, use_symmetry):
        if only is not None and sec["name"] not in only:
            continue
        mat = (sec["adv"] - scipy.sparse.diags(eta * sec["k2"])).tocsc()
        if mat.shape[0] <= dense_below:
            lam = dense_eigenvalues(mat)
        else:
            lam, _ = _shift_invert_eigenvalues(mat, n_modes, sigma,
                                               omega_cover, floor=floor)
        lam = lam[:n_modes]
        lam_all.append(lam)
        sec_all += [sec["name"]] * lam.size
        deg_all.append(np.full(lam.size, sec["d"]))
        found = _sort_desc(np.concatenate(lam_all))
        floor = found[min(n_modes, found.size) - 1].real
    lam = np.concatenate(lam_all)
    sec = np.array(sec_all)
    deg = np.concatenate(deg_all)
    order = _sort_order(lam)[:n_modes]
    out = (lam[order], sec[order], deg[order])
    for arr in out:
        arr.setflags(write=False)
    return out


def abc_eigenvalues(eta, A=1 / SQRT3, B=1 / SQRT3, C=1 / SQRT3, nmax=None,
                    n_modes=4, **kw):
    """Leading eigenvalues of the ABC-flow induction operator (zero-mean).

    Complex array sorted by real part, descending; each symmetry-degenerate
    eigenvalue is listed once.  The three exact zero eigenvalues of the
    invariant uniform fields are not part of the problem solved (see module
    docstring).  Keywords: ``truncation`` ('sphere' |k| <= nmax, or 'cube'),
    ``use_symmetry`` (block-diagonalise by the 24-element symmetry group of
    the 1:1:1 flow; False solves the full operator), ``sigma`` (real shift of
    the shift-invert Arnoldi iteration, default 0.15 v_rms), ``omega_cover``
    (frequency band certified complete, default 0.6 v_rms k0), ``sectors``
    (restrict to some symmetry sectors, e.g. ("T1",)).  ``nmax=None`` uses
    :func:`abc_default_nmax`.  Results are cached in-process
    (functools.lru_cache).
    """
    lam, _, _ = abc_spectrum(eta, A=A, B=B, C=C, nmax=nmax, n_modes=n_modes,
                             **kw)
    return np.array(lam)


@functools.lru_cache(maxsize=16)
@_blas_limited
def abc_leading_mode(eta, A=1 / SQRT3, B=1 / SQRT3, C=1 / SQRT3, nmax=None, adjoint=False):
    """The leading zero-mean eigenmode of the ABC induction operator (box 2 pi, k0 = 1).

    Returns (lattice, b, lam): integer wavevectors (M, 3), complex Fourier coefficients
    b (M, 3) of the field, B(x) = Re sum_k b_k exp(i k . x), with sum |b_k|^2 = 1, and the
    eigenvalue. The mode is the eigenvector of the full (unreduced) operator at the
    leading eigenvalue of ``abc_eigenvalues``, found by shift-invert at that value; for an
    oscillatory mode the real field is Re of the complex one, whose B_rms then oscillates
    at twice the frequency. A seed that is the exact mode has no transient, so a run
    started from it measures the numerical growth-rate error from its first time units
    (runs/abc_flow/eigenmode_error.py). With ``adjoint`` a fourth item is the adjoint
    mode w on the same lattice (``_adjoint_field``).
    """
    urms = math.sqrt(A * A + B * B + C * C)
    nmax = abc_default_nmax(urms / eta) if nmax is None else int(nmax)
    lam = complex(abc_eigenvalues(eta, A=A, B=B, C=C, nmax=nmax, n_modes=2)[0])
    if lam.imag < 0.0:
        lam = lam.conjugate()
    lattice = abc_lattice(nmax, "sphere")
    mat = abc_operator(eta, A, B, C, nmax=nmax, truncation="sphere").tocsc().astype(complex)
    mu, vec = scipy.sparse.linalg.eigs(mat, k=1, sigma=lam, tol=1e-12, v0=_start(mat))
    if abs(mu[0] - lam) > 1e-8 * max(1.0, abs(lam)):
        raise RuntimeError(f"ABC eigenmode at eta = {eta}: found {mu[0]}, expected {lam}")
    b = _unit_mode(_field_coefficients(vec[:, 0], lattice.astype(float)))
    out = [lattice, b, lam]
    if adjoint:
        out.append(_adjoint_field(mat, lam, lattice.astype(float), b))
    for arr in out[:2] + out[3:]:
        arr.setflags(write=False)
    return tuple(out)


def abc_growth_rate_and_frequency(eta, **kw):
    """(gamma, omega) of the leading zero-mean ABC mode, omega >= 0."""
    lam = abc_eigenvalues(eta, n_modes=kw.pop("n_modes", 2), **kw)[0]
    return float(lam.real), float(abs(lam.imag))


def _abc_gamma_of_rm(rm, kw):
    A, B, C = (kw.get(c, 1 / SQRT3) for c in "ABC")
    eta = math.sqrt(A * A + B * B + C * C) / rm
    return abc_growth_rate_and_frequency(eta, **kw)[0]


def _abc_root(bracket, xtol, kw):
    kw = dict(kw)
    if kw.get("nmax") is None:
        # one truncation for the whole bracket (a smooth gamma(Rm))
        kw["nmax"] = abc_default_nmax(max(bracket))
    return scipy.optimize.brentq(_abc_gamma_of_rm, *bracket, args=(kw,),
                                 xtol=xtol)


def abc_window_onset(bracket=(12.0, 20.0), xtol=1e-5, **kw):
    """Rm = v_rms/eta (= 1/eta for v_rms = 1) at which an ABC window opens.

    Root (brentq) of the leading zero-mean growth rate inside ``bracket``
    (it must change sign there).  The default brackets the opening of the
    first window (Rm = 15.474, Rm_ref = 8.934); use ``bracket=(43, 46)`` for
    the second one (Rm = 44.26).  Keywords go to :func:`abc_spectrum`
    (``nmax`` defaults to abc_default_nmax(max(bracket))).
    """
    return _abc_root(bracket, xtol, kw)


def abc_window_close(bracket=(25.0, 36.0), xtol=1e-5, **kw):
    """Rm at which the first ABC dynamo window closes (gamma crosses zero
    from above; Rm = 30.41, Rm_ref = 17.55)."""
    return _abc_root(bracket, xtol, kw)


def abc_mode_transition(bracket=(38.0, 47.0), xtol=1e-3, **kw):
    """Rm at which the leading ABC mode changes branch between the two windows (41.68):
    its frequency drops from omega ~ 0.31 (the first window's branch) to ~ 0.075 (the
    second's). Paper Fig. 9 quotes Bouya & Dormy (2012), converted to this Rm, at
    41.65-41.74. The frequency jumps there, so the point is found by bisection on which
    branch leads, not by a smooth root finder."""
    kw = dict(kw)
    if kw.get("nmax") is None:
        kw["nmax"] = abc_default_nmax(max(bracket))
    A, B, C = (kw.get(c, 1 / SQRT3) for c in "ABC")
    vrms = math.sqrt(A * A + B * B + C * C)

    def omega(rm):
        return abc_growth_rate_and_frequency(vrms / rm, **kw)[1]

    lo, hi = bracket
    w_lo, w_hi = omega(lo), omega(hi)
    if not w_lo > 2.0 * w_hi:
        raise ValueError(f"no branch change in Rm {bracket}: omega {w_lo:.4f} -> {w_hi:.4f}")
    split = 0.5 * (w_lo + w_hi)
    while hi - lo > xtol:
        mid = 0.5 * (lo + hi)
        if omega(mid) > split:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
