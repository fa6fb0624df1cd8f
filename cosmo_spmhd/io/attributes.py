"""Attributes of the SWIFT-layout HDF5 files (snapshots and IC files): how values are
stored (fixed-length byte strings, length-1 arrays), the five base units and their
exponents on every dataset, the conversion factor and unit expression SWIFT writes
beside them, and the ``"Field name"`` attribute this code adds (the store's name of a
dataset). Shared by the snapshot writer and reader (``io.snapshot``), the reader of
other codes' IC files (``io.swift_ics``) and the IC-file writer
(``ics.swift_ic_format``)."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

__all__ = ["UNIT_KEYS", "UNIT_ORDER", "EXPONENT_ATTRS", "FIELD_NAME", "bytes_attr",
           "attr_value", "set_attrs", "unwrap", "cgs_factor", "cgs_expression"]

# Our unit keys -> SWIFT attribute names in /Units (exactly these five).
UNIT_KEYS = {
    "U_M": "Unit mass in cgs (U_M)",
    "U_L": "Unit length in cgs (U_L)",
    "U_t": "Unit time in cgs (U_t)",
    "U_I": "Unit current in cgs (U_I)",
    "U_T": "Unit temperature in cgs (U_T)",
}
UNIT_ORDER = ("U_M", "U_L", "U_t", "U_I", "U_T")
_CGS_SYMBOLS = ("g", "cm", "s", "A", "K")
EXPONENT_ATTRS = tuple(f"{k} exponent" for k in UNIT_ORDER)
# Our own dataset attribute: the name of the field in the particle store.
FIELD_NAME = "Field name"


def bytes_attr(value: str) -> np.bytes_:
    """Fixed-length ASCII string attribute value."""
    if isinstance(value, bytes):
        return np.bytes_(value)
    return np.bytes_(str(value).encode("ascii", errors="replace"))


def attr_value(value):
    """Shape a Python value into a SWIFT-style attribute value.

    Strings -> fixed-length bytes; numbers -> length-1 arrays (f8 for floats, i8 for
    ints, i4 for bools); sequences/arrays -> 1D arrays.
    """
    if isinstance(value, (str, bytes, np.bytes_, np.str_)):
        return bytes_attr(value)
    if isinstance(value, (bool, np.bool_)):
        return np.array([int(value)], dtype="i4")
    if isinstance(value, (int, np.integer)):
        return np.array([value], dtype="i8")
    if isinstance(value, (float, np.floating)):
        return np.array([value], dtype="f8")
    arr = np.asarray(value)
    if arr.dtype.kind in "US":
        raise TypeError(f"string arrays are not supported as attributes: {value!r}")
    return np.atleast_1d(arr)


def set_attrs(obj, attrs: Mapping[str, Any]) -> None:
    """Every item of ``attrs`` as an attribute of the HDF5 object ``obj`` (``attr_value``)."""
    for name, value in attrs.items():
        obj.attrs.create(name, attr_value(value))


def unwrap(value):
    """Attribute as read by h5py -> Python: bytes decoded, length-1 arrays unwrapped."""
    if isinstance(value, (bytes, np.bytes_)):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "S":
            out = [v.decode("utf-8", errors="replace") for v in value.ravel()]
            return out[0] if len(out) == 1 else out
        if value.shape == (1,):
            return value[0].item()
        return value
    if isinstance(value, np.generic):
        return value.item()
    return value


def cgs_factor(units: Mapping[str, float], exps) -> float:
    """The cgs value of one internal unit of a quantity with base-unit exponents ``exps``
    (in ``UNIT_ORDER``), for the base units ``units`` (U_M, ... in cgs)."""
    f = 1.0
    for k, e in zip(UNIT_ORDER, exps):
        if e != 0:
            f *= float(units[k]) ** float(e)
    return f


def _fmt_exp(e: float) -> str:
    e = float(e)
    return str(int(e)) if e.is_integer() else repr(e)


def cgs_expression(exps, a_exp: float) -> str:
    """SWIFT-style unit expression, e.g. ``a U_L [ cm ]`` or ``a^-2 U_M U_t^-2 U_I^-1 [ ... ]``."""
    parts = []
    if a_exp != 0:
        parts.append("a" if a_exp == 1 else f"a^{_fmt_exp(a_exp)}")
    cgs = []
    for key, sym, e in zip(UNIT_ORDER, _CGS_SYMBOLS, exps):
        if e == 0:
            continue
        parts.append(key if e == 1 else f"{key}^{_fmt_exp(e)}")
        cgs.append(sym if e == 1 else f"{sym}^{_fmt_exp(e)}")
    left = " ".join(parts) if parts else "[ - ]"
    return f"{left} [ {' '.join(cgs)} ]" if cgs else left
