"""The haloes of a z = 0 box against Sheth-Tormen, and how much of its non-linear P(k)
their sampling explains (issue 21).

    python runs/cosmo/halo_sampling.py \\
        --snapshot runs/cosmo/output/production/2x64_eta0/snapshot_0010.hdf5 \\
        --pk runs/cosmo/results/pk_vs_camb/pk_vs_camb.json --run p3m

Above k ~ 0.2 / Mpc the z = 0 matter power is the one-halo term, sum_i M_i^2 |u_i(k)|^2 /
(rho_m^2 V), and in a 150 Mpc box that sum is carried by a few haloes above 10^14.5 Msun,
rare enough that one box's count is Poisson-limited. CAMB's halofit is the ensemble mean.
This script measures:

1. FoF groups (b = 0.2 mean dark-matter spacings) of the dark matter, their number above
   20 ... 3000 members against Sheth & Tormen (1999) with sigma(M) of the ICs' input
   spectrum, halo mass = FoF dark-matter mass x the box's total / dark-matter mass;
2. M_200m, R_200m and the NFW concentration from the half-mass radius of the groups with
   >= 100 members (the code's own halo interiors);
3. S = sum M^2 / V of the groups with >= 20 members against its Sheth-Tormen expectation,
   and the distribution of that ratio over Poisson draws of Sheth-Tormen catalogues in
   the same volume (how unusual the box is);
4. the one-halo power of the box's groups and of Sheth-Tormen, both with NFW profiles and
   the concentration-mass power law c = c_14 (M / 10^14 Msun)^-0.1 normalised on the
   measured concentrations (item 2), so that only the masses differ, and
   predicted = (P_lin + P_1h,box) / (P_lin + P_1h,ST): what P_run / P_halofit would be for
   a correct code in a box with these haloes, next to the measured raw ratio of
   pk_vs_camb.py (its JSON, ``--pk``; ``--run`` the label there).

Writes <out>/halo_sampling.md, .json (default runs/cosmo/results/halo_sampling/).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from cosmo_spmhd.analysis import halos  # noqa: E402
from cosmo_spmhd.cosmology.background import FLAMINGO, Cosmology  # noqa: E402
from cosmo_spmhd.io.snapshot import read_snapshot  # noqa: E402
from cosmo_spmhd.particles import DARK_MATTER, GAS  # noqa: E402
from ics.power_spectrum import LinearPowerSpectrum  # noqa: E402

N_MIN_FOF = 20
N_MIN_SO = 100
MASS_UNIT_MSUN = 1e10  # the runs/cosmo scenes' UnitMass (1e10 Msun)
C_SLOPE = -0.1         # d ln c / d ln M of the concentration-mass power law (its normalisation is measured)
N_POISSON = 4000


def _one_halo(k, M, c_of_M, rho_m, volume, radius_of_M):
    """sum (or integral, with weights) of M^2 u(k|M)^2 / (rho_m^2 V)."""
    out = np.zeros_like(k)
    for m, w in M:
        out += w * m * m * halos.nfw_fourier(k, radius_of_M(m), c_of_M(m)) ** 2
    return out / (rho_m * rho_m * volume)


def analyse(args) -> dict:
    snap = read_snapshot(args.snapshot, part_type=DARK_MATTER)
    L = float(snap.box_size[0])
    pos = np.asarray(snap.fields["pos"], dtype=np.float64)
    m_dm = float(np.mean(snap.fields["mass"]))
    a = float(snap.header["Scale-factor"])
    # Haloes hold gas in the cosmic ratio: halo mass = dark-matter mass x total / dark matter.
    gas = read_snapshot(args.snapshot, part_type=GAS).fields.get("mass")
    m_gas = 0.0 if gas is None else float(np.sum(gas))
    to_total = (float(np.sum(snap.fields["mass"])) + m_gas) / float(np.sum(snap.fields["mass"]))
    m_p = m_dm * to_total                        # halo mass per dark-matter member
    rho_m = float(np.sum(snap.fields["mass"])) * to_total / L ** 3
    n_side = round(len(pos) ** (1.0 / 3.0))
    b = 0.2 * L / n_side
    labels, sizes = halos.fof_groups(pos, L, b)

    P_lin = LinearPowerSpectrum(Cosmology(FLAMINGO))

    def radius_of(M, delta=200.0):
        return (3.0 * M / (4.0 * math.pi * delta * rho_m)) ** (1.0 / 3.0)

    def sigma_of(M):
        return P_lin.sigma((3.0 * M / (4.0 * math.pi * rho_m)) ** (1.0 / 3.0), a)

    # 1. mass function
    lnM = np.linspace(math.log(N_MIN_FOF * m_p), math.log(N_MIN_FOF * m_p * 1e4), 320)
    M_grid = np.exp(lnM)
    dndlnM = halos.sheth_tormen_dndlnM(M_grid, sigma_of, rho_m)
    table = []
    for n_min in (20, 50, 100, 300, 1000, 3000):
        above = lnM >= math.log(n_min * m_p)
        expected = float(np.trapezoid(dndlnM[above], lnM[above])) * L ** 3
        table.append({"n_min": n_min, "M_min_Msun": n_min * m_p * MASS_UNIT_MSUN,
                      "fof": int(np.sum(sizes >= n_min)), "sheth_tormen": expected})

    # 2. the haloes' interiors (pos already in the snapshot's comoving frame)
    so = halos.spherical_overdensity_haloes(pos, m_p, L, labels, sizes, rho_m, 200.0, N_MIN_SO)
    conc = [halos.concentration_from_half_mass(h.half_mass_radius / h.radius) for h in so]
    M_so = np.array([h.mass for h in so])
    # normalisation of c = c14 (M / 1e14 Msun)^C_SLOPE by the median over the measured haloes
    c14 = float(np.median(np.array(conc) / (M_so * MASS_UNIT_MSUN / 1e14) ** C_SLOPE))

    def c_of(M):
        return c14 * (M * MASS_UNIT_MSUN / 1e14) ** C_SLOPE

    # 3. sum M^2 / V and its Poisson distribution
    M_fof = sizes[sizes >= N_MIN_FOF] * m_p
    S_box = float(np.sum(M_fof ** 2)) / L ** 3
    S_st = float(np.trapezoid(dndlnM * M_grid ** 2, lnM))
    rng = np.random.default_rng(args.seed)
    counts = dndlnM * np.gradient(lnM) * L ** 3
    draws = np.array([np.sum(rng.poisson(counts) * M_grid ** 2) / L ** 3 / S_st
                      for _ in range(N_POISSON)])
    ratio = S_box / S_st

    # 4. one-halo power, the box's haloes against Sheth-Tormen
    pk = json.loads(Path(args.pk).read_text())
    k = np.asarray(pk["shells"]["k_per_Mpc"], dtype=np.float64)
    in_range = np.asarray(pk["shells"]["in_criterion_range"], dtype=bool)
    raw = np.asarray(pk["runs_measured"][args.run]["raw"], dtype=np.float64)
    Plin = np.asarray(pk["shells"]["P_camb_lin_zrun"], dtype=np.float64)
    weights = dndlnM * np.gradient(lnM)
    P1_st = _one_halo(k, zip(M_grid, weights), c_of, rho_m, 1.0, radius_of)
    P1_box = _one_halo(k, zip(M_fof, np.ones_like(M_fof)), c_of, rho_m, L ** 3, radius_of)
    predicted = (Plin + P1_box) / (Plin + P1_st)

    return {
        "command": "python runs/cosmo/halo_sampling.py " + " ".join(args.argv),
        "snapshot": str(args.snapshot), "z": 1.0 / a - 1.0, "box_Mpc": L, "n_side": n_side,
        "linking_length_Mpc": b, "halo_mass_per_member_Msun": m_p * MASS_UNIT_MSUN,
        "mass_function": table,
        "so_haloes": [{"M200m_Msun": h.mass * MASS_UNIT_MSUN, "R200m_Mpc": h.radius,
                       "n200": h.n_inside, "x_half": h.half_mass_radius / h.radius, "c": c}
                      for h, c in zip(so, conc)],
        "c14": c14, "c_slope": C_SLOPE,
        "sum_M2": {"box": S_box, "sheth_tormen": S_st, "ratio": ratio,
                   "poisson_median": float(np.median(draws)),
                   "poisson_16_84": [float(v) for v in np.percentile(draws, [16, 84])],
                   "poisson_fraction_at_or_below": float(np.mean(draws <= ratio)),
                   "fraction_of_expectation_above_5e14": float(
                       np.trapezoid((dndlnM * M_grid ** 2)[M_grid * MASS_UNIT_MSUN >= 5e14],
                                    lnM[M_grid * MASS_UNIT_MSUN >= 5e14]) / S_st)},
        "shells": {"k_per_Mpc": k.tolist(), "in_criterion_range": in_range.tolist(),
                   "raw_measured": raw.tolist(), "predicted": predicted.tolist(),
                   "P1h_over_Plin_st": (P1_st / Plin).tolist(),
                   "P1h_over_Plin_box": (P1_box / Plin).tolist()},
    }


def markdown(r: dict) -> str:
    s = r["sum_M2"]
    lines = [f"# Haloes of {r['snapshot']} (z = {r['z']:.2f}) and the box's one-halo power", "",
             f"`{r['command']}`", "",
             f"FoF b = 0.2 ({r['linking_length_Mpc']:.3f} Mpc) on the {r['n_side']}^3 dark matter of "
             f"the {r['box_Mpc']:g} Mpc box; halo mass per member {r['halo_mass_per_member_Msun']:.3g} "
             "Msun (dark matter x total / dark-matter mass of the box). Sheth-Tormen with sigma(M) of the ICs' "
             "input spectrum (EH98, A_s-normalised) at the snapshot's a.", "",
             "## Mass function", "",
             "| members >= | M >= [Msun] | FoF groups | Sheth-Tormen |", "|---|---|---|---|"]
    lines += [f"| {t['n_min']} | {t['M_min_Msun']:.3g} | {t['fof']} | {t['sheth_tormen']:.1f} |"
              for t in r["mass_function"]]
    lines += ["", f"## Interiors: {len(r['so_haloes'])} haloes with >= {N_MIN_SO} members", "",
              "NFW concentration from the half-mass radius inside R_200m (mean density 200 rho_m).", "",
              "| M_200m [Msun] | R_200m [Mpc] | members | r_half / R_200m | c_200m |", "|---|---|---|---|---|"]
    lines += [f"| {h['M200m_Msun']:.3g} | {h['R200m_Mpc']:.3f} | {h['n200']} | {h['x_half']:.3f} | {h['c']:.2f} |"
              for h in r["so_haloes"][:12]]
    lines += ["", f"Median-normalised c-M law used below: c = {r['c14']:.2f} (M / 10^14 Msun)^{r['c_slope']}.",
              "", "## The sum over haloes of M^2", "",
              f"S = sum M^2 / V over the groups with >= {N_MIN_FOF} members: {s['ratio']:.3f} of its "
              f"Sheth-Tormen expectation. Poisson draws of Sheth-Tormen catalogues in this volume "
              f"({N_POISSON}): median {s['poisson_median']:.3f}, 16-84 % {s['poisson_16_84'][0]:.3f}-"
              f"{s['poisson_16_84'][1]:.3f}; a fraction {s['poisson_fraction_at_or_below']:.3f} of them "
              f"have {s['ratio']:.3f} or less. Haloes above 5e14 Msun carry "
              f"{s['fraction_of_expectation_above_5e14']:.2f} of the expectation.", "",
              "## P_run / P_halofit: measured, and predicted from the box's haloes", "",
              "predicted = (P_lin + P_1h,box) / (P_lin + P_1h,ST), NFW profiles with the c-M law above.", "",
              "| k [1/Mpc] | P_1h,ST / P_lin | P_1h,box / P_lin | predicted | measured raw | measured / predicted |",
              "|---|---|---|---|---|---|"]
    sh = r["shells"]
    for i, kk in enumerate(sh["k_per_Mpc"]):
        if not sh["in_criterion_range"][i]:
            continue
        lines.append(f"| {kk:.4f} | {sh['P1h_over_Plin_st'][i]:.3f} | {sh['P1h_over_Plin_box'][i]:.3f} | "
                     f"{sh['predicted'][i]:.3f} | {sh['raw_measured'][i]:.3f} | "
                     f"{sh['raw_measured'][i] / sh['predicted'][i]:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--snapshot", required=True, type=Path)
    ap.add_argument("--pk", required=True, type=Path, help="pk_vs_camb.py's JSON for this snapshot")
    ap.add_argument("--run", default="p3m", help="the run's label in that JSON")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "halo_sampling")
    args = ap.parse_args(argv)
    args.argv = argv
    r = analyse(args)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "halo_sampling.json").write_text(json.dumps(r, indent=1))
    (args.out / "halo_sampling.md").write_text(markdown(r))
    print(markdown(r))


if __name__ == "__main__":
    main()
