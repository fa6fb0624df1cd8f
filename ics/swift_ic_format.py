"""Initial conditions in SWIFT's HDF5 IC format: writer and reader.

Layout written (one file):

- ``/Header``: ``BoxSize`` (f8[3]), ``NumPart_ThisFile``, ``NumPart_Total``,
  ``NumPart_Total_HighWord`` (7 types, as SWIFT), ``MassTable`` (zeros: masses are
  per particle), ``Flag_Entropy_ICs`` (0: ``InternalEnergy`` holds energies, not
  entropies), ``NumFilesPerSnapshot`` = 1, ``Time`` = ``Scale-factor`` = a,
  ``Redshift``, ``Dimension`` = 3;
- ``/Units``: the five base units in cgs, so that SWIFT converts to its own internal
  units and swiftsimio attaches units;
- ``/Cosmology``: ``Cosmology.swift_attributes`` (swiftsimio builds its astropy cosmology
  from it);
- ``/PartType0`` (gas): ``Coordinates``, ``Velocities``, ``Masses``, ``ParticleIDs``,
  ``InternalEnergy``, ``SmoothingLength`` (SWIFT's singular IC names) and, if present,
  ``MagneticFluxDensities`` (the name SWIFT's direct-induction flavour reads);
  ``/PartType1`` (dark matter): the first four.

Conventions of the values: comoving coordinates and smoothing lengths, peculiar
velocities u = a dx/dt (SWIFT's IC convention; no Gadget sqrt(a) factor), no h factors
(SWIFT's ``cleanup_h_factors`` and ``cleanup_velocity_factors`` both off), comoving
internal energy u_c and comoving B_c. Every dataset carries the unit-exponent and
``"a-scale exponent"`` attributes (``cosmo_spmhd.comoving.a_exponents``), which SWIFT
ignores and swiftsimio needs.

``read_swift_ics`` reads such files and files of other generators: masses from
``MassTable`` when a species has no ``Masses`` dataset, values converted from the
file's ``/Units`` (if any) to ours, and the Gadget conventions undone on request
(``h_factors=True`` divides lengths and masses by h; ``gadget_velocities=True``
multiplies velocities by sqrt(a)).
"""
from __future__ import annotations

import os

import h5py
import numpy as np

from cosmo_spmhd.cosmology.comoving import a_exponents
from cosmo_spmhd.io.attributes import (UNIT_KEYS, UNIT_ORDER, bytes_attr, cgs_expression,
                                     cgs_factor, set_attrs, unwrap)
from cosmo_spmhd.cosmology.units import COSMO_UNITS, UNIT_EXPONENTS, UnitSystem

from .cosmological import CosmologicalICs, ParticleSet

__all__ = ["write_swift_ics", "read_swift_ics", "IC_FIELDS"]

_N_TYPES = 7

# attribute of ParticleSet -> (IC dataset name, unit exponents, a-exponent key, dtype)
IC_FIELDS = {
    "pos": ("Coordinates", UNIT_EXPONENTS["length"], "Coordinates", "f8"),
    "vel": ("Velocities", UNIT_EXPONENTS["velocity"], "Velocities", "f4"),
    "mass": ("Masses", UNIT_EXPONENTS["mass"], "Masses", "f4"),
    "ids": ("ParticleIDs", (0, 0, 0, 0, 0), "ParticleIDs", "u8"),
    "internal_energy": ("InternalEnergy", UNIT_EXPONENTS["specific_energy"], "InternalEnergies", "f4"),
    "smoothing_length": ("SmoothingLength", UNIT_EXPONENTS["length"], "SmoothingLengths", "f4"),
    "magnetic_field": ("MagneticFluxDensities", UNIT_EXPONENTS["magnetic_field"],
                       "MagneticFluxDensities", "f4"),
}
_REQUIRED = ("pos", "vel", "ids")


def _dataset_attrs(exps, a_exp: float, units: dict, a: float) -> dict:
    conv = cgs_factor(units, exps)
    attrs = {f"{k} exponent": np.array([float(e)]) for k, e in zip(UNIT_ORDER, exps)}
    attrs.update({
        "a-scale exponent": np.array([a_exp]),
        "h-scale exponent": np.array([0.0]),
        "Value stored as physical": np.array([0], dtype="i4"),
        "Property can be converted to comoving": np.array([1], dtype="i4"),
        "Conversion factor to CGS (not including cosmological corrections)": np.array([conv]),
        "Conversion factor to physical CGS (including cosmological corrections)":
            np.array([conv * a ** a_exp]),
        "Expression for physical CGS units": bytes_attr(cgs_expression(exps, a_exp)),
    })
    return attrs


def write_swift_ics(path, ics: CosmologicalICs, cosmology, *, double_precision: bool = False,
                    units: UnitSystem = COSMO_UNITS, a_end: float = 1.0) -> None:
    """Write ``ics`` to ``path`` (atomically: a temporary file, then a rename).

    Single precision for everything but coordinates and IDs unless ``double_precision``.
    """
    species = [(0, ics.gas), (1, ics.dark_matter)]
    exps_a = a_exponents(ics.gamma)
    cgs = units.cgs_base_units()
    num = np.zeros(_N_TYPES, dtype="i8")
    for t, s in species:
        if s is not None:
            num[t] = s.n
    tmp = f"{path}.tmp"
    try:
        with h5py.File(tmp, "w") as f:
            set_attrs(f.create_group("Header"), {
                "BoxSize": np.full(3, float(ics.box)),
                "NumPart_ThisFile": num,
                "NumPart_Total": (num & 0xFFFFFFFF).astype("u4"),
                "NumPart_Total_HighWord": (num >> 32).astype("u4"),
                "MassTable": np.zeros(_N_TYPES),
                "Flag_Entropy_ICs": np.zeros(_N_TYPES, dtype="i4"),
                "NumFilesPerSnapshot": np.array([1], dtype="i4"),
                "ThisFile": np.array([0], dtype="i4"),
                "Time": float(ics.a),
                "Scale-factor": float(ics.a),
                "Redshift": float(ics.redshift),
                "Dimension": np.array([3], dtype="i4"),
                "CanHaveTypes": (num > 0).astype("i4"),
                "OutputType": "FullVolume",
                "RunName": "cosmological initial conditions",
                "Code": "cosmo_spmhd",
            })
            set_attrs(f.create_group("Units"), {UNIT_KEYS[k]: float(cgs[k]) for k in UNIT_ORDER})
            set_attrs(f.create_group("Code"), {"Code": "SWIFT", "Code name": "cosmo_spmhd"})
            set_attrs(f.create_group("Cosmology"),
                       cosmology.swift_attributes(ics.a, ics.a, a_end))
            for t, s in species:
                if s is None:
                    continue
                g = f.create_group(f"PartType{t}")
                for attr, (name, exps, a_key, dtype) in IC_FIELDS.items():
                    value = getattr(s, attr)
                    if value is None:
                        continue
                    if double_precision and dtype == "f4":
                        dtype = "f8"
                    d = g.create_dataset(name, data=np.asarray(value).astype(dtype))
                    set_attrs(d, _dataset_attrs(exps, exps_a[a_key], cgs, float(ics.a)))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _file_units_ratio(f, exps, units: UnitSystem) -> float:
    """Factor from the file's internal units to ours for a quantity with ``exps``."""
    if "Units" not in f:
        return 1.0
    file_cgs = {k: float(unwrap(f["Units"].attrs[UNIT_KEYS[k]])) for k in UNIT_ORDER}
    return cgs_factor(file_cgs, exps) / cgs_factor(units.cgs_base_units(), exps)


def read_swift_ics(path, *, h_factors: bool = False, gadget_velocities: bool = False,
                   gamma: float = 5.0 / 3.0, units: UnitSystem = COSMO_UNITS) -> CosmologicalICs:
    """Gas and dark matter from a SWIFT (or Gadget-HDF5) IC file, in our internal units."""
    with h5py.File(path, "r") as f:
        if "Header" not in f:
            raise ValueError(f"{path}: no /Header group; not a SWIFT/Gadget HDF5 IC file")
        hdr = {k: unwrap(v) for k, v in f["Header"].attrs.items()}
        for key in ("BoxSize", "NumPart_ThisFile"):
            if key not in hdr:
                raise ValueError(f"{path}: /Header lacks the required attribute {key!r}")
        if int(np.atleast_1d(hdr.get("NumFilesPerSnapshot", 1))[0]) != 1:
            raise ValueError(f"{path}: NumFilesPerSnapshot = {hdr['NumFilesPerSnapshot']!r}; "
                             "only single-file ICs are supported")
        flag = np.atleast_1d(hdr.get("Flag_Entropy_ICs", 0))
        if np.any(flag != 0):
            raise ValueError(f"{path}: Flag_Entropy_ICs = {flag.tolist()}; entropy ICs are not supported")
        a = float(hdr.get("Scale-factor", hdr.get("Time", 1.0)))
        h = 1.0
        if h_factors:
            if "Cosmology" in f and "h" in f["Cosmology"].attrs:
                h = float(unwrap(f["Cosmology"].attrs["h"]))
            elif "HubbleParam" in hdr:
                h = float(hdr["HubbleParam"])
            else:
                raise ValueError(f"{path}: h_factors=True but neither /Cosmology h nor "
                                 "/Header HubbleParam is present")
        box = np.atleast_1d(np.asarray(hdr["BoxSize"], dtype=np.float64))
        box = float(box[0]) * _file_units_ratio(f, UNIT_EXPONENTS["length"], units) / h
        mass_table = np.atleast_1d(np.asarray(hdr.get("MassTable", np.zeros(_N_TYPES)), dtype=np.float64))
        sets = {}
        for t in (0, 1):
            name = f"PartType{t}"
            if name not in f:
                continue
            g = f[name]
            values = {}
            for attr, (dname, exps, _, _) in IC_FIELDS.items():
                if dname not in g:
                    continue
                v = g[dname][...]
                if attr == "ids":
                    values[attr] = v.astype(np.uint64)
                    continue
                v = v.astype(np.float64) * _file_units_ratio(f, exps, units)
                # Gadget units: length Mpc/h, mass Msun/h, time (Mpc/h)/(km/s)
                v /= h ** (exps[0] + exps[1] + exps[2])
                if attr == "vel" and gadget_velocities:
                    v *= np.sqrt(a)
                values[attr] = v
            missing = [IC_FIELDS[k][0] for k in _REQUIRED if k not in values]
            if missing:
                raise ValueError(f"{path}: /{name} lacks the datasets {missing}")
            n = values["pos"].shape[0]
            if "mass" not in values:
                m = mass_table[t] * _file_units_ratio(f, UNIT_EXPONENTS["mass"], units) / h
                if not m > 0.0:
                    raise ValueError(f"{path}: /{name} has no Masses and MassTable[{t}] = {mass_table[t]!r}")
                values["mass"] = np.full(n, m)
            sets[t] = ParticleSet(**values)
    if 1 not in sets:
        raise ValueError(f"{path}: no dark matter (PartType1)")
    return CosmologicalICs(box=box, a=a, dark_matter=sets[1], gas=sets.get(0), gamma=gamma)
