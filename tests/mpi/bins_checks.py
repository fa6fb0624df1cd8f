"""Run under mpiexec: a time-bin scene (TimeBins:scheme = 'bins') on every rank of the
world, each rank then dumping its particles for the comparison with the 1-rank run that
``test_time_bins_ranks.py`` makes in its own process.

    mpiexec -n 2 python -m tests.mpi.bins_checks SCENE.toml OUT [SECTION:key=value ...]
    mpiexec -n 2 python -m tests.mpi.bins_checks --write-mid SCENE.toml OUT [...]
    mpiexec -n 2 python -m tests.mpi.bins_checks --restart FILE SCENE.toml OUT [...]

Every rank writes OUT/particles_<rank>.npz (every store field of its owned particles in
store order, the dark matter's prefixed 'dm.'); rank 0 prints one VERDICT line with the
time line's counters, the steps and what the domain did (migrations, ghosts). A failure on
one rank aborts every rank (``abort_on_error``), so nothing hangs.

``--write-mid``: the run also writes OUT/mid_hierarchy.hdf5, a restart file taken at the
first step from the fifth on that ends inside a top step with particles mid-step (the
condition of tests/scenes/test_time_bins.py's restart test, over every rank) after the
run's first pair-list build past the set-up's (so that the particles were placed, and the
slabs may have been re-balanced, at positions of the run), and names its step and the slab
edges then in the verdict (``restart_step``, ``restart_edges``). ``--restart FILE``: the run continues FILE.
Both write OUT/layer_<rank>.npz, the rank's pair list and ghost layer by ID (at the restart
file's step; as the restart rebuilt them).
"""
from __future__ import annotations

import json
import os
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

MID_FILE = "mid_hierarchy.hdf5"


def _dump_layer(sim, path: Path) -> None:
    """This rank's pair list and ghost layer by particle ID: each row's ID and its partners'
    IDs in list order, its build radius, and the ghosts' IDs in the layer's order (gas)."""
    if not sim.has_gas:
        return  # dark matter alone has no pair list
    d, s, pl = sim.domain, sim.store, sim.pairs
    ids = d.extend("ids", s.ids)
    np.savez(path, row_ids=s.ids, offsets=pl.offsets, partner_ids=ids[pl.nbr], Hb=pl.Hb,
             pos_build=pl.pos_build, ghost_ids=d.ghost_ids(),
             ghost_counts=np.asarray(d.ghost_counts))


def _run_writing_mid(sim, comm, out: Path) -> int:
    """``sim.run()`` with the restart file of the module docstring written on the way;
    returns its step (-1 if the run never met the condition) and the slab edges then."""
    from cosmo_spmhd.time_bins import TOP

    at, edges = -1, []
    sim.begin()
    while not sim.done:
        sim.advance()
        mid = comm.sum(sum(int(np.count_nonzero(t.ti_end != sim.bins.ti_current))
                           for t in sim.stores().values()))
        if at < 0 and sim.state.step >= 5 and 0 < sim.bins.ti_current < TOP and mid > 0 \
                and (sim.state.list_builds > 0 or not sim.has_gas):
            path = sim.write_snapshot(kind="restart")
            _dump_layer(sim, out / f"layer_{comm.rank}.npz")
            if comm.rank == 0:  # apart from any restart file the run writes later
                os.replace(path, out / MID_FILE)
            comm.barrier()
            at = sim.state.step
            edges = [float(e) for e in sim.domain.slabs.edges]
    sim.finish()
    return at, edges


def main(argv: list[str]) -> int:
    from cosmo_spmhd.config import load_scene
    from cosmo_spmhd.engine import Simulation
    from cosmo_spmhd.parallel.comm import world
    from cosmo_spmhd.parallel.failure import abort_on_error

    write_mid, restart = False, None
    if argv[0] == "--write-mid":
        write_mid, argv = True, argv[1:]
    elif argv[0] == "--restart":
        restart, argv = argv[1], argv[2:]
    scene_path, out, *overrides = argv
    comm = world()
    with abort_on_error(comm):
        sim = Simulation(load_scene(scene_path, overrides=overrides), out, comm=comm,
                         log=lambda *a: None, restart=restart)
        at, edges = -1, []
        if write_mid:
            at, edges = _run_writing_mid(sim, comm, Path(out))
        else:
            if restart is not None:  # the list and layer the restart rebuilt
                _dump_layer(sim, Path(out) / f"layer_{comm.rank}.npz")
            sim.run()
        fields = {}
        for prefix, store in (("", sim.store if sim.has_gas else None), ("dm.", sim.dm)):
            if store is not None:
                fields.update({prefix + k: v for k, v in store.arrays.items()})
        np.savez(Path(out) / f"particles_{comm.rank}.npz", **fields)
        result = dict(ranks=comm.size, steps=sim.state.step, list_builds=sim.state.list_builds,
                      counters=asdict(sim.bins.counters), migrated=sim.domain.migrated,
                      lowered=comm.sum(sim.domain.lowered),
                      n_ghost=comm.gather(sim.domain.n_ghost),
                      n_gas=comm.gather(sim.store.n if sim.has_gas else 0),
                      n_dm=comm.gather(sim.dm.n if sim.dm is not None else 0),
                      restart_step=at, restart_edges=edges, edges=[float(e) for e in sim.domain.slabs.edges])
        comm.barrier()
    if comm.rank == 0:
        print("VERDICT " + json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
