"""Is every neighbour there, and how does the load age? (issue 20: the plumbing that changes
with N). A Roberts flow I run (Beltrami seed, the split-integrator defaults) in which, at
every K-th induction pass, the pair list the pass receives is compared with a brute-force
search (a periodic k-d tree over the positions and smoothing lengths the pass sees): a
pair with r_ij < max(H_i, H_j) missing from the list is a neighbour the scheme lost, i.e.
missed diffusion and faster growth. At the same passes the load's quality:

- density scatter std(rho) / <rho>;
- <|grad 1|> h, the kernel-weighted gradient of unity (zero on a perfect load), from the pass;
- the anisotropy of the neighbourhoods: the mean ratio of the largest to the smallest
  eigenvalue of M_i = sum_j V_j W_ij r_ij r_ij^T (1 for an isotropic neighbourhood).

    python runs/roberts_flow/pair_list_check.py --n 24 32 48 --t-end 40 --every 20

One table per N in results/load_quality/pair_list_n<N>.md.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from cosmo_spmhd.config import load_scene
from cosmo_spmhd.engine import Simulation
from cosmo_spmhd.kernels import evaluate

HERE = Path(__file__).parent
SPLIT = ["MHD:diffusion_integrator=rkl2", "MHD:cleaning_integrator=substeps"]


def brute_force(pos, h, gamma, box):
    """Pairs (i, j), i != j, with r_ij < max(H_i, H_j) (minimum image), their separations
    and the volume-weighted kernel sums of the second-moment matrices."""
    H = gamma * h
    tree = cKDTree(np.mod(pos, box), boxsize=box)
    ij = tree.query_pairs(float(H.max()), output_type="ndarray")
    d = pos[ij[:, 1]] - pos[ij[:, 0]]
    d -= box * np.round(d / box)
    r = np.sqrt((d * d).sum(axis=1))
    keep = r < np.maximum(H[ij[:, 0]], H[ij[:, 1]])
    return ij[keep], d[keep], r[keep]


def second_moment_anisotropy(n, ij, d, r, h, gamma, vol, kid):
    M = np.zeros((n, 3, 3))
    for a, b, sign in ((0, 1, 1.0), (1, 0, -1.0)):
        i, j = ij[:, a], ij[:, b]
        H = gamma * h[i]
        inside = r < H
        q = np.ascontiguousarray(r[inside] / H[inside])
        w, dw = np.empty_like(q), np.empty_like(q)
        evaluate(kid, q, 1.0, w, dw)  # w(q): W at unit support
        wt = vol[j[inside]] * w / H[inside] ** 3
        dd = d[inside] * sign
        np.add.at(M, i[inside], wt[:, None, None] * dd[:, :, None] * dd[:, None, :])
    ev = np.linalg.eigvalsh(M)
    return float(np.mean(ev[:, 2] / ev[:, 0]))


def check(sim, view, pairs, rows):
    s = sim.store
    n = s.n
    box = sim.box
    pos, h = view.pos[:n], view.h[:n]
    ij, d, r = brute_force(pos, h, sim.kernel.gamma, box)
    row = np.repeat(np.arange(pairs.n_rows, dtype=np.int64), pairs.counts())
    col = pairs.nbr.astype(np.int64)
    listed = np.minimum(row, col) * n + np.maximum(row, col)
    truth = np.minimum(ij[:, 0], ij[:, 1]).astype(np.int64) * n + np.maximum(ij[:, 0], ij[:, 1])
    missing = int((~np.isin(truth, listed)).sum())
    vol = s.mass / s.rho
    rows.append(dict(step=sim.state.step, t=sim.state.time, pairs=len(truth), missing=missing,
                     scatter=float(np.std(s.rho) / np.mean(s.rho)),
                     grad1=float(np.mean(np.linalg.norm(s.grad1, axis=1) * s.h)),
                     aniso=second_moment_anisotropy(n, ij, d, r, s.h, sim.kernel.gamma, vol,
                                                    sim.kernel.kid)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[24])
    ap.add_argument("--eta", type=float, default=0.15)
    ap.add_argument("--t-end", type=float, default=40.0)
    ap.add_argument("--every", type=int, default=20, help="check every K-th induction pass")
    ap.add_argument("--set", action="append", default=[], help="extra scene overrides")
    a = ap.parse_args(argv)
    out = HERE / "results" / "load_quality"
    out.mkdir(parents=True, exist_ok=True)
    for n in a.n:
        scene = load_scene(HERE / "roberts_beltrami.toml", overrides=SPLIT + a.set + [
            f"MHD:resistive_eta={a.eta}", f"InitialConditions:n_side={n}",
            f"TimeIntegration:time_end={a.t_end}", "Snapshots:delta_time=1000"])
        sim = Simulation(scene, HERE / "output" / f"pair_list_n{n}", log=lambda *x: None)
        rows, calls = [], [0]
        force = sim.mhd.force

        def checked_force(view, box, pairs, *args, **kwargs):
            out_ = force(view, box, pairs, *args, **kwargs)
            if calls[0] % a.every == 0:
                check(sim, view, pairs, rows)
            calls[0] += 1
            return out_

        # The scheme object is frozen (its options are fixed for the run); the check wraps
        # its pass from outside without changing what the pass computes.
        object.__setattr__(sim.mhd, "force", checked_force)
        t0 = time.perf_counter()
        sim.run()
        wall = time.perf_counter() - t0
        lines = [f"# Pair-list completeness and load quality, Roberts flow I, {n}^3 glass, "
                 f"eta = {a.eta:g}", "",
                 f"Command: `python runs/roberts_flow/pair_list_check.py --n {n} --eta {a.eta:g} "
                 f"--t-end {a.t_end:g} --every {a.every}`"
                 + "".join(f" `--set {x}`" for x in a.set)
                 + f"; {sim.state.step} steps, {sim.state.list_builds} list builds, "
                 f"{wall:.0f} s with the checks.", "",
                 "| step | t | pairs (brute force) | missing from the list | std(rho)/<rho> "
                 "| <\\|grad 1\\|> h | <lambda_max/lambda_min> |",
                 "|---|---|---|---|---|---|---|"]
        for r in rows:
            lines.append(f"| {r['step']} | {r['t']:.3f} | {r['pairs']} | {r['missing']} | "
                         f"{r['scatter']:.4f} | {r['grad1']:.4f} | {r['aniso']:.3f} |")
        total_missing = sum(r["missing"] for r in rows)
        lines += ["", f"Missing pairs over all {len(rows)} checks: {total_missing}."]
        (out / f"pair_list_n{n}.md").write_text("\n".join(lines) + "\n")
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
