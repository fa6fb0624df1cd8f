"""SWIFT-layout HDF5 snapshots: writer (serial, or slice by slice) and strict reader.

The layout follows ``/work/shared/SNAPSHOT_FORMAT.md`` so that swiftsimio (12.x) and
SWIFT's tools read our files:

- ``/Header``, ``/Units`` (exactly the five base units), ``/InternalCodeUnits``,
  ``/Code``, ``/HydroScheme``, ``/Parameters``, ``/UnusedParameters``, ``/Policy``,
  ``/RuntimePars``, ``/SubgridScheme`` and, for cosmological runs, ``/Cosmology``;
- one dataset per declared field (``FieldSpec`` with a ``snapshot_name``) in
  ``/PartType0`` (gas) and, when the run has dark matter, ``/PartType1``, each carrying SWIFT's unit attributes plus our own
  ``"Field name"`` (the store name, so the reader maps back) and
  ``"Restart state"`` (1 when the field is read back on restart).

Conventions
-----------
- Every numeric attribute is a length-1 (or length-n) array, every string a
  fixed-length ``numpy.bytes_``: rank-0 attributes crash swiftsimio, variable-length
  strings make ``swiftsimio.validate_file`` reject the file.
- ``"a-scale exponent"`` is ``FieldSpec.a_exponent`` in SWIFT's sense:
  ``physical = a**a_exponent * stored (comoving) value``. Hence Coordinates +1,
  Densities -3 and, with ``B_comoving = a**2 B_physical``, magnetic fields -2.
- Restart-state fields (``spec.state``) are stored in their in-memory dtype, so a
  restart is bit-exact; other fields use ``spec.output_dtype`` when it is set.
- ``/Code`` and ``/Header`` carry ``Code = b"SWIFT"``: the file-format identity that
  ``swiftsimio.validate_file`` (``/Code``) and yt's SWIFT frontend (``/Header``) check.
  The real producer is ``/Header`` ``"Producer"`` (``"cosmo_spmhd <version>"``) and
  ``/Code`` ``"Code name"`` / ``"Code Version"``. ``/Policy`` (``"cosmological
  integration"``), ``/RuntimePars`` (``PeriodicBoundariesOn``), an empty
  ``/SubgridScheme`` and, for cosmological runs, ``Cosmology:*`` keys in ``/Parameters``
  are there for yt (``docs/swift_compatibility.md``).

Atomicity and MPI
-----------------
``SnapshotWriter`` creates everything (groups, attributes, pre-sized datasets) in
``path + ".tmp"``; ``write_slice`` fills rows ``[offset, offset + n)``; ``close``
flushes and renames the temporary file to ``path`` with ``os.replace``. An exception
inside ``with SnapshotWriter(...)`` removes the temporary file, so a crash never
leaves a partial snapshot at ``path``. For rank-by-rank writing into one file the
creating rank calls ``detach()`` (closes the handle, keeps the temporary file), each
rank in turn opens it with ``SnapshotWriter.attach(path)``, writes its slice and
detaches, and the last one calls ``close(require_complete=False)`` (or
``finalize_snapshot(path)``) to rename.
"""
from __future__ import annotations

import os
import time as _time
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

import h5py
import numpy as np

from ..particles import FieldSpec, ParticleStore
from .attributes import (EXPONENT_ATTRS, FIELD_NAME, UNIT_KEYS, UNIT_ORDER, attr_value, bytes_attr,
                         cgs_expression, cgs_factor, set_attrs, unwrap)

__all__ = [
    "SnapshotHeader",
    "SnapshotWriter",
    "Snapshot",
    "write_snapshot",
    "read_snapshot",
    "snapshot_particle_count",
    "finalize_snapshot",
    "UNIT_KEYS",
]

_N_PART_TYPES = 7  # SWIFT writes 7 particle types in the header arrays
_GAS = 0

# snake_case keys accepted in SnapshotHeader.hydro_scheme -> SWIFT attribute names.
_HYDRO_KEYS = {
    "adiabatic_index": "Adiabatic index",
    "scheme": "Scheme",
    "mhd_scheme": "MHD Scheme",
    "kernel_function": "Kernel function",
    "kernel_eta": "Kernel eta",
    "kernel_gamma": "Kernel gamma",
    "kernel_target_n_ngb": "Kernel target N_ngb",
    "kernel_delta_n_ngb": "Kernel delta N_ngb",
    "cfl_parameter": "CFL parameter",
    "dimension": "Dimension",
}

_COSMO_REQUIRED = ("H0 [internal units]", "Omega_m", "Omega_b", "Omega_lambda",
                   "Omega_r", "w_0", "w_a")
# 100 km/s/Mpc in s^-1 (1e7 cm/s over 1 Mpc = 3.0856775814913673e24 cm).
_H100_CGS = 1.0e7 / 3.0856775814913673e24

_CONV_NOCOSMO = "Conversion factor to CGS (not including cosmological corrections)"
_CONV_COSMO = "Conversion factor to physical CGS (including cosmological corrections)"
_EXPRESSION = "Expression for physical CGS units"
_STATE = "Restart state"


def _package_version() -> str:
    try:
        from importlib.metadata import version

        return version("cosmo_spmhd")
    except Exception:  # not installed: still write a readable file
        return "unknown"


@dataclass
class SnapshotHeader:
    """Everything in a snapshot that is not a particle field.

    ``units``: cgs values of the internal units, keys ``U_M, U_L, U_t, U_I, U_T``
    (current in Ampere, SWIFT's convention). The default is the identity, i.e. the
    dimensionless kinematic scenes. ``parameters``/``unused_parameters``: flattened
    ``"Section:key" -> value`` strings. ``hydro_scheme``: snake_case keys (see
    ``_HYDRO_KEYS``) or SWIFT attribute names verbatim. ``extra``: our own
    attributes (step, dt, ...), stored in ``/Header`` under their own names.
    ``cosmology``: SWIFT ``/Cosmology`` attribute names -> values, at least
    ``H0 [internal units]``, ``Omega_m``, ``Omega_b``, ``Omega_lambda``, ``Omega_r``,
    ``w_0``, ``w_a``; ``None`` for a non-cosmological run (no ``/Cosmology`` group).
    """

    box_size: Any
    time: float
    scale_factor: float = 1.0
    redshift: float = 0.0
    run_name: str = ""
    code_name: str = "cosmo_spmhd"
    code_version: str = field(default_factory=_package_version)
    units: dict = field(default_factory=lambda: {k: 1.0 for k in UNIT_ORDER})
    parameters: dict = field(default_factory=dict)
    unused_parameters: dict = field(default_factory=dict)
    hydro_scheme: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    cosmology: dict | None = None
    dimension: int = 3

    def validate(self) -> None:
        box = np.asarray(self.box_size, dtype="f8")
        if box.shape != (3,):
            raise ValueError(f"SnapshotHeader.box_size must have shape (3,), got {box.shape}")
        missing = [k for k in UNIT_ORDER if k not in self.units]
        unknown = [k for k in self.units if k not in UNIT_KEYS]
        if missing or unknown:
            raise ValueError(
                f"SnapshotHeader.units needs exactly the keys {list(UNIT_ORDER)}; "
                f"missing {missing}, unknown {unknown}")
        for k in UNIT_ORDER:
            if not float(self.units[k]) > 0.0:
                raise ValueError(f"SnapshotHeader.units[{k!r}] = {self.units[k]!r} must be > 0")
        if self.cosmology is not None:
            missing = [k for k in _COSMO_REQUIRED if k not in self.cosmology]
            if missing:
                raise ValueError(f"SnapshotHeader.cosmology misses required keys {missing} "
                                 f"(required: {list(_COSMO_REQUIRED)})")


# --------------------------------------------------------------------------- helpers

def _hydro_attr_name(key: str) -> str:
    if key in _HYDRO_KEYS:
        return _HYDRO_KEYS[key]
    if " " in key or any(c.isupper() for c in key):
        return key  # already a SWIFT-style name
    words = key.split("_")
    return " ".join([words[0].capitalize()] + words[1:])


def _disk_dtype(spec: FieldSpec) -> np.dtype:
    if spec.state or spec.output_dtype is None:
        return np.dtype(spec.dtype)
    return np.dtype(spec.output_dtype)


def _dataset_attrs(spec: FieldSpec, header: SnapshotHeader) -> dict:
    exps = tuple(float(e) for e in spec.units)
    if len(exps) != 5:
        raise ValueError(f"field {spec.name!r}: units must have 5 exponents, got {spec.units!r}")
    conv = cgs_factor(header.units, exps)
    attrs = {f"{k} exponent": np.array([e], dtype="f8") for k, e in zip(UNIT_ORDER, exps)}
    attrs.update({
        "a-scale exponent": np.array([float(spec.a_exponent)], dtype="f8"),
        "h-scale exponent": np.array([0.0], dtype="f8"),
        "Value stored as physical": np.array([0], dtype="i4"),
        "Property can be converted to comoving": np.array([1], dtype="i4"),
        "Description": bytes_attr(spec.description),
        _CONV_NOCOSMO: np.array([conv], dtype="f8"),
        _CONV_COSMO: np.array([conv * float(header.scale_factor) ** float(spec.a_exponent)],
                              dtype="f8"),
        _EXPRESSION: bytes_attr(cgs_expression(exps, float(spec.a_exponent))),
        FIELD_NAME: bytes_attr(spec.name),
        _STATE: np.array([int(bool(spec.state))], dtype="i4"),
    })
    return attrs


def _header_attrs(header: SnapshotHeader, n_total: Mapping[int, int]) -> dict:
    num = np.zeros(_N_PART_TYPES, dtype="i8")
    can_have = np.zeros(_N_PART_TYPES, dtype="i4")
    for part_type, n in n_total.items():
        num[part_type] = n
        can_have[part_type] = 1
    attrs = {
        "BoxSize": np.asarray(header.box_size, dtype="f8").reshape(3),
        "Time": np.array([header.time], dtype="f8"),
        "Scale-factor": np.array([header.scale_factor], dtype="f8"),
        "Redshift": np.array([header.redshift], dtype="f8"),
        "Dimension": np.array([header.dimension], dtype="i4"),
        "NumPart_ThisFile": num,
        "NumPart_Total": (num & 0xFFFFFFFF).astype("u4"),
        "NumPart_Total_HighWord": (num >> 32).astype("u4"),
        "MassTable": np.zeros(_N_PART_TYPES, dtype="f8"),
        "InitialMassTable": np.zeros(_N_PART_TYPES, dtype="f8"),
        "NumFilesPerSnapshot": np.array([1], dtype="i4"),
        "ThisFile": np.array([0], dtype="i4"),
        "Flag_Entropy_ICs": np.zeros(_N_PART_TYPES, dtype="i4"),
        "CanHaveTypes": can_have,
        "RunName": bytes_attr(header.run_name),
        "OutputType": bytes_attr("FullVolume"),
        # The format identity yt's SWIFT frontend checks; the producer is named below and
        # in /Code (docs/swift_compatibility.md).
        "Code": bytes_attr("SWIFT"),
        "Producer": bytes_attr(f"{header.code_name} {header.code_version}"),
        "Snapshot date": bytes_attr(_time.strftime("%H:%M:%S %Y-%m-%d %Z")),
    }
    clash = sorted(set(header.extra) & set(attrs))
    if clash:
        raise ValueError(f"SnapshotHeader.extra keys {clash} clash with standard /Header attributes")
    for k, v in header.extra.items():
        attrs[k] = attr_value(v)
    return attrs


def _cosmology_attrs(header: SnapshotHeader) -> dict:
    cosmo = dict(header.cosmology)
    attrs = {"Cosmological run": np.array([1], dtype="i4")}
    # Derivable companions SWIFT also writes, filled in when not given.
    cosmo.setdefault("Redshift", header.redshift)
    cosmo.setdefault("Scale-factor", header.scale_factor)
    cosmo.setdefault("Omega_cdm", float(cosmo["Omega_m"]) - float(cosmo["Omega_b"]))
    cosmo.setdefault("Omega_k", 1.0 - float(cosmo["Omega_m"]) - float(cosmo["Omega_lambda"])
                     - float(cosmo["Omega_r"]))
    cosmo.setdefault("h", float(cosmo["H0 [internal units]"]) / float(header.units["U_t"])
                     / _H100_CGS)
    for k, v in cosmo.items():
        if k == "Cosmological run":
            continue
        if isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)):
            v = float(v)  # SWIFT stores the cosmology as doubles
        attrs[k] = attr_value(v)
    return attrs


# /Cosmology attribute -> the SWIFT parameter yt's SWIFT frontend takes the cosmology
# from (it reads /Parameters, not /Cosmology).
_COSMOLOGY_PARAMETERS = {"h": "Cosmology:h", "Omega_b": "Cosmology:Omega_b",
                         "Omega_cdm": "Cosmology:Omega_cdm",
                         "Omega_lambda": "Cosmology:Omega_lambda"}


def _parameters(header: SnapshotHeader) -> dict:
    """/Parameters: the run's parameters; for a cosmological snapshot the Cosmology:*
    keys SWIFT readers need are added from /Cosmology where the run's lack them (a scene
    of this code has them under the same names, so nothing of a scene is overridden)."""
    params = dict(header.parameters)
    if header.cosmology is not None:
        cosmo = _cosmology_attrs(header)
        for attr, key in _COSMOLOGY_PARAMETERS.items():
            if key not in params and attr in cosmo:
                params[key] = repr(float(np.asarray(cosmo[attr]).ravel()[0]))
    return params


def _tmp_path(path) -> str:
    return os.fspath(path) + ".tmp"


# --------------------------------------------------------------------------- writer

def _by_type(value, what: str) -> dict:
    """A per-particle-type mapping from ``value``: a mapping {part_type: ...} as it is,
    anything else taken as the gas's (type 0), the form of single-type callers."""
    out = dict(value) if isinstance(value, Mapping) else {_GAS: value}
    bad = [t for t in out if not (isinstance(t, (int, np.integer)) and 0 <= t < _N_PART_TYPES)]
    if bad:
        raise ValueError(f"{what}: particle types {bad} not in 0..{_N_PART_TYPES - 1}")
    return {int(t): v for t, v in out.items()}


class SnapshotWriter:
    """Two-stage SWIFT-layout snapshot writer (create pre-sized, then fill slices).

    ``SnapshotWriter(path, n_total=..., specs=..., header=...)`` creates
    ``path + ".tmp"`` with all groups, attributes and pre-sized datasets (one per
    spec with a ``snapshot_name``). ``write_slice(offset, arrays)`` writes rows
    ``[offset, offset + n)`` of the named fields. ``close()`` flushes and renames the
    file to ``path`` (``os.replace``); ``abort()`` deletes the temporary file. Used as
    a context manager, an exception inside the block aborts.

    Several particle types: ``n_total`` and ``specs`` as mappings ``{part_type: ...}``
    (0 gas, 1 dark matter; groups ``/PartType<t>``) and ``write_slice(..., part_type=t)``;
    an int and a list of specs mean gas alone.
    """

    def __init__(self, path, *, n_total, specs, header: SnapshotHeader):
        self.path = os.fspath(path)
        self.tmp_path = _tmp_path(path)
        counts = {t: int(n) for t, n in _by_type(n_total, "n_total").items()}
        by_type = _by_type(specs, "specs")
        if set(counts) != set(by_type):
            raise ValueError(f"n_total has particle types {sorted(counts)}, specs "
                             f"{sorted(by_type)}: they must be the same")
        negative = {t: n for t, n in counts.items() if n < 0}
        if negative:
            raise ValueError(f"n_total must be >= 0, got {negative}")
        header.validate()
        by_type = {t: [s for s in sp if s.snapshot_name is not None] for t, sp in by_type.items()}
        for t, specs_t in by_type.items():
            names: dict[str, FieldSpec] = {}
            dsets: dict[str, FieldSpec] = {}
            for s in specs_t:
                if s.name in names:
                    raise ValueError(f"field {s.name!r} declared twice")
                if s.snapshot_name in dsets:
                    raise ValueError(f"snapshot name {s.snapshot_name!r} used by fields "
                                     f"{dsets[s.snapshot_name].name!r} and {s.name!r}")
                names[s.name] = s
                dsets[s.snapshot_name] = s
        self.counts = counts
        self._file: h5py.File | None = h5py.File(self.tmp_path, "w")
        try:
            self._create(header, by_type)
        except BaseException:
            self.abort()
            raise
        self._datasets = {t: {s.name: s.snapshot_name for s in sp} for t, sp in by_type.items()}
        self._state = {t: {s.name: bool(s.state) for s in sp} for t, sp in by_type.items()}
        self._written = {t: {s.name: 0 for s in sp} for t, sp in by_type.items()}
        self._track = True  # this instance saw every write: close() can check completeness

    @property
    def n_total(self) -> int:
        """Gas particles in the file (``counts`` holds every type's)."""
        return self.counts.get(_GAS, 0)

    # -- creation -------------------------------------------------------------------
    def _create(self, header: SnapshotHeader, specs: dict[int, list[FieldSpec]]) -> None:
        f = self._file
        set_attrs(f.create_group("Header"), _header_attrs(header, self.counts))
        units = {UNIT_KEYS[k]: np.array([float(header.units[k])], dtype="f8")
                 for k in UNIT_ORDER}
        set_attrs(f.create_group("Units"), units)
        set_attrs(f.create_group("InternalCodeUnits"), units)
        set_attrs(f.create_group("Code"), {
            "Code": "SWIFT",  # format identity checked by swiftsimio.validate_file
            "Code name": header.code_name,
            "Code Version": header.code_version,
            "Git Branch": "n/a",
            "Git Revision": "n/a",
            "Git Date": "n/a",
        })
        hydro = {_hydro_attr_name(k): v for k, v in header.hydro_scheme.items()}
        hydro.setdefault("Dimension", np.array([header.dimension], dtype="i4"))
        set_attrs(f.create_group("HydroScheme"), hydro)
        set_attrs(f.create_group("Parameters"),
                   {k: bytes_attr(v) for k, v in _parameters(header).items()})
        set_attrs(f.create_group("UnusedParameters"),
                   {k: bytes_attr(v) for k, v in header.unused_parameters.items()})
        if header.cosmology is not None:
            set_attrs(f.create_group("Cosmology"), _cosmology_attrs(header))
        # Groups yt's SWIFT frontend reads (docs/swift_compatibility.md).
        set_attrs(f.create_group("Policy"), {
            "cosmological integration": np.array([int(header.cosmology is not None)], dtype="i4"),
        })
        set_attrs(f.create_group("RuntimePars"), {
            "PeriodicBoundariesOn": np.array([1], dtype="i4"),  # every box here is periodic
        })
        f.create_group("SubgridScheme")  # no subgrid physics: empty
        for t, specs_t in specs.items():
            group = f.create_group(f"PartType{t}")
            n = self.counts[t]
            for s in specs_t:
                shape = (n,) if s.components == 1 else (n, s.components)
                d = group.create_dataset(s.snapshot_name, shape=shape, dtype=_disk_dtype(s))
                set_attrs(d, _dataset_attrs(s, header))

    # -- MPI hand-over ---------------------------------------------------------------
    @classmethod
    def attach(cls, path) -> "SnapshotWriter":
        """Open an existing ``path + ".tmp"`` (created by another writer) to write slices."""
        self = cls.__new__(cls)
        self.path = os.fspath(path)
        self.tmp_path = _tmp_path(path)
        if not os.path.exists(self.tmp_path):
            raise FileNotFoundError(f"no temporary snapshot {self.tmp_path!r} to attach to")
        self._file = h5py.File(self.tmp_path, "r+")
        num = self._file["Header"].attrs["NumPart_ThisFile"]
        self.counts, self._datasets, self._state, self._written = {}, {}, {}, {}
        for t in range(_N_PART_TYPES):
            if f"PartType{t}" not in self._file:
                continue
            self.counts[t] = int(num[t])
            self._datasets[t], self._state[t], self._written[t] = {}, {}, {}
            for dname, d in self._file[f"PartType{t}"].items():
                if FIELD_NAME in d.attrs:
                    name = unwrap(d.attrs[FIELD_NAME])
                    self._datasets[t][name] = dname
                    self._state[t][name] = bool(unwrap(d.attrs.get(_STATE, np.array([0]))))
                    self._written[t][name] = 0
        self._track = False
        return self

    def detach(self) -> None:
        """Flush and close the handle, keep the temporary file for the next rank."""
        if self._file is not None:
            self._file.flush()
            self._file.close()
            self._file = None
        self._track = False

    # -- writing ---------------------------------------------------------------------
    def write_slice(self, offset: int, arrays: Mapping[str, np.ndarray],
                    part_type: int = _GAS) -> None:
        """Write rows ``[offset, offset + n)`` of every field in ``arrays`` (store names)
        of particle type ``part_type``.

        All arrays must have the same length ``n``. Names of fields without a snapshot
        dataset raise ``KeyError``. Restart-state fields accept only lossless casts.
        """
        if self._file is None:
            raise RuntimeError(f"snapshot writer for {self.path!r} is closed")
        if part_type not in self._datasets:
            raise KeyError(f"particle type {part_type} has no group in snapshot {self.path!r} "
                           f"(groups exist for types {sorted(self._datasets)})")
        datasets = self._datasets[part_type]
        unknown = [k for k in arrays if k not in datasets]
        if unknown:
            raise KeyError(f"fields {unknown} have no dataset in /PartType{part_type} of "
                           f"snapshot {self.path!r} (datasets exist for {sorted(datasets)})")
        lengths = {k: len(v) for k, v in arrays.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"write_slice: arrays of different lengths {lengths}")
        n = next(iter(lengths.values()), 0)
        offset = int(offset)
        n_total = self.counts[part_type]
        if offset < 0 or offset + n > n_total:
            raise ValueError(f"write_slice: rows [{offset}, {offset + n}) outside "
                             f"[0, {n_total}) of /PartType{part_type} in {self.path!r}")
        group = self._file[f"PartType{part_type}"]
        for name, arr in arrays.items():
            d = group[datasets[name]]
            arr = np.asarray(arr)
            if arr.shape[1:] != d.shape[1:]:
                raise ValueError(f"field {name!r}: shape {arr.shape} does not fit dataset "
                                 f"{d.name} of shape {d.shape}")
            if self._state[part_type][name] and not np.can_cast(arr.dtype, d.dtype, "safe"):
                raise TypeError(f"restart-state field {name!r}: {arr.dtype} cannot be stored "
                                f"losslessly as {d.dtype}")
            d[offset:offset + n] = arr.astype(d.dtype, copy=False)
            self._written[part_type][name] += n

    # -- finishing -------------------------------------------------------------------
    def close(self, *, require_complete: bool | None = None) -> None:
        """Flush, close and atomically rename the temporary file to ``path``.

        ``require_complete``: check that every dataset received exactly its type's
        ``n_total`` rows through this object. Default: check when this object created the
        file and was never detached (the serial case).
        """
        check = self._track if require_complete is None else require_complete
        if check:
            for t, written in self._written.items():
                short = {k: v for k, v in written.items() if v != self.counts[t]}
                if short:
                    self.abort()
                    raise ValueError(f"snapshot {self.path!r}: rows written {short} differ from "
                                     f"n_total = {self.counts[t]} of /PartType{t}; nothing "
                                     f"written")
        try:
            if self._file is not None:
                self._file.flush()
                self._file.close()
                self._file = None
            os.replace(self.tmp_path, self.path)
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Close and delete the temporary file; nothing appears at ``path``."""
        if self._file is not None:
            try:
                self._file.close()
            finally:
                self._file = None
        try:
            os.remove(self.tmp_path)
        except FileNotFoundError:
            pass

    def __enter__(self) -> "SnapshotWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None:
            self.abort()
            return False
        self.close()
        return False


def finalize_snapshot(path) -> None:
    """Rename a fully written ``path + ".tmp"`` to ``path`` (last step of MPI writing)."""
    os.replace(_tmp_path(path), os.fspath(path))


def write_snapshot(path, store, header: SnapshotHeader, comm=None) -> None:
    """Write every snapshot field of ``store`` (its first ``store.n`` rows); ``store`` is
    the gas's ParticleStore or a mapping ``{part_type: store}`` (0 gas, 1 dark matter).

    With a communicator of several ranks, one file: rank 0 creates it pre-sized for all
    particles, then each rank in turn attaches, writes its rows after those of the
    lower ranks and detaches, and rank 0 renames it into place. A failure on any rank
    raises on every rank, and no file appears at ``path``.
    """
    stores = _by_type(store, "store")
    specs = {t: [s for s in st.specs.values() if s.snapshot_name is not None]
             for t, st in stores.items()}
    rows = {t: {s.name: stores[t].arrays[s.name][:stores[t].n] for s in specs[t]}
            for t in stores}
    if comm is None or comm.size == 1:
        with SnapshotWriter(path, n_total={t: st.n for t, st in stores.items()}, specs=specs,
                            header=header) as w:
            for t in stores:
                w.write_slice(0, rows[t], part_type=t)
        return
    counts = {t: comm.gather(int(st.n)) for t, st in stores.items()}
    offsets = {t: sum(c[:comm.rank]) for t, c in counts.items()}
    for turn in range(comm.size):
        error = ""
        if turn == comm.rank:
            try:
                if turn == 0:
                    w = SnapshotWriter(path, n_total={t: sum(c) for t, c in counts.items()},
                                       specs=specs, header=header)
                else:
                    w = SnapshotWriter.attach(path)
                for t in stores:
                    w.write_slice(offsets[t], rows[t], part_type=t)
                w.detach()
            except Exception as exc:  # reported to every rank below
                error = f"rank {comm.rank}: {type(exc).__name__}: {exc}"
        errors = [e for e in comm.gather(error) if e]
        if errors:
            if comm.rank == 0:
                try:
                    os.remove(_tmp_path(path))
                except FileNotFoundError:
                    pass
            raise OSError(f"snapshot {os.fspath(path)!r} not written: {'; '.join(errors)}")
    if comm.rank == 0:
        finalize_snapshot(path)
    comm.barrier()


# --------------------------------------------------------------------------- reader

@dataclass
class Snapshot:
    """A snapshot read back by ``read_snapshot``.

    ``header``: /Header attributes (length-1 arrays unwrapped, strings decoded);
    ``parameters``/``unused_parameters``: "Section:key" -> string; ``units``:
    ``U_M, U_L, U_t, U_I, U_T`` -> cgs value; ``fields``: store name -> array (for
    datasets with a ``"Field name"``); ``by_snapshot_name``: dataset name -> array;
    ``attributes``: dataset name -> its attributes (unwrapped).
    """

    path: str
    header: dict
    parameters: dict
    unused_parameters: dict
    units: dict
    hydro_scheme: dict
    code: dict
    cosmology: dict | None
    fields: dict
    by_snapshot_name: dict
    attributes: dict
    part_type: int = _GAS  # the /PartType<t> group the fields come from
    # False for a file of another SWIFT-format writer: ``fields`` then holds its IC
    # datasets mapped and converted by ``swift_ics.read_foreign_group``, ``sources`` the
    # dataset each came from, and ``length_factor`` takes its BoxSize to those units.
    native: bool = True
    sources: dict = field(default_factory=dict)
    length_factor: float = 1.0

    @property
    def n(self) -> int:
        return int(np.asarray(self.header["NumPart_ThisFile"])[self.part_type])

    @property
    def time(self) -> float:
        return float(self.header["Time"])

    @property
    def box_size(self) -> np.ndarray:
        """/Header BoxSize as three sides, in the units of ``fields``."""
        from .swift_ics import box_of

        return box_of(self.header, self.length_factor)

    def to_store(self, specs: Iterable[FieldSpec], *, require_state: bool = True) -> ParticleStore:
        """Allocate a ParticleStore from ``specs`` and fill it from this snapshot (restart).

        Every state field must be present (``require_state``) and every field read must
        match its spec's unit exponents, a-exponent and dtype; otherwise ValueError.
        """
        specs = list(specs)
        store = ParticleStore.allocate(self.n, specs)
        for s in specs:
            if s.name not in self.fields:
                if s.state and require_state:
                    raise ValueError(f"snapshot {self.path!r} lacks restart-state field "
                                     f"{s.name!r} ({s.snapshot_name})")
                continue
            dname = self.dataset_name(s.name)
            attrs = self.attributes[dname]
            file_exps = tuple(float(attrs[a]) for a in EXPONENT_ATTRS)
            if file_exps != tuple(float(e) for e in s.units) or \
                    float(attrs["a-scale exponent"]) != float(s.a_exponent):
                raise ValueError(
                    f"snapshot {self.path!r}, dataset {dname!r}: unit exponents {file_exps} / "
                    f"a-exponent {attrs['a-scale exponent']} differ from field spec "
                    f"{s.name!r}: {tuple(s.units)} / {s.a_exponent}")
            arr = self.fields[s.name]
            if s.state and arr.dtype != np.dtype(s.dtype):
                raise ValueError(f"snapshot {self.path!r}: state field {s.name!r} stored as "
                                 f"{arr.dtype}, expected {s.dtype}")
            store.arrays[s.name][...] = arr
        return store

    def dataset_name(self, name: str) -> str:
        """Dataset name holding store field ``name``."""
        for dname, attrs in self.attributes.items():
            if attrs.get(FIELD_NAME) == name:
                return dname
        raise KeyError(f"no dataset for field {name!r} in {self.path!r}")


def _group_attrs(f: h5py.File, name: str) -> dict | None:
    if name not in f:
        return None
    return {k: unwrap(v) for k, v in f[name].attrs.items()}


def snapshot_particle_count(path, part_type: int = _GAS) -> int:
    """Number of particles of ``part_type`` (0 gas, 1 dark matter) in a snapshot, from its
    header alone."""
    with h5py.File(os.fspath(path), "r") as f:
        if "Header" not in f:
            raise ValueError(f"snapshot {os.fspath(path)!r}: group /Header missing")
        return int(f["Header"].attrs["NumPart_ThisFile"][part_type])


def snapshot_step(path) -> int:
    """The step a snapshot of this code was written at, from its header alone."""
    with h5py.File(os.fspath(path), "r") as f:
        return int(np.asarray(f["Header"].attrs["Step"]).ravel()[0])


def read_snapshot(path, rows: slice | None = None, part_type: int = _GAS, *,
                  scene=None, target=None) -> Snapshot:
    """Read the particles of one type (``part_type``: 0 gas, 1 dark matter; group
    /PartType<t>) of a snapshot written by ``SnapshotWriter``, or of a SWIFT-format file
    of another writer (SWIFT, ``swiftsimio.Writer`` initial conditions).

    ``rows``: read only these rows of every particle dataset (a rank's share on restart);
    the header still describes the whole file.

    A file of this code (datasets with a ``"Field name"``) is read as it is. In a file of
    another writer the IC datasets (``Coordinates``, ``Velocities``, ``Masses``,
    ``ParticleIDs``, ``SmoothingLength(s)``, ``InternalEnergy``, ``MagneticFluxDensities``)
    become ``fields`` (``pos, vel, mass, ids, h, u, B``), missing ones derived or refused
    by name (``cosmo_spmhd.io.swift_ics``); with ``scene`` (or an ``ICTarget`` as
    ``target``) they are converted from the file's /Units to the scene's
    [InternalUnitSystem] and its comoving conventions, else left in the file's units.

    Strict: a dataset missing any of the five unit-exponent attributes raises
    ValueError naming the dataset (swiftsimio would only print a message), as does a
    /Units group without the five base units.
    """
    from .swift_ics import ICTarget, is_native_file, read_foreign_group

    if scene is not None and target is None:
        target = ICTarget.from_scene(scene)
    path = os.fspath(path)
    with h5py.File(path, "r") as f:
        for g in ("Header", "Units"):
            if g not in f:
                raise ValueError(f"/{g} missing in file {path}: a SWIFT-format file needs "
                                 f"it; allowed: snapshots of this code or SWIFT-format "
                                 f"initial conditions")
        units_raw = _group_attrs(f, "Units")
        missing = [v for v in UNIT_KEYS.values() if v not in units_raw]
        if missing:
            raise ValueError(f"/Units in file {path} lacks {missing}; allowed: exactly the "
                             f"five base units {list(UNIT_KEYS.values())}")
        units = {k: float(units_raw[v]) for k, v in UNIT_KEYS.items()}
        fields, by_name, attributes = {}, {}, {}
        gname = f"PartType{part_type}"
        if gname in f:
            for dname, d in f[gname].items():
                if not isinstance(d, h5py.Dataset):
                    continue
                lacking = [a for a in EXPONENT_ATTRS if a not in d.attrs]
                if lacking:
                    raise ValueError(f"snapshot {path!r}: dataset /{gname}/{dname} lacks unit "
                                     f"attribute(s) {lacking}")
                attrs = {k: unwrap(v) for k, v in d.attrs.items()}
                data = d[...] if rows is None else d[rows]
                by_name[dname] = data
                attributes[dname] = attrs
                if FIELD_NAME in attrs:
                    fname = attrs[FIELD_NAME]
                    if fname in fields:
                        raise ValueError(f"snapshot {path!r}: field name {fname!r} on two datasets")
                    fields[fname] = data
        header = _group_attrs(f, "Header")
        native = is_native_file(f)
        foreign = None
        if not native:
            foreign = read_foreign_group(f, path, part_type, rows, units, header, target)
            fields = foreign.fields
        cosmo = _group_attrs(f, "Cosmology")
        return Snapshot(
            path=path,
            header=header,
            parameters=_group_attrs(f, "Parameters") or {},
            unused_parameters=_group_attrs(f, "UnusedParameters") or {},
            units=units,
            hydro_scheme=_group_attrs(f, "HydroScheme") or {},
            code=_group_attrs(f, "Code") or {},
            cosmology=cosmo if cosmo and cosmo.get("Cosmological run", 0) else None,
            fields=fields,
            by_snapshot_name=by_name,
            attributes=attributes,
            part_type=part_type,
            native=native,
            sources={} if foreign is None else foreign.datasets,
            length_factor=1.0 if foreign is None else foreign.length_factor,
        )
