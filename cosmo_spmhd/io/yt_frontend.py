"""yt frontend for this code's snapshots: yt's SWIFT frontend, two details adapted.

Registered as a ``yt.frontends`` entry point (pyproject.toml), so a plain
``yt.load("snapshot_0000.hdf5")`` picks it: yt keeps the most specialised of the
frontends that accept a file, and this class accepts exactly the SWIFT-format files whose
``/Header`` ``Producer`` (or ``/Code`` ``"Code name"``) is cosmo_spmhd. Nothing here runs
unless yt is installed and loads a file.

What differs from ``yt.frontends.swift.SwiftDataset`` (yt 4.4.3):

- header-style attributes are read with length-1 arrays as scalars. SWIFT, swiftsimio
  and our writer store every scalar attribute as a length-1 array (swiftsimio indexes
  ``[0]``), and yt 4.4.3 converts them with ``float()`` / ``int()``, which NumPy >= 2.4
  refuses for arrays of dimension > 0 (TypeError); with an older NumPy yt's own frontend
  reads our files as they are;
- ``MagneticFluxDensities`` gets units: ``code_magnetic`` = U_M U_t^-2 U_I^-1 from
  ``/Units`` (tesla-like, SWIFT's convention), given to yt in gauss (1 T = 1e4 G) since
  its default cgs unit system has no current. yt's SWIFT frontend leaves the field
  dimensionless.
"""
from __future__ import annotations

import h5py
import numpy as np
from yt.frontends.swift.data_structures import SwiftDataset
from yt.frontends.swift.fields import SwiftFieldInfo

PRODUCER = "cosmo_spmhd"


def _scalar_attrs(attrs) -> dict:
    return {k: (v[0] if isinstance(v, np.ndarray) and v.shape == (1,) else v)
            for k, v in attrs.items()}


def _text(value) -> str:
    if isinstance(value, np.ndarray) and value.shape == (1,):
        value = value[0]
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


class CosmoSpmhdFieldInfo(SwiftFieldInfo):
    known_particle_fields = SwiftFieldInfo.known_particle_fields + (
        ("MagneticFluxDensities", ("code_magnetic", [], None)),
    )


class CosmoSpmhdDataset(SwiftDataset):
    """A snapshot written by cosmo_spmhd (SWIFT layout; ``docs/swift_compatibility.md``)."""

    _field_info_class = CosmoSpmhdFieldInfo

    def _get_info_attributes(self, dataset):
        with h5py.File(self.filename, mode="r") as handle:
            return _scalar_attrs(handle[dataset].attrs)

    def _set_code_unit_attributes(self):
        super()._set_code_unit_attributes()
        u = self._get_info_attributes("Units")
        per_tesla = (float(u["Unit mass in cgs (U_M)"]) * 1e-3  # g -> kg
                     / float(u["Unit time in cgs (U_t)"]) ** 2
                     / float(u["Unit current in cgs (U_I)"]))
        # In gauss (1 T = 1e4 G): yt's default cgs unit system has no current dimension.
        self.magnetic_unit = self.quan(per_tesla * 1e4, "gauss")

    @classmethod
    def _is_valid(cls, filename: str, *args, **kwargs) -> bool:
        if not super()._is_valid(filename, *args, **kwargs):
            return False
        try:
            with h5py.File(filename, mode="r") as f:
                producer = _text(f["Header"].attrs.get("Producer", b""))
                name = _text(f["Code"].attrs.get("Code name", b"")) if "Code" in f else ""
        except (OSError, KeyError):
            return False
        return producer.split(" ")[0] == PRODUCER or name == PRODUCER
