"""Initial conditions written with swiftsimio's own IC writer (``swiftsimio.Writer``), as a
SWIFT user makes them: the independent path into this code that tests/io and
runs/cosmo/outside_tools.py exercise. Needs swiftsimio (the ``test`` extra)."""
from __future__ import annotations

import h5py
import numpy as np


def cosmo_array(values, unit, a=1.0, exponent=0.0):
    """A comoving swiftsimio array of ``values`` in ``unit`` (a-scale exponent ``exponent``)."""
    from swiftsimio import cosmo_array as _array

    # A copy: the writer converts its input to its unit system in place.
    return _array(np.array(values, dtype=np.float64), unit, comoving=True,
                  scale_factor=a, scale_exponent=exponent)


def write_cosmo_ics(path, ics, *, physical_u: bool):
    """Gas and dark matter in swiftsimio's cosmo_units (Mpc, 1e10 Msun, km/s), comoving
    coordinates and smoothing lengths, peculiar velocities (SWIFT's IC convention). The
    internal energy as u_c with a-exponent -2, or (``physical_u``) as the physical u with
    a-exponent 0. B (which swiftsimio.Writer does not write) added with h5py."""
    from swiftsimio import Writer
    from swiftsimio.metadata.writer.unit_systems import cosmo_units

    a = float(ics.a)
    w = Writer(unit_system=cosmo_units, scale_factor=a,
               boxsize=cosmo_array([ics.box] * 3, "Mpc", a, 1.0))
    for group, s in ((w.gas, ics.gas), (w.dark_matter, ics.dark_matter)):
        group.coordinates = cosmo_array(s.pos, "Mpc", a, 1.0)
        group.velocities = cosmo_array(s.vel, "km/s", a, 0.0)
        group.masses = cosmo_array(s.mass, "1e10*Msun", a, 0.0)
        group.particle_ids = s.ids
    g = ics.gas
    w.gas.smoothing_lengths = cosmo_array(g.smoothing_length, "Mpc", a, 1.0)
    if physical_u:
        w.gas.internal_energy = cosmo_array(g.internal_energy / a ** 2, "km**2/s**2", a, 0.0)
    else:
        w.gas.internal_energy = cosmo_array(g.internal_energy, "km**2/s**2", a, -2.0)
    w.write(str(path))
    with h5py.File(path, "r+") as f:
        d = f["PartType0"].create_dataset("MagneticFluxDensities", data=g.magnetic_field)
        for key, e in zip(("U_M", "U_L", "U_t", "U_I", "U_T"), (1, 0, -2, -1, 0)):
            d.attrs[f"{key} exponent"] = np.array([float(e)])
        d.attrs["a-scale exponent"] = np.array([-2.0])
