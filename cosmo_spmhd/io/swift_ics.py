"""Initial conditions written by other SWIFT-format tools (``swiftsimio.Writer``, SWIFT's
``makeIC.py`` scripts): their datasets as the store's fields, in the scene's units.

``read_snapshot`` calls ``read_foreign_group`` for a particle group whose datasets carry
no ``"Field name"`` attribute, i.e. a file not written by this code. Mapping (first name
found wins):

=========  =====================================================  =========================
field      /PartType<t> dataset                                   when missing
=========  =====================================================  =========================
``pos``    ``Coordinates``                                        error
``vel``    ``Velocities``                                         error
``mass``   ``Masses``                                             ``/Header MassTable[t]``,
                                                                  else error
``ids``    ``ParticleIDs``                                        1, 2, ... in file order
                                                                  (dark matter after gas)
``h``      ``SmoothingLength``, ``SmoothingLengths`` (gas)        eta x mean spacing, the
                                                                  engine's guess for its
                                                                  own loads
``u``      ``InternalEnergy``, ``InternalEnergies`` (gas)         error when the scene
                                                                  evolves u, else absent
``B``      ``MagneticFluxDensities`` (gas)                        absent: the engine then
                                                                  starts from B = 0
=========  =====================================================  =========================

Units: each dataset's five unit exponents (``"U_M exponent"`` ...) must be those of the
field; values go from the file's ``/Units`` to the scene's ``[InternalUnitSystem]``.
For a cosmological scene the file's ``Scale-factor`` must be ``Cosmology:a_begin`` and a
dataset's ``"a-scale exponent"`` (or ``"Value stored as physical"``) is turned into ours
(``FieldSpec.a_exponent``; SWIFT's rule physical = a^e x stored). Without a scene the
values stay in the file's units and h uses SWIFT's default eta = 1.2348.

Every error names the HDF5 object (``/PartType0/Coordinates missing in file ...``).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import h5py
import numpy as np

from ..hydro.fields import SPHENIX_FIELDS
from ..mhd.fields import DIRECT_INDUCTION_FIELDS
from ..particles import DARK_MATTER_FIELDS, GAS_CORE_FIELDS
# "Field name": our own attribute, on every dataset this code writes
from .attributes import EXPONENT_ATTRS, FIELD_NAME, cgs_factor

__all__ = ["ICTarget", "read_foreign_group", "is_native_file", "box_of", "GAS_DATASETS",
           "DARK_MATTER_DATASETS", "DEFAULT_ETA"]

DEFAULT_ETA = 1.2348  # SWIFT's default SPH:resolution_eta (and ours)
_A_RTOL = 1e-6  # file scale factor against Cosmology:a_begin (float32 writers)

# store field -> SWIFT dataset names, in the order they are looked for
GAS_DATASETS = {
    "pos": ("Coordinates",),
    "vel": ("Velocities",),
    "mass": ("Masses",),
    "ids": ("ParticleIDs",),
    "h": ("SmoothingLength", "SmoothingLengths"),
    "u": ("InternalEnergy", "InternalEnergies"),
    "B": ("MagneticFluxDensities",),
}
DARK_MATTER_DATASETS = {k: GAS_DATASETS[k] for k in ("pos", "vel", "mass", "ids")}

_SPECS = {
    0: {s.name: s for s in GAS_CORE_FIELDS + SPHENIX_FIELDS + DIRECT_INDUCTION_FIELDS
        if s.name in GAS_DATASETS},
    1: {s.name: s for s in DARK_MATTER_FIELDS if s.name in DARK_MATTER_DATASETS},
}


@dataclass(frozen=True)
class ICTarget:
    """What the run reading an IC file needs: its internal units (cgs values of U_M, U_L,
    U_t, U_I, U_T), the eta of its smoothing-length guess, whether it evolves u (then
    InternalEnergy is required) and, for a comoving run, its starting scale factor."""

    units: Mapping[str, float] | None = None  # None: keep the file's units
    eta: float = DEFAULT_ETA
    needs_u: bool = False
    a_begin: float | None = None  # None: not a cosmological run
    where: str = ""  # how the caller names the file (e.g. the scene key), for errors

    @classmethod
    def from_scene(cls, scene) -> "ICTarget":
        iu = scene["InternalUnitSystem"]
        units = {"U_M": iu.UnitMass_in_cgs, "U_L": iu.UnitLength_in_cgs,
                 "U_t": iu.UnitLength_in_cgs / iu.UnitVelocity_in_cgs,
                 "U_I": iu.UnitCurrent_in_cgs, "U_T": iu.UnitTemp_in_cgs}
        scheme = scene["Scheme"]
        eta = scene["SPH"].resolution_eta if "SPH" in scene else DEFAULT_ETA
        a_begin = scene["Cosmology"].a_begin if scheme.cosmology else None
        return cls(units=units, eta=float(eta), needs_u=scheme.hydro == "sphenix",
                   a_begin=a_begin, where="InitialConditions:file_name")


def is_native_file(f: h5py.File) -> bool:
    """True when some particle dataset carries our ``"Field name"``: written by this code."""
    for t in range(7):
        g = f.get(f"PartType{t}")
        if isinstance(g, h5py.Group):
            for d in g.values():
                if isinstance(d, h5py.Dataset) and FIELD_NAME in d.attrs:
                    return True
    return False


def _allowed(part_type: int) -> str:
    table = GAS_DATASETS if part_type == 0 else DARK_MATTER_DATASETS
    names = []
    for k, v in table.items():
        names.append(" or ".join(v) + (" (or /Header MassTable)" if k == "mass" else ""))
    return (f"allowed: SWIFT initial conditions (as swiftsimio.Writer writes them) with "
            f"/PartType{part_type}/{{{', '.join(names)}}} and /Units, or snapshots of this code")


def _scalar(value, default=None):
    if value is None:
        return default
    arr = np.atleast_1d(np.asarray(value))
    return arr.ravel()[0].item()


@dataclass
class ForeignGroup:
    """The fields of one foreign particle group, converted; ``length_factor`` takes the
    file's lengths (its BoxSize) to the target's."""

    fields: dict = field(default_factory=dict)
    length_factor: float = 1.0
    datasets: dict = field(default_factory=dict)  # store field -> dataset it came from


def read_foreign_group(f: h5py.File, path: str, part_type: int, rows: slice | None,
                       file_units: Mapping[str, float], header: Mapping[str, Any],
                       target: ICTarget | None) -> ForeignGroup:
    """Fields ``pos, vel, mass, ids`` (+ ``h``, ``u``, ``B`` for gas) of /PartType<t> of a
    SWIFT-format file not written by this code, in the target's units (module docstring).
    Types other than gas and dark matter are returned empty."""
    target = target or ICTarget()
    path = os.fspath(path)
    where = f"file {path}" + (f" ({target.where})" if target.where else "")
    out = ForeignGroup()
    if part_type not in _SPECS:
        return out
    gname = f"/PartType{part_type}"
    to_units = target.units if target.units is not None else file_units
    out.length_factor = cgs_factor(file_units, (0, 1, 0, 0, 0)) / cgs_factor(to_units, (0, 1, 0, 0, 0))

    n_files = _scalar(header.get("NumFilesPerSnapshot"), 1)
    if int(n_files) != 1:
        raise ValueError(f"/Header NumFilesPerSnapshot = {n_files} in {where}: only single-file "
                         f"initial conditions are read; {_allowed(part_type)}")
    flag = np.atleast_1d(np.asarray(header.get("Flag_Entropy_ICs", 0)))
    if part_type == 0 and np.any(flag != 0):
        raise ValueError(f"/Header Flag_Entropy_ICs = {flag.tolist()} in {where}: entropy "
                         f"initial conditions are not supported (InternalEnergy must hold "
                         f"specific internal energies, flag 0)")
    a_file = None
    if target.a_begin is not None:
        a_file = _scalar(header.get("Scale-factor"), _scalar(header.get("Time")))
        if a_file is None:
            raise ValueError(f"/Header Scale-factor missing in {where}; a cosmological scene "
                             f"needs the file's scale factor (Cosmology:a_begin = "
                             f"{target.a_begin!r})")
        a_file = float(a_file)
        if not abs(a_file - target.a_begin) <= _A_RTOL * target.a_begin:
            raise ValueError(f"/Header Scale-factor = {a_file!r} in {where} differs from "
                             f"Cosmology:a_begin = {target.a_begin!r}: the initial conditions "
                             f"are for another time")

    group = f.get(gname)
    if not isinstance(group, h5py.Group):
        raise ValueError(f"{gname}/Coordinates missing in {where} (no group {gname}); "
                         f"{_allowed(part_type)}")
    n_file = None
    table = GAS_DATASETS if part_type == 0 else DARK_MATTER_DATASETS
    for name, candidates in table.items():
        dname = next((c for c in candidates if isinstance(group.get(c), h5py.Dataset)), None)
        spec = _SPECS[part_type][name]
        if dname is None:
            continue
        d = group[dname]
        if n_file is None:
            n_file = int(d.shape[0])
        data = d[...] if rows is None else d[rows]
        expect_shape = (spec.components,) if spec.components > 1 else ()
        if tuple(d.shape[1:]) != expect_shape:
            raise ValueError(f"{gname}/{dname} in {where} has shape {d.shape}; field "
                             f"{name!r} needs shape (N,) + {expect_shape}")
        if name == "ids":
            out.fields[name] = np.asarray(data).astype(np.uint64)
            out.datasets[name] = f"{gname}/{dname}"
            continue
        exps = tuple(float(_scalar(d.attrs[a])) for a in EXPONENT_ATTRS)
        if exps != tuple(float(e) for e in spec.units):
            raise ValueError(f"{gname}/{dname} in {where} has unit exponents (U_M, U_L, U_t, "
                             f"U_I, U_T) = {exps}; field {name!r} needs {tuple(spec.units)}")
        h_exp = float(_scalar(d.attrs.get("h-scale exponent"), 0.0))
        if h_exp != 0.0:
            raise ValueError(f"{gname}/{dname} in {where} has h-scale exponent {h_exp}: values "
                             f"with factors of little h are not supported (SWIFT ICs have none)")
        factor = cgs_factor(file_units, exps) / cgs_factor(to_units, exps)
        if a_file is not None:
            physical = bool(_scalar(d.attrs.get("Value stored as physical"), 0))
            e_file = 0.0 if physical else float(_scalar(d.attrs.get("a-scale exponent"), 0.0))
            e_ours = float(spec.a_exponent)
            if e_file != e_ours or physical:
                # physical = a_file^e_file stored; ours = a_begin^-e_ours physical
                factor *= a_file ** e_file / target.a_begin ** e_ours
        out.fields[name] = np.asarray(data, dtype=np.float64) * factor
        out.datasets[name] = f"{gname}/{dname}"

    for name in ("pos", "vel"):
        if name not in out.fields:
            raise ValueError(f"{gname}/{table[name][0]} missing in {where}; "
                             f"{_allowed(part_type)}")
    n_rows = out.fields["pos"].shape[0]
    n_total = n_file if n_file is not None else n_rows
    start = 0 if rows is None else (rows.start or 0)
    if "mass" not in out.fields:
        table_mass = np.atleast_1d(np.asarray(header.get("MassTable", np.zeros(7)), dtype="f8"))
        m = float(table_mass[part_type]) if table_mass.shape[0] > part_type else 0.0
        if not m > 0.0:
            raise ValueError(f"{gname}/Masses missing in {where} and /Header MassTable"
                             f"[{part_type}] = {m!r}; {_allowed(part_type)}")
        out.fields["mass"] = np.full(n_rows, m * cgs_factor(file_units, (1, 0, 0, 0, 0))
                                     / cgs_factor(to_units, (1, 0, 0, 0, 0)))
        out.datasets["mass"] = f"/Header MassTable[{part_type}]"
    if "ids" not in out.fields:
        first = 1
        if part_type == 1:
            num = np.atleast_1d(np.asarray(header.get("NumPart_ThisFile", [0]), dtype="i8"))
            first += int(num[0])
        out.fields["ids"] = np.arange(first + start, first + start + n_rows, dtype=np.uint64)
        out.datasets["ids"] = "generated: 1, 2, ... in file order"
    if part_type == 0:
        if "h" not in out.fields:
            box = np.broadcast_to(np.atleast_1d(np.asarray(header["BoxSize"], dtype="f8")), (3,))
            volume = float(np.prod(box)) * out.length_factor ** 3
            spacing = (volume / max(n_total, 1)) ** (1.0 / 3.0)
            out.fields["h"] = np.full(n_rows, target.eta * spacing)
            out.datasets["h"] = f"generated: eta = {target.eta!r} x mean spacing"
        if "u" not in out.fields and target.needs_u:
            raise ValueError(f"{gname}/InternalEnergy missing in {where}: the scene evolves "
                             f"the internal energy (Scheme:hydro = 'sphenix'); "
                             f"{_allowed(part_type)}")
    return out


def box_of(header: Mapping[str, Any], length_factor: float = 1.0) -> np.ndarray:
    """/Header BoxSize as three sides (a scalar BoxSize is a cube), times ``length_factor``."""
    box = np.atleast_1d(np.asarray(header["BoxSize"], dtype="f8"))
    return np.broadcast_to(box, (3,)).astype("f8") * float(length_factor)

