"""Slices of particle fields by SPH interpolation, and time series of statistics, as PNG.

    cosmo-spmhd analyse map SNAPSHOT --field B --component y --axis z --at 0.05
        [--normalise-rms] [--npix 200] [--out FILE.png]
    cosmo-spmhd analyse timeseries OUTPUT_DIR --columns B_rms,OW_mean [--log] [--out FILE.png]

A slice value is the SPH interpolant A(x) = sum_j (m_j / rho_j) A_j W(|x - x_j|, h_j) on a
pixel grid in the plane ``axis = at * L`` (periodic images included). Vector fields are
drawn as one component or the magnitude, with streamlines of the in-plane components;
the error metrics (R0, R1, R2, OW) use a logarithmic colour scale.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numba as nb
import numpy as np

from ..kernels import Kernel, kernel_terms

_AXES = {"x": 0, "y": 1, "z": 2}
_LOG_FIELDS = {"R0", "R0_cut", "R2", "R2_cut", "OW"}


@nb.njit(cache=True)
def _deposit(kid, gamma, pos, h, weight, values, box, axis, u_ax, v_ax, at, npix, out, norm):
    """Scatter each particle whose kernel crosses the plane onto the pixels it covers."""
    Lu = box[u_ax]
    Lv = box[v_ax]
    du = Lu / npix
    dv = Lv / npix
    ncomp = values.shape[1]
    for j in range(pos.shape[0]):
        H = gamma * h[j]
        dz = pos[j, axis] - at
        dz -= box[axis] * np.floor(dz / box[axis] + 0.5)
        if abs(dz) >= H:
            continue
        R = math.sqrt(H * H - dz * dz)
        iu0 = int(math.floor((pos[j, u_ax] - R) / du))
        iu1 = int(math.floor((pos[j, u_ax] + R) / du))
        iv0 = int(math.floor((pos[j, v_ax] - R) / dv))
        iv1 = int(math.floor((pos[j, v_ax] + R) / dv))
        for iu in range(iu0, iu1 + 1):
            xu = (iu + 0.5) * du - pos[j, u_ax]
            pu = iu % npix
            for iv in range(iv0, iv1 + 1):
                xv = (iv + 0.5) * dv - pos[j, v_ax]
                r2 = xu * xu + xv * xv + dz * dz
                if r2 >= H * H:
                    continue
                W, _, _ = kernel_terms(kid, math.sqrt(r2), H)
                pv = iv % npix
                w = weight[j] * W
                norm[pu, pv] += w
                for c in range(ncomp):
                    out[pu, pv, c] += w * values[j, c]


def slice_field(pos, h, mass, rho, values, box, kernel: str | Kernel, axis: str, at: float,
                npix: int = 200):
    """SPH-interpolated slice: returns (grid [npix, npix, ncomp], unity [npix, npix], axes)."""
    k = kernel if isinstance(kernel, Kernel) else Kernel.from_name(kernel)
    if axis not in _AXES:
        raise ValueError(f"axis {axis!r}: allowed x, y, z")
    ax = _AXES[axis]
    u_ax, v_ax = [d for d in range(3) if d != ax]
    vals = np.asarray(values, dtype=np.float64)
    vals = vals.reshape(len(pos), -1)
    out = np.zeros((npix, npix, vals.shape[1]))
    norm = np.zeros((npix, npix))
    box = np.asarray(box, dtype=np.float64)
    _deposit(k.kid, k.gamma, np.ascontiguousarray(pos, dtype=np.float64), np.asarray(h, np.float64),
             np.asarray(mass / rho, np.float64), np.ascontiguousarray(vals), box, ax, u_ax, v_ax,
             float(at) * box[ax], npix, out, norm)
    return out, norm, (u_ax, v_ax)


def _snapshot_kernel(snap) -> str:
    name = snap.parameters.get("SPH:kernel", "cubic_spline")
    return name.decode() if isinstance(name, bytes) else str(name)


def _text(value):
    return value.decode() if isinstance(value, bytes) else value


def _slice_image(snap, field: str, component, axis: str, at: float, npix: int,
                 normalise_rms: bool):
    """One slice of ``field`` as an image (u along the first in-plane axis), its label, and
    the in-plane vector components for streamlines (None for scalars)."""
    f = snap.fields
    if field not in f:
        raise ValueError(f"field {field!r} is not in the snapshot; allowed: {sorted(f)}")
    values = np.asarray(f[field], dtype=np.float64)
    vector = values.ndim == 2 and values.shape[1] == 3
    box = np.asarray(snap.box_size, dtype=np.float64)
    grid, _, (u_ax, v_ax) = slice_field(f["pos"], f["h"], f["mass"], f["rho"], values, box,
                                        _snapshot_kernel(snap), axis, at, npix)
    label = field
    if vector:
        if component in (None, "norm"):
            img = np.linalg.norm(grid, axis=2)
            label = f"|{field}|"
        else:
            img = grid[:, :, _AXES[component]]
            label = f"{field}_{component}"
    else:
        img = grid[:, :, 0]
    if normalise_rms:
        V = f["mass"] / f["rho"]
        v2 = (values ** 2).reshape(len(V), -1).sum(axis=1)
        img = img / math.sqrt((V * v2).sum() / V.sum())
        label += " / rms"
    if field in _LOG_FIELDS:
        img = np.where(img > 0, img, np.nan)
    stream = (grid[:, :, u_ax], grid[:, :, v_ax]) if vector else None
    signed = not (field in _LOG_FIELDS or (vector and component in (None, "norm")))
    return img, label, stream, signed, (u_ax, v_ax), box


def _colour_scale(images, log: bool, signed: bool) -> dict:
    """Keyword arguments of imshow shared by ``images`` (one scale for a column of panels).
    Log scales span at most three decades below the largest value (a metric's kernel tails
    would otherwise stretch it to 1e-6); linear ones clip at the 99.5th percentile of |value|
    so that one hot spot does not wash out the other panels."""
    allv = np.concatenate([i[np.isfinite(i)].ravel() for i in images] + [np.empty(0)])
    if log:
        from matplotlib.colors import LogNorm

        hi = float(allv.max()) if allv.size else 1.0
        lo = max(float(np.percentile(allv, 1)) if allv.size else hi * 1e-3, hi * 1e-3)
        return dict(norm=LogNorm(vmin=lo, vmax=hi), cmap="viridis")
    lim = float(np.percentile(np.abs(allv), 99.5)) if allv.size else 0.0
    if signed and lim > 0:
        return dict(vmin=-lim, vmax=lim, cmap="RdBu_r")
    return dict(cmap="viridis")


def _draw(ax, img, stream, box, axes_uv, scale: dict):
    u_ax, v_ax = axes_uv
    npix = img.shape[0]
    im = ax.imshow(img.T, origin="lower", extent=(0, box[u_ax], 0, box[v_ax]), **scale)
    if stream is not None:
        u = (np.arange(npix) + 0.5) * box[u_ax] / npix
        v = (np.arange(npix) + 0.5) * box[v_ax] / npix
        ax.streamplot(u, v, stream[0].T, stream[1].T, color="k", linewidth=0.5, density=1.0,
                      arrowsize=0.6)
    names = "xyz"
    ax.set_xlabel(names[u_ax])
    ax.set_ylabel(names[v_ax])
    return im


def _run_caption(snap) -> str:
    p = snap.parameters
    return (f"N = {_text(p.get('InitialConditions:n_side', '?'))}^3, "
            f"eta = {_text(p.get('MHD:resistive_eta', '?'))}, t = {snap.time:.3g}")


def render_map(snapshot: str, field: str, *, component: str | None = None, axis: str = "z",
               at: float = 0.05, npix: int = 200, normalise_rms: bool = False,
               out: str | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io.snapshot import read_snapshot

    snap = read_snapshot(snapshot)
    try:
        img, label, stream, signed, axes_uv, box = _slice_image(snap, field, component, axis,
                                                                at, npix, normalise_rms)
    except ValueError as err:
        raise ValueError(f"{snapshot}: {err}") from None
    fig, ax = plt.subplots(figsize=(6.2, 5.2))
    im = _draw(ax, img, stream, box, axes_uv, _colour_scale([img], field in _LOG_FIELDS, signed))
    fig.colorbar(im, ax=ax, label=label)
    ax.set_title(f"{Path(snapshot).name}: {label} at {axis} = {at:g} L\n{_run_caption(snap)}",
                 fontsize=9)
    fig.tight_layout()
    path = Path(out) if out else Path(snapshot).with_name(
        f"{Path(snapshot).stem}_{field}{'_' + component if component else ''}_{axis}{at:g}.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def render_panels(snapshots: list[str], columns: list[tuple[str, str | None, bool]], out: str,
                  *, axis: str = "z", at: float = 0.05, npix: int = 160,
                  title: str = "") -> Path:
    """A figure with one row per snapshot and one column per (field, component,
    normalise_rms); each column shares one colour scale, so the rows compare directly
    (the paper's Fig. 5, 7 and 11 layout)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io.snapshot import read_snapshot

    snaps = [read_snapshot(s) for s in snapshots]
    cells = [[_slice_image(sn, f, c, axis, at, npix, norm) for f, c, norm in columns]
             for sn in snaps]
    nr, nc = len(snaps), len(columns)
    fig, axs = plt.subplots(nr, nc, figsize=(3.9 * nc + 0.4, 3.3 * nr + 0.5), squeeze=False,
                            layout="constrained")
    for j, (field, _, _) in enumerate(columns):
        imgs = [cells[i][j][0] for i in range(nr)]
        scale = _colour_scale(imgs, field in _LOG_FIELDS, cells[0][j][3])
        for i in range(nr):
            img, label, stream, _, axes_uv, box = cells[i][j]
            im = _draw(axs[i, j], img, stream, box, axes_uv, scale)
            axs[i, j].set_title(f"{label}: {_run_caption(snaps[i])}", fontsize=8)
        fig.colorbar(im, ax=list(axs[:, j]), label=cells[0][j][1], shrink=0.9, pad=0.02)
    if title:
        fig.suptitle(f"{title} (slice {axis} = {at:g} L)", fontsize=10)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return Path(out)


def render_timeseries(output_dir: str, columns: list[str], *, log: bool = False,
                      out: str | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io.statistics import read_statistics, statistics_columns

    path = Path(output_dir) / "statistics.txt"
    s = read_statistics(path)
    meta = {c.name: c for c in statistics_columns(path)}
    missing = [c for c in columns if c not in meta]
    if missing:
        raise ValueError(f"columns {missing} not in {path}; allowed: {sorted(meta)}")
    fig, ax = plt.subplots(figsize=(7, 4))
    for c in columns:
        y = s[c]
        unit = f" [{meta[c].unit}]" if meta[c].unit else ""
        (ax.semilogy if log else ax.plot)(s["t"], y, label=f"{c}{unit}")
    ax.set_xlabel("t")
    ax.legend(fontsize=8)
    ax.set_title(str(output_dir), fontsize=9)
    fig.tight_layout()
    target = Path(out) if out else Path(output_dir) / f"timeseries_{'_'.join(columns)}.png"
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


def main_map(argv) -> int:
    p = argparse.ArgumentParser(prog="cosmo-spmhd analyse map")
    p.add_argument("snapshot")
    p.add_argument("--field", required=True)
    p.add_argument("--component", choices=["x", "y", "z", "norm"])
    p.add_argument("--axis", default="z", choices=["x", "y", "z"])
    p.add_argument("--at", type=float, default=0.05, help="slice position, fraction of the box")
    p.add_argument("--npix", type=int, default=200)
    p.add_argument("--normalise-rms", action="store_true")
    p.add_argument("--out")
    a = p.parse_args(argv)
    print(render_map(a.snapshot, a.field, component=a.component, axis=a.axis, at=a.at,
                     npix=a.npix, normalise_rms=a.normalise_rms, out=a.out))
    return 0


def main_timeseries(argv) -> int:
    p = argparse.ArgumentParser(prog="cosmo-spmhd analyse timeseries")
    p.add_argument("output_dir")
    p.add_argument("--columns", required=True, help="comma-separated statistics columns")
    p.add_argument("--log", action="store_true")
    p.add_argument("--out")
    a = p.parse_args(argv)
    print(render_timeseries(a.output_dir, a.columns.split(","), log=a.log, out=a.out))
    return 0
