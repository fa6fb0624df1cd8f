"""The worker of tests/mpi/test_cosmo_ranks.py, run under ``mpiexec -n N``:

    python -m tests.mpi.cosmo_rank_checks SCENE OUT REFERENCE_SNAPSHOT

runs a cosmological scene (gas, dark matter, PM gravity, comoving integration) on N ranks
and compares every gas and dark-matter particle, by ID, with the final snapshot of the
serial run. Each rank asserts the all-reduced verdict; rank 0 prints the numbers.
"""
from __future__ import annotations

import sys

import numpy as np

from cosmo_spmhd.parallel.comm import world
from tests.mpi.rank_checks import _max_rel, _report, _verdict

# State kept in double precision in the snapshot (restart state), per particle type.
GAS_FIELDS = ("pos", "vel", "u", "B_over_rho", "psi_hat")
DM_FIELDS = ("pos", "vel")
TOLERANCE = 1e-9


def _worst(comm, store, ref, names) -> float:
    order = np.argsort(ref.fields["ids"])
    rows = order[np.searchsorted(ref.fields["ids"], store.ids, sorter=order)]
    _verdict(comm, bool(np.array_equal(ref.fields["ids"][rows], store.ids)),
             "particle IDs missing from the reference")
    worst = 0.0
    for name in names:
        mine = store.arrays[name][:store.n]
        if name == "pos":  # periodic: compare the minimum-image difference
            d = (mine - ref.fields[name][rows] + 0.5 * ref.box_size) % ref.box_size - 0.5 * ref.box_size
            worst = max(worst, float(np.abs(d).max() / ref.box_size.max()) if store.n else 0.0)
        else:
            worst = max(worst, _max_rel(mine, ref.fields[name][rows]))
    return comm.max(worst)


def main(argv: list[str]) -> int:
    from cosmo_spmhd.config import load_scene
    from cosmo_spmhd.engine import Simulation
    from cosmo_spmhd.io.snapshot import read_snapshot
    from cosmo_spmhd.particles import DARK_MATTER

    scene_path, out, ref_path = argv
    comm = world()
    sim = Simulation(load_scene(scene_path), out, comm=comm, log=lambda *a: None)
    sim.run()
    # The snapshot holds u = p / a: compare the stores in the same form.
    a = float(np.exp(sim.state.time))
    stores = sim.cosmology.peculiar_stores(sim.stores(), a)
    gas = _worst(comm, stores[0], read_snapshot(ref_path), GAS_FIELDS)
    dm = _worst(comm, stores[DARK_MATTER], read_snapshot(ref_path, part_type=DARK_MATTER), DM_FIELDS)
    result = dict(ranks=comm.size, steps=sim.state.step, a=a, gas_max_rel_diff=gas,
                  dm_max_rel_diff=dm, n_gas=comm.sum(sim.store.n), n_dm=comm.sum(sim.dm.n),
                  migrated=sim.domain.migrated, n_ghost=comm.gather(sim.domain.n_ghost))
    _report(comm, **result)
    _verdict(comm, max(gas, dm) < TOLERANCE, f"max relative difference gas {gas:.3e}, dm {dm:.3e}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
