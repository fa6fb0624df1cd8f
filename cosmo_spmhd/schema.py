"""The vocabulary of parameter declarations: :class:`Param`, :class:`Section`,
:class:`Rule`, :class:`Violation` and the :class:`Schema` that holds them.

:mod:`cosmo_spmhd.parameters` declares every scene parameter with these;
:mod:`cosmo_spmhd.config` loads, validates and documents scenes against the declared
schema. Both import this module, which imports neither.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["REQUIRED", "Param", "Section", "Rule", "Violation", "Schema", "scheme_is",
           "scheme_is_not", "format_value", "closest_name"]

_TYPES = (float, int, str, bool)
_TYPE_NAMES = {float: "float", int: "int", str: "str", bool: "bool"}


# --------------------------------------------------------------------------
# declarations
# --------------------------------------------------------------------------


class _Required:
    """Sentinel: the parameter has no default and must be given."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "REQUIRED"

    def __reduce__(self):
        return (_Required, ())

    def __bool__(self) -> bool:
        return False


REQUIRED = _Required()


def format_value(value: Any) -> str:
    """A value as it appears in messages: strings quoted, TOML-style bools."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {format_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return repr(value)


def _fmt_bound(x: Any) -> str | None:
    """A range bound for display: 0.0 -> '0', 0.8 -> '0.8'."""
    if x is None:
        return None
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x) if isinstance(x, float) else str(x)


def _type_of(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, dict):
        return "table"
    if isinstance(value, list):
        return "array"
    return type(value).__name__


@dataclass(frozen=True)
class Param:
    """One declared parameter.

    ``type`` is one of ``float, int, str, bool``.  An int is accepted (and
    converted) where a float is declared; a bool is never a number; a float
    is never accepted as an int.  ``default=REQUIRED`` makes the key
    mandatory.  ``min``/``max`` bound numbers (inclusive unless
    ``min_exclusive``/``max_exclusive``); ``choices`` restricts the values.
    """

    section: str
    key: str
    type: type
    default: Any = REQUIRED
    doc: str = ""
    unit: str = ""
    choices: tuple | None = None
    min: float | int | None = None
    max: float | int | None = None
    min_exclusive: bool = False
    max_exclusive: bool = False
    # A scheme condition (``scheme_is``) under which a required key may be left out: the
    # module that reads it is not used then (e.g. time_end in a cosmological run).
    optional_if: Any = None

    def __post_init__(self) -> None:
        where = f"Param {self.section}:{self.key}"
        if self.type not in _TYPES:
            raise TypeError(f"{where}: type must be one of float, int, str, bool, not {self.type!r}")
        if not self.section or not self.key:
            raise ValueError(f"{where}: empty section or key")
        if self.choices is not None:
            choices = tuple(self.choices)
            if not choices:
                raise ValueError(f"{where}: empty choices")
            conv = []
            for c in choices:
                v, problem = self._convert(c)
                if problem:
                    raise TypeError(f"{where}: choice {c!r}: {problem}")
                conv.append(v)
            object.__setattr__(self, "choices", tuple(conv))
        if (self.min is not None or self.max is not None) and self.type not in (float, int):
            raise TypeError(f"{where}: min/max only apply to numbers")
        for bound in (self.min, self.max):
            if bound is not None and (isinstance(bound, bool) or not isinstance(bound, (int, float))):
                raise TypeError(f"{where}: bound {bound!r} is not a number")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"{where}: min > max")
        if self.default is not REQUIRED:
            value, problem = self.check(self.default)
            if problem:
                raise ValueError(f"{where}: default {self.default!r} is invalid: {problem}")
            object.__setattr__(self, "default", value)

    # -- properties --------------------------------------------------------

    @property
    def name(self) -> str:
        """``"Section:key"``."""
        return f"{self.section}:{self.key}"

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def type_name(self) -> str:
        return _TYPE_NAMES[self.type]

    def range_text(self) -> str:
        """The range in interval notation, '' if unbounded."""
        lo, hi = _fmt_bound(self.min), _fmt_bound(self.max)
        if lo is not None and hi is not None:
            return (
                ("(" if self.min_exclusive else "[")
                + f"{lo}, {hi}"
                + (")" if self.max_exclusive else "]")
            )
        if lo is not None:
            return (">" if self.min_exclusive else ">=") + f" {lo}"
        if hi is not None:
            return ("<" if self.max_exclusive else "<=") + f" {hi}"
        return ""

    def allowed_text(self) -> str:
        """What is allowed, as used in the documentation table."""
        if self.choices is not None:
            return ", ".join(format_value(c) for c in self.choices)
        if self.type is bool:
            return "true, false"
        return self.range_text() or "any"

    def describe(self) -> str:
        """What is allowed, as used in error messages."""
        t = self.type_name
        if self.choices is not None:
            s = f"{t}, one of {self.allowed_text()}"
        elif self.type is bool:
            s = "bool (true or false)"
        else:
            r = self.range_text()
            if not r:
                s = t
            elif r[0] in "[(":
                s = f"{t} in {r}"
            else:
                s = f"{t} {r}"
        if self.type is float:
            s += " (an int is accepted)"
        if self.unit:
            s += f" [unit {self.unit}]"
        return s

    # -- validation ----------------------------------------------------------

    def _convert(self, value: Any) -> tuple[Any, str | None]:
        t = self.type
        if t is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                extra = " (true/false is not a number)" if isinstance(value, bool) else ""
                return value, f"wrong type {_type_of(value)}{extra}"
            value = float(value)
            if math.isnan(value):
                return value, "out of range (nan is not allowed)"
            return value, None
        if t is int:
            if isinstance(value, bool):
                return value, "wrong type bool (true/false is not a number)"
            if isinstance(value, float):
                return value, "wrong type float (a float is never accepted as an int; write it without a decimal point)"
            if not isinstance(value, int):
                return value, f"wrong type {_type_of(value)}"
            return value, None
        if t is bool:
            if not isinstance(value, bool):
                return value, f"wrong type {_type_of(value)} (write true or false)"
            return value, None
        # str
        if not isinstance(value, str):
            return value, f"wrong type {_type_of(value)} (quote strings in TOML)"
        return value, None

    def suggest(self, value: Any) -> Any:
        """The closest allowed choice to a rejected string value, or None."""
        if self.choices is None or not isinstance(value, str):
            return None
        strs = [c for c in self.choices if isinstance(c, str)]
        return closest_name(value, strs)

    def check(self, value: Any) -> tuple[Any, str | None]:
        """Convert and validate ``value``.

        Returns ``(converted_value, None)`` or ``(value, problem)`` where
        ``problem`` says what is wrong (without the allowed set)."""
        v, problem = self._convert(value)
        if problem:
            return value, problem
        if self.choices is not None and v not in self.choices:
            return value, "value not allowed"
        if self.type in (int, float):
            lo, hi = self.min, self.max
            if lo is not None and (v < lo or (self.min_exclusive and v == lo)):
                return value, "out of range"
            if hi is not None and (v > hi or (self.max_exclusive and v == hi)):
                return value, "out of range"
        return v, None


class _Condition:
    """Callable ``Scheme dict -> bool`` that can describe itself."""

    def __init__(self, key: str, value: Any, negate: bool):
        self.key = key
        self.value = value
        self.negate = negate
        self.keys = (key,)

    def __call__(self, scheme: Mapping[str, Any]) -> bool:
        return (scheme[self.key] == self.value) != self.negate

    def describe(self) -> str:
        op = "!=" if self.negate else "=="
        return f"Scheme:{self.key} {op} {format_value(self.value)}"

    def __repr__(self) -> str:
        return f"<enabled if {self.describe()}>"


def scheme_is(key: str, value: Any) -> _Condition:
    """``enabled_if`` condition: ``Scheme:key == value``."""
    return _Condition(key, value, negate=False)


def scheme_is_not(key: str, value: Any) -> _Condition:
    """``enabled_if`` condition: ``Scheme:key != value``."""
    return _Condition(key, value, negate=True)


class Section:
    """A group of parameters (one TOML table).

    ``enabled_if`` is ``None`` (always enabled) or a callable taking the
    resolved ``[Scheme]`` values (a dict) and returning bool.  Callables made
    by :func:`scheme_is` / :func:`scheme_is_not` describe themselves in error
    messages; for any other callable give ``enabled_doc``.
    """

    def __init__(
        self,
        name: str,
        params: Sequence[Param],
        enabled_if: Callable[[Mapping[str, Any]], bool] | None = None,
        doc: str = "",
        enabled_doc: str = "",
    ):
        self.name = name
        self.enabled_if = enabled_if
        self.doc = doc
        self.enabled_doc = enabled_doc
        params = tuple(params)
        seen: dict[str, Param] = {}
        for p in params:
            if not isinstance(p, Param):
                raise TypeError(f"Section {name}: {p!r} is not a Param")
            if p.section != name:
                raise ValueError(f"Section {name}: Param {p.name} declares section {p.section!r}")
            if p.key in seen:
                raise ValueError(f"Section {name}: key {p.key!r} declared twice")
            seen[p.key] = p
        self.params: dict[str, Param] = seen

    @property
    def always(self) -> bool:
        return self.enabled_if is None

    def is_enabled(self, scheme: Mapping[str, Any]) -> bool:
        return True if self.enabled_if is None else bool(self.enabled_if(dict(scheme)))

    def condition_text(self) -> str:
        if self.enabled_if is None:
            return "always"
        if hasattr(self.enabled_if, "describe"):
            return self.enabled_if.describe()
        return self.enabled_doc or "its enabling condition on [Scheme] holds"

    def condition_keys(self) -> tuple[str, ...] | None:
        return getattr(self.enabled_if, "keys", None)

    def __iter__(self) -> Iterator[Param]:
        return iter(self.params.values())

    def __repr__(self) -> str:
        return f"Section({self.name!r}, {len(self.params)} params, enabled: {self.condition_text()})"


@dataclass(frozen=True)
class Violation:
    """What a :class:`Rule` returns for a failed cross-check."""

    section: str
    key: str
    message: str
    kind: str = "check"


@dataclass(frozen=True)
class Rule:
    """A cross-check run after per-key validation.

    ``check(get)`` receives ``get(section, key) -> value`` and returns
    ``None``, one :class:`Violation` or an iterable of them.  If the rule
    reads a key that is disabled or already failed per-key validation, the
    rule is skipped (that key's error is already reported).  ``sections``
    lists the sections the rule concerns, for the documentation.
    """

    doc: str
    check: Callable[[Callable[[str, str], Any]], Any]
    sections: tuple[str, ...] = ()


class Schema:
    """All sections (in file order), rules and reserved section names."""

    def __init__(
        self,
        sections: Sequence[Section],
        rules: Sequence[Rule] = (),
        scheme_section: str = "Scheme",
        reserved_sections: Mapping[str, str] | None = None,
        families: Mapping[str, Mapping[str, Any]] | None = None,
    ):
        self.sections: dict[str, Section] = {}
        for s in sections:
            if s.name in self.sections:
                raise ValueError(f"section {s.name!r} declared twice")
            self.sections[s.name] = s
        if scheme_section not in self.sections:
            raise ValueError(f"the scheme section [{scheme_section}] is not declared")
        if not self.sections[scheme_section].always:
            raise ValueError(f"the scheme section [{scheme_section}] must always be enabled")
        for s in self.sections.values():
            if s.always:
                continue
            keys = s.condition_keys()
            for k in keys or ():
                if k not in self.sections[scheme_section].params:
                    raise ValueError(f"section [{s.name}] depends on undeclared {scheme_section}:{k}")
        self.rules = tuple(rules)
        self.scheme_section = scheme_section
        self.reserved_sections = dict(reserved_sections or {})
        self.families = {k: dict(v) for k, v in (families or {}).items()}

    def param(self, section: str, key: str) -> Param | None:
        s = self.sections.get(section)
        return None if s is None else s.params.get(key)

    def params(self) -> Iterator[Param]:
        for s in self.sections.values():
            yield from s

    def scheme_defaults(self) -> dict[str, Any]:
        return {p.key: p.default for p in self.sections[self.scheme_section]}


def closest_name(word: str, candidates: Iterable[str]) -> str | None:
    """The candidate a mistyped ``word`` most likely meant (case-insensitive match, close
    spelling or a unique prefix), or None."""
    candidates = list(candidates)
    for c in candidates:
        if c.lower() == word.lower():
            return c
    close = difflib.get_close_matches(word, candidates, n=1, cutoff=0.6)
    if not close and word:
        close = [c for c in candidates if c.lower().startswith(word.lower())][:2]
        close = close if len(close) == 1 else []
    if not close:
        low = {c.lower(): c for c in candidates}
        close = [low[c] for c in difflib.get_close_matches(word.lower(), list(low), n=1, cutoff=0.6)]
    return close[0] if close else None
