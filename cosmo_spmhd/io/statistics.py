"""Self-describing text statistics file: one row per output interval.

Layout (all header lines start with ``#``)::

    # cosmo_spmhd statistics
    # code: cosmo_spmhd 0.1.0
    # created: 2025-01-01 12:00:00 UTC
    # column 1: t [U_t] simulation time
    # column 2: step [] step number
    # column 3: B_rms [U_M U_t^-2 U_I^-1] root-mean-square magnetic flux density
    # t step B_rms
    0 0 1.0000000000000001e-05
    ...

Columns are numbered from 1 (as gnuplot and awk count). Floats are written with
``%.17g`` (repr precision, so values round-trip exactly), integers with ``%d``.
Comment lines after the header (for instance the note left by a restart) are ignored
by the reader. Only rank 0 should own a ``StatisticsFile``.
"""
from __future__ import annotations

import gzip
import os
import re
import time as _time
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np

__all__ = ["StatisticsFile", "StatisticsColumn", "StatisticsTable", "read_statistics",
           "statistics_columns", "TIME_COLUMN"]

TIME_COLUMN = "t"
_COLUMN_RE = re.compile(r"^#\s*column\s+(\d+):\s+(\S+)\s+\[([^\]]*)\]\s?(.*)$")


@dataclass(frozen=True)
class StatisticsColumn:
    index: int  # 1-based position in a row
    name: str
    unit: str
    description: str


def _package_version() -> str:
    try:
        from importlib.metadata import version

        return version("cosmo_spmhd")
    except Exception:
        return "unknown"


def _format_value(name: str, value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        return "%d" % int(value)
    try:
        return "%.17g" % float(value)
    except (TypeError, ValueError):
        raise TypeError(f"statistics column {name!r}: value {value!r} is not a number") from None


def _check_columns(columns) -> list[tuple[str, str, str]]:
    cols = []
    seen = set()
    for c in columns:
        name, unit, desc = c
        if not name or any(ch.isspace() for ch in name) or name.startswith("#"):
            raise ValueError(f"statistics column name {name!r} must be non-empty, without "
                             "whitespace and not start with '#'")
        if "]" in unit or "\n" in unit or "\n" in desc:
            raise ValueError(f"statistics column {name!r}: unit {unit!r} / description must "
                             "not contain ']' or newlines")
        if name in seen:
            raise ValueError(f"statistics column {name!r} declared twice")
        seen.add(name)
        cols.append((name, unit, desc))
    if not cols:
        raise ValueError("a statistics file needs at least one column")
    return cols


class StatisticsFile:
    """Writer of a statistics text file (see module docstring for the format).

    ``columns``: ``(name, unit, description)`` in row order. Without
    ``restart_time`` an existing file is replaced. With ``restart_time`` an existing
    file is kept: its columns must equal ``columns`` (names, in order), rows with
    ``t > restart_time`` are dropped (atomic rewrite: temporary file, then
    ``os.replace``) and new rows are appended; this needs a time column ``t``.
    """

    def __init__(self, path, columns: Iterable[tuple[str, str, str]], *,
                 restart_time: float | None = None):
        self.path = os.fspath(path)
        self.columns = _check_columns(columns)
        self.names = [c[0] for c in self.columns]
        if restart_time is not None and os.path.exists(self.path):
            self._truncate_for_restart(float(restart_time))
            self._fh = open(self.path, "a", encoding="ascii")
            self._fh.write(f"# restart: rows with {TIME_COLUMN} > {restart_time!r} dropped, "
                           f"appending from {_now()}\n")
        else:
            self._fh = open(self.path, "w", encoding="ascii")
            self._fh.write(self._header_text())
        self._fh.flush()

    def _header_text(self) -> str:
        lines = [
            "# cosmo_spmhd statistics",
            f"# code: cosmo_spmhd {_package_version()}",
            f"# created: {_now()}",
        ]
        for i, (name, unit, desc) in enumerate(self.columns, start=1):
            lines.append(f"# column {i}: {name} [{unit}] {desc}".rstrip())
        lines.append("# " + " ".join(self.names))
        return "\n".join(lines) + "\n"

    def _truncate_for_restart(self, restart_time: float) -> None:
        existing = [c.name for c in statistics_columns(self.path)]
        if existing != self.names:
            raise ValueError(f"statistics file {self.path!r} has columns {existing}, the run "
                             f"writes {self.names}: cannot append on restart")
        if TIME_COLUMN not in self.names:
            raise ValueError(f"restart truncation of {self.path!r} needs a {TIME_COLUMN!r} column")
        it = self.names.index(TIME_COLUMN)
        kept = []
        with open(self.path, encoding="ascii") as fh:
            for line in fh:
                if line.startswith("#") or not line.strip():
                    kept.append(line)
                    continue
                tokens = line.split()
                if len(tokens) != len(self.names):
                    # a partial last line from a crash: drop it
                    continue
                if float(tokens[it]) <= restart_time:
                    kept.append(line if line.endswith("\n") else line + "\n")
        tmp = self.path + ".tmp"
        with open(tmp, "w", encoding="ascii") as fh:
            fh.writelines(kept)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)

    def write(self, row: Mapping[str, object]) -> None:
        """Write one row and flush. Every column must be given, and nothing else."""
        missing = [n for n in self.names if n not in row]
        if missing:
            raise KeyError(f"statistics row for {self.path!r} misses column(s) {missing}")
        extra = [k for k in row if k not in self.names]
        if extra:
            raise KeyError(f"statistics row for {self.path!r} has undeclared column(s) {extra}")
        self._fh.write(" ".join(_format_value(n, row[n]) for n in self.names) + "\n")
        self._fh.flush()

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()

    def __enter__(self) -> "StatisticsFile":
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False


def _now() -> str:
    return _time.strftime("%Y-%m-%d %H:%M:%S %Z")


def _open_for_reading(path):
    """The statistics file, or its gzipped copy ``path + '.gz'`` when only that exists: a
    sweep keeps finished runs' statistics compressed beside its report (sweep.archive_run)."""
    path = os.fspath(path)
    if not os.path.exists(path) and os.path.exists(path + ".gz"):
        return gzip.open(path + ".gz", "rt", encoding="ascii")
    return open(path, encoding="ascii")


def statistics_columns(path) -> list[StatisticsColumn]:
    """Column metadata (index, name, unit, description) from a statistics file header."""
    cols = []
    with _open_for_reading(path) as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            m = _COLUMN_RE.match(line.rstrip("\n"))
            if m:
                cols.append(StatisticsColumn(int(m.group(1)), m.group(2), m.group(3).strip(),
                                             m.group(4).strip()))
    if not cols:
        raise ValueError(f"{os.fspath(path)!r} has no '# column N: ...' header lines")
    for k, c in enumerate(cols, start=1):
        if c.index != k:
            raise ValueError(f"{os.fspath(path)!r}: column numbers not 1..n in order "
                             f"(found {c.index} at position {k})")
    return cols


class StatisticsTable(np.ndarray):
    """Structured array of a statistics file, with the column metadata attached.

    ``table["B_rms"]`` gives a column; ``keys()``, ``items()``, ``get()`` and
    ``table.columns`` (list of StatisticsColumn) make it usable like a dict.
    """

    def __array_finalize__(self, obj):
        self.columns = getattr(obj, "columns", None)

    def keys(self) -> list[str]:
        return list(self.dtype.names)

    def items(self):
        return [(k, np.asarray(self[k])) for k in self.dtype.names]

    def get(self, name: str, default=None):
        return np.asarray(self[name]) if name in self.dtype.names else default

    def unit(self, name: str) -> str:
        return next(c.unit for c in self.columns if c.name == name)


def _is_int_token(tok: str) -> bool:
    t = tok[1:] if tok[:1] in "+-" else tok
    return t.isdigit()


def read_statistics(path) -> StatisticsTable:
    """Read a statistics file into a structured array (int64 or float64 per column).

    A column is int64 when every value in it is written as an integer, else float64.
    """
    path = os.fspath(path)
    cols = statistics_columns(path)
    names = [c.name for c in cols]
    rows = []
    with _open_for_reading(path) as fh:
        for lineno, line in enumerate(fh, start=1):
            if line.startswith("#") or not line.strip():
                continue
            tokens = line.split()
            if len(tokens) != len(names):
                raise ValueError(f"{path!r} line {lineno}: {len(tokens)} values, "
                                 f"{len(names)} columns declared")
            rows.append(tokens)
    dtypes = []
    for j, name in enumerate(names):
        is_int = bool(rows) and all(_is_int_token(r[j]) for r in rows)
        dtypes.append((name, "i8" if is_int else "f8"))
    table = np.empty(len(rows), dtype=dtypes)
    for j, (name, dt) in enumerate(dtypes):
        conv = int if dt == "i8" else float
        table[name] = [conv(r[j]) for r in rows]
    out = table.view(StatisticsTable)
    out.columns = cols
    return out
