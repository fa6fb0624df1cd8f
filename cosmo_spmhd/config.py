"""Scene files: parameter declarations, loading, validation, documentation.

A *scene* is one TOML file (``runs/<family>/*.toml``).  Its sections follow
SWIFT's parameter-file sections.  Every parameter is declared exactly once, in
:mod:`cosmo_spmhd.parameters`, with a :class:`Param`; the declarations are
grouped into :class:`Section` objects, some of which are only allowed when a
physics module is switched on in ``[Scheme]`` (``enabled_if``).  Cross-checks
between keys are :class:`Rule` objects.  These classes are defined in
:mod:`cosmo_spmhd.schema` and re-exported here.

Loading (:func:`load_scene`, :func:`load_scene_text`) validates *everything*
before returning and raises :class:`SceneError` listing every problem found
(one per line, each naming the file, section, key, offending value and what is
allowed).  The returned :class:`Scene` holds the effective parameters
(defaults filled in) of the enabled sections only.

Overrides are strings ``"Section:key=value"``.  The value is read as a TOML
value when it parses as one (``0.1``, ``true``, ``"text"``) and as a bare
string otherwise (``glass``).  For a key declared ``str`` the raw text is kept
when it would parse as a non-string TOML value (``Snapshots:basename=2024``
gives the string ``"2024"``).

Command line::

    python -m cosmo_spmhd.config docs [--root DIR] [--check]
    python -m cosmo_spmhd.config check SCENE.toml [--set Section:key=value ...]
"""

from __future__ import annotations

import copy
import math
import os
import sys
import tomllib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

# The declaration vocabulary lives in schema.py (parameters.py declares with it); these
# names are re-exported here, where scenes are loaded.
from .parameters import SCHEMA
from .schema import (REQUIRED, Param, Rule, Schema, Section, Violation, closest_name,
                     format_value, scheme_is, scheme_is_not)

__all__ = [
    "REQUIRED",
    "Param",
    "Section",
    "Rule",
    "Violation",
    "Schema",
    "scheme_is",
    "scheme_is_not",
    "SceneError",
    "SceneIssue",
    "Scene",
    "SectionValues",
    "load_scene",
    "load_scene_text",
    "load_scene_flat",
    "default_schema",
    "family_scheme",
    "family_sections",
    "parameter_table",
    "write_parameter_docs",
    "write_all_parameter_docs",
    "DOCS_BEGIN",
    "DOCS_END",
    "main",
]

DOCS_BEGIN = "<!-- params:begin -->"
DOCS_END = "<!-- params:end -->"


class _Unavailable(Exception):
    """A cross-check touched a key that is disabled or already in error."""


def default_schema() -> Schema:
    """The project's schema, declared in :mod:`cosmo_spmhd.parameters`."""
    return SCHEMA


# --------------------------------------------------------------------------
# errors
# --------------------------------------------------------------------------


_MISSING = object()


@dataclass(frozen=True)
class SceneIssue:
    """One problem found in a scene.

    ``kind`` is one of: ``toml`` (file unreadable / not TOML), ``override``
    (malformed override), ``toplevel`` (key outside any section),
    ``unknown_section``, ``reserved_section``, ``unknown_key``,
    ``disabled_section``, ``missing``, ``type``, ``choice``, ``range``,
    ``check`` (failed cross-check), ``not_implemented``."""

    kind: str
    path: str
    section: str | None
    key: str | None
    value: Any
    message: str
    origin: str | None = None  # the override that set the value, if any

    def __str__(self) -> str:
        where = ""
        if self.section is not None and self.key is not None:
            where = f"[{self.section}] {self.key}"
            if self.value is not _MISSING:
                where += f" = {format_value(self.value)}"
        elif self.section is not None:
            where = f"[{self.section}]"
        elif self.key is not None:
            where = f"{self.key}"
            if self.value is not _MISSING:
                where += f" = {format_value(self.value)}"
        text = f"{self.path}: "
        if where:
            text += where + ": "
        text += self.message
        if self.origin:
            text += f" (set by override {self.origin!r})"
        return text


class SceneError(ValueError):
    """A scene file is invalid.  ``issues`` lists every problem found."""

    def __init__(self, path: str, issues: Sequence[SceneIssue]):
        self.path = str(path)
        self.issues = tuple(issues)
        n = len(self.issues)
        head = f"invalid scene {self.path}: {n} error{'s' if n != 1 else ''}"
        super().__init__(head + "\n" + "\n".join("  " + str(i) for i in self.issues))

    @property
    def kinds(self) -> list[str]:
        return [i.kind for i in self.issues]

    def __reduce__(self):
        return (SceneError, (self.path, self.issues))


# --------------------------------------------------------------------------
# loaded scene
# --------------------------------------------------------------------------


class SectionValues(Mapping):
    """Read-only effective values of one section; keys also as attributes."""

    __slots__ = ("_name", "_values")

    def __init__(self, name: str, values: Mapping[str, Any]):
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_values", dict(values))

    @property
    def name(self) -> str:
        return self._name

    def __getitem__(self, key: str) -> Any:
        try:
            return self._values[key]
        except KeyError:
            hint = closest_name(key, self._values) if isinstance(key, str) else None
            msg = f"[{self._name}] has no key {key!r}"
            if hint:
                msg += f"; did you mean {hint!r}?"
            msg += f" (keys: {', '.join(self._values)})"
            raise KeyError(msg) from None

    def __getattr__(self, key: str) -> Any:
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            return self[key]
        except KeyError as exc:
            raise AttributeError(exc.args[0]) from None

    def __setattr__(self, key, value):
        raise AttributeError(f"[{self._name}] is read-only; use Scene.with_overrides()")

    def __delattr__(self, key):
        raise AttributeError(f"[{self._name}] is read-only")

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __dir__(self):
        return list(super().__dir__()) + list(self._values)

    def __repr__(self) -> str:
        body = ", ".join(f"{k}={format_value(v)}" for k, v in self._values.items())
        return f"<[{self._name}] {body}>"

    def __reduce__(self):
        return (SectionValues, (self._name, self._values))


def _flat_str(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _toml_string(s: str) -> str:
    out = ['"']
    for ch in s:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ch == "\r":
            out.append("\\r")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_value(value: Any) -> str:
    """A scalar as TOML (the writer behind :meth:`Scene.to_toml`)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    raise TypeError(f"cannot write {value!r} as a TOML scalar")


def _toml_key(key: str) -> str:
    if key and all(c.isascii() and (c.isalnum() or c in "_-") for c in key):
        return key
    return _toml_string(key)


class Scene:
    """The validated, effective parameters of one scene.

    ``scene["SPH"]`` is a read-only :class:`SectionValues`
    (``scene["SPH"].resolution_eta`` or ``scene["SPH"]["resolution_eta"]``);
    ``scene["SPH:resolution_eta"]`` also works.  Only enabled sections are
    accessible.  Build scenes with :func:`load_scene`,
    :func:`load_scene_text` or :func:`load_scene_flat`.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        values: Mapping[str, Mapping[str, Any]],
        raw: Mapping[str, Any],
        overrides: Sequence[str] = (),
        schema: Schema | None = None,
    ):
        self._path = Path(path)
        self._name = str(path)
        self._values = {s: SectionValues(s, v) for s, v in values.items()}
        self._raw = copy.deepcopy(dict(raw))
        self._overrides = tuple(overrides)
        self._schema = schema

    # pickling (MPI broadcast): do not carry the default schema by value
    def __getstate__(self):
        state = self.__dict__.copy()
        if state["_schema"] is default_schema():
            state["_schema"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)

    @property
    def schema(self) -> Schema:
        return self._schema if self._schema is not None else default_schema()

    @property
    def path(self) -> Path:
        """The scene file (for :func:`load_scene_text`, ``Path(name)``)."""
        return self._path

    @property
    def name(self) -> str:
        """The scene file name as given (or the ``name`` of a text scene)."""
        return self._name

    @property
    def overrides(self) -> tuple[str, ...]:
        """The override strings applied on top of the file, in order."""
        return self._overrides

    def sections(self) -> tuple[str, ...]:
        """Names of the enabled sections, in declaration order."""
        return tuple(self._values)

    def enabled(self, section: str) -> bool:
        """Whether ``section`` is enabled.  An undeclared name is a KeyError."""
        if section not in self.schema.sections:
            raise KeyError(self._unknown_section_text(section))
        return section in self._values

    def _unknown_section_text(self, section: str) -> str:
        msg = f"unknown section {section!r}"
        hint = closest_name(section, self.schema.sections)
        if hint:
            msg += f"; did you mean {hint!r}?"
        return msg + f" (sections: {', '.join(self.schema.sections)})"

    def __contains__(self, section: object) -> bool:
        return section in self._values

    def __getitem__(self, item: str) -> Any:
        if isinstance(item, str) and ":" in item:
            section, key = item.split(":", 1)
            return self[section][key]
        try:
            return self._values[item]
        except KeyError:
            pass
        schema = self.schema
        if item in schema.sections:
            sec = schema.sections[item]
            scheme = self._values.get(schema.scheme_section, {})
            keys = sec.condition_keys() or tuple(scheme)
            here = ", ".join(f"{schema.scheme_section}:{k} = {format_value(scheme[k])}" for k in keys if k in scheme)
            raise KeyError(
                f"section [{item}] is disabled in {self._name}: it is only enabled when "
                f"{sec.condition_text()} (here {here})"
            )
        raise KeyError(self._unknown_section_text(str(item)))

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Effective values ``{section: {key: value}}`` of enabled sections."""
        return {s: dict(v) for s, v in self._values.items()}

    def flatten(self) -> dict[str, str]:
        """``"Section:key" -> str`` of every effective parameter (for snapshots).

        Floats are written with ``repr``, bools as ``true``/``false``; the
        result is read back exactly by :func:`load_scene_flat`."""
        return {f"{s}:{k}": _flat_str(v) for s, sec in self._values.items() for k, v in sec.items()}

    def unused(self) -> dict[str, str]:
        """Parameters given but not used: always empty (unknown keys are errors)."""
        return {}

    def with_overrides(self, overrides: Iterable[str]) -> Scene:
        """A new scene: this scene's file and overrides plus ``overrides``."""
        overrides = [overrides] if isinstance(overrides, str) else list(overrides)
        return _build(copy.deepcopy(self._raw), self._name, list(self._overrides) + overrides, self._schema)

    def to_toml(self, comments: bool = False) -> str:
        """TOML text of the effective parameters (enabled sections only).

        With ``comments=True`` each key is preceded by its doc and unit."""
        schema = self.schema
        lines = [f"# Effective parameters of scene {self._name}"]
        if self._overrides:
            lines.append("# overrides: " + " ".join(self._overrides))
        for s, sec in self._values.items():
            lines.append("")
            decl = schema.sections.get(s)
            if comments and decl is not None and decl.doc:
                lines.append(f"# {decl.doc}")
            lines.append(f"[{_toml_key(s)}]")
            for k, v in sec.items():
                if comments and decl is not None and k in decl.params:
                    p = decl.params[k]
                    note = p.doc + (f" [{p.unit}]" if p.unit else "")
                    if note:
                        lines.append(f"# {note}")
                lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
        return "\n".join(lines) + "\n"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scene):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # mutable-looking container semantics; compare by value

    def __repr__(self) -> str:
        return f"<Scene {self._name}: {', '.join(self._values)}>"


# --------------------------------------------------------------------------
# loading and validation
# --------------------------------------------------------------------------


def _parse_override(text: str, schema: Schema) -> tuple[str, str, Any] | str:
    """``"Section:key=value"`` -> (section, key, value), or a problem string."""
    if not isinstance(text, str):
        return f"override {text!r} is not a string"
    if "=" not in text:
        parts = text.split(":")
        if len(parts) == 3 and all(p.strip() for p in parts[:2]):
            return (
                "malformed override: expected 'Section:key=value'; "
                f"did you mean {parts[0].strip()}:{parts[1].strip()}={parts[2].strip()!s}?"
            )
        return "malformed override: expected 'Section:key=value' (no '=' found)"
    lhs, rhs = text.split("=", 1)
    if lhs.count(":") != 1:
        return "malformed override: expected 'Section:key=value' (the part before '=' must be 'Section:key')"
    section, key = (x.strip() for x in lhs.split(":"))
    if not section or not key:
        return "malformed override: expected 'Section:key=value' (empty section or key)"
    raw = rhs.strip()
    value: Any = raw
    try:
        parsed = tomllib.loads(f"v = {raw}")
    except tomllib.TOMLDecodeError:
        parsed = None
    if parsed is not None and list(parsed) == ["v"]:
        value = parsed["v"]
        p = schema.param(section, key)
        if p is not None and p.type is str and not isinstance(value, str):
            value = raw  # a str key keeps the text as written
    return section, key, value


def _build(
    raw: dict,
    name: str,
    overrides: Sequence[str],
    schema: Schema | None,
    base_issues: Sequence[SceneIssue] = (),
) -> Scene:
    """Apply ``overrides`` to ``raw`` (parsed TOML), validate, make a Scene."""
    sch = schema if schema is not None else default_schema()
    path = str(name)
    issues: list[SceneIssue] = list(base_issues)
    origin: dict[tuple[str, str], str] = {}
    if isinstance(overrides, str):
        overrides = [overrides]
    overrides = list(overrides)
    file_raw = copy.deepcopy(raw)

    def issue(kind, section, key, value, message, org=None):
        issues.append(SceneIssue(kind, path, section, key, value, message, org))

    # ---- overrides -----------------------------------------------------
    for text in overrides:
        parsed = _parse_override(text, sch)
        if isinstance(parsed, str):
            issue("override", None, None, _MISSING, f"override {text!r}: {parsed}")
            continue
        section, key, value = parsed
        table = raw.setdefault(section, {})
        if not isinstance(table, dict):
            issue(
                "override", None, None, _MISSING,
                f"override {text!r}: {section!r} is a top-level key in the file, not a section",
            )
            continue
        table[key] = value
        origin[(section, key)] = text

    # ---- top level -------------------------------------------------------
    present: dict[str, dict] = {}
    for sname, table in raw.items():
        if not isinstance(table, dict):
            msg = "key outside any section; parameters belong in a [Section] table"
            owners = [s.name for s in sch.sections.values() if sname in s.params]
            if owners:
                msg += f"; {sname!r} is a key of " + ", ".join(f"[{o}]" for o in owners)
            issue("toplevel", None, sname, table, msg)
            continue
        if sname not in sch.sections:
            if sname in sch.reserved_sections:
                issue("reserved_section", sname, None, _MISSING,
                      f"section [{sname}] is not implemented in this version: {sch.reserved_sections[sname]}")
                continue
            msg = f"unknown section [{sname}]"
            hint = closest_name(sname, sch.sections)
            if hint:
                msg += f"; did you mean [{hint}]?"
            msg += f"; known sections: {', '.join(sch.sections)}"
            org = next((origin[(sname, k)] for k in table if (sname, k) in origin), None)
            issue("unknown_section", sname, None, _MISSING, msg, org)
            continue
        present[sname] = table

    # ---- per-section validation -------------------------------------------
    values: dict[str, dict[str, Any]] = {}
    bad: set[tuple[str, str]] = set()

    def validate(sec: Section) -> None:
        table = present.get(sec.name, {})
        out: dict[str, Any] = {}
        for key, value in table.items():
            p = sec.params.get(key)
            org = origin.get((sec.name, key))
            if p is None:
                msg = "unknown key"
                owners = [s.name for s in sch.sections.values() if key in s.params and s.name != sec.name]
                hint = None if owners else closest_name(key, sec.params)
                if owners:  # an exact key of another section beats a fuzzy match here
                    msg += f"; {key!r} is a key of " + ", ".join(f"[{o}]" for o in owners)
                elif hint:
                    msg += f"; did you mean {hint!r}?"
                msg += f"; known keys in [{sec.name}]: {', '.join(sec.params)}"
                issue("unknown_key", sec.name, key, value, msg, org)
                bad.add((sec.name, key))
                continue
            conv, problem = p.check(value)
            if problem:
                if problem.startswith("wrong type"):
                    kind = "type"
                elif problem.startswith("value not allowed"):
                    kind = "choice"
                else:
                    kind = "range"
                msg = f"{problem}; allowed: {p.describe()}"
                hint = p.suggest(value) if kind == "choice" else None
                if hint is not None:
                    msg += f"; did you mean {format_value(hint)}?"
                issue(kind, sec.name, key, value, msg, org)
                bad.add((sec.name, key))
                continue
            out[key] = conv
        ordered: dict[str, Any] = {}
        for p in sec:
            if p.key in out:
                ordered[p.key] = out[p.key]
            elif (sec.name, p.key) in bad:
                continue
            elif p.required and p.optional_if is not None and scheme_name in values \
                    and p.optional_if(values[scheme_name]):
                continue
            elif p.required:
                doc = f" ({p.doc})" if p.doc else ""
                issue("missing", sec.name, p.key, _MISSING,
                      f"required key is missing; expected {p.describe()}{doc}")
                bad.add((sec.name, p.key))
            else:
                ordered[p.key] = p.default
        values[sec.name] = ordered

    scheme_name = sch.scheme_section
    for sec in sch.sections.values():
        if sec.always:
            validate(sec)
    scheme_ok = not any(s == scheme_name for s, _ in bad)
    scheme = values[scheme_name]
    for sec in sch.sections.values():
        if sec.always:
            continue
        if scheme_ok:
            if sec.is_enabled(scheme):
                validate(sec)
            elif sec.name in present:
                keys = sec.condition_keys() or tuple(scheme)
                here = ", ".join(f"{scheme_name}:{k} = {format_value(scheme[k])}" for k in keys)
                table = present[sec.name]
                org = next((origin[(sec.name, k)] for k in table if (sec.name, k) in origin), None)
                issue("disabled_section", sec.name, None, _MISSING,
                      f"section [{sec.name}] is only allowed when {sec.condition_text()} (here {here})", org)
        elif sec.name in present:
            # [Scheme] itself is invalid: check the keys of what is there so
            # that every error is reported, but do not judge enablement.
            validate(sec)

    # ---- cross-checks -------------------------------------------------------
    enabled_values = values  # a rule reading a bad or absent key is skipped

    def get(section: str, key: str) -> Any:
        if (section, key) in bad or section not in enabled_values or key not in enabled_values[section]:
            raise _Unavailable
        return enabled_values[section][key]

    for rule in sch.rules:
        try:
            result = rule.check(get)
        except _Unavailable:
            continue
        if result is None:
            continue
        if isinstance(result, Violation):
            result = [result]
        for v in result:
            val = enabled_values.get(v.section, {}).get(v.key, _MISSING)
            issue(v.kind, v.section, v.key, val, v.message, origin.get((v.section, v.key)))

    if issues:
        raise SceneError(path, issues)
    final = {s: values[s] for s in sch.sections if s in values}
    # The scene keeps the file's content *before* overrides, so that
    # with_overrides() re-applies the whole override list in order.
    return Scene(name, final, file_raw, overrides, schema)


def load_scene_text(
    text: str,
    name: str = "<string>",
    overrides: Iterable[str] = (),
    schema: Schema | None = None,
) -> Scene:
    """Parse and validate a scene given as TOML text."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(str(name), [SceneIssue("toml", str(name), None, None, _MISSING, f"not valid TOML: {exc}")]) from None
    return _build(raw, str(name), list(overrides), schema)


def load_scene(
    path: str | os.PathLike,
    overrides: Iterable[str] = (),
    schema: Schema | None = None,
) -> Scene:
    """Read, parse and validate the scene file ``path``.

    Raises :class:`SceneError` (a ValueError) for an unreadable file, bad
    TOML or any invalid parameter; all problems are reported together."""
    name = os.fspath(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise SceneError(str(name), [SceneIssue("toml", str(name), None, None, _MISSING,
                                                 f"cannot read scene file: {exc.strerror or exc}")]) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(str(name), [SceneIssue("toml", str(name), None, None, _MISSING,
                                                 f"not UTF-8 text: {exc}")]) from None
    return load_scene_text(text, name=name, overrides=overrides, schema=schema)


def load_scene_flat(
    params: Mapping[str, Any],
    name: str = "<flat>",
    overrides: Iterable[str] = (),
    schema: Schema | None = None,
) -> Scene:
    """Rebuild a scene from :meth:`Scene.flatten` output (e.g. a snapshot's
    ``Parameters`` group, whose values may be ``bytes``).

    Each string is converted by the declared type of its key, so a string
    parameter that looks like a number stays a string."""
    sch = schema if schema is not None else default_schema()
    raw: dict[str, dict[str, Any]] = {}
    issues: list[SceneIssue] = []
    for full, value in params.items():
        if isinstance(value, (bytes, bytearray)):
            value = value.decode("utf-8")
        if hasattr(value, "item") and not isinstance(value, str):  # numpy scalar
            value = value.item()
            if isinstance(value, bytes):
                value = value.decode("utf-8")
        if not isinstance(full, str) or full.count(":") != 1:
            issues.append(SceneIssue("override", str(name), None, None, _MISSING,
                                     f"flattened name {full!r} is not 'Section:key'"))
            continue
        section, key = full.split(":")
        p = sch.param(section, key)
        if p is not None and isinstance(value, str):
            text = value.strip()
            try:
                if p.type is str:
                    value = value
                elif p.type is bool:
                    low = text.lower()
                    if low in ("true", "1", "yes"):
                        value = True
                    elif low in ("false", "0", "no"):
                        value = False
                elif p.type is int:
                    value = int(text)
                elif p.type is float:
                    value = float(text)
            except ValueError:
                pass  # left as a string: reported as a type error
        raw.setdefault(section, {})[key] = value
    return _build(raw, str(name), list(overrides), schema, base_issues=issues)


# --------------------------------------------------------------------------
# families and documentation
# --------------------------------------------------------------------------


def family_scheme(family: str, schema: Schema | None = None) -> dict[str, Any]:
    """The resolved ``[Scheme]`` of a family (declared defaults + the family's choices)."""
    sch = schema if schema is not None else default_schema()
    if family not in sch.families:
        hint = closest_name(family, sch.families)
        msg = f"unknown family {family!r}"
        if hint:
            msg += f"; did you mean {hint!r}?"
        raise KeyError(msg + f" (families: {', '.join(sch.families)})")
    scheme = sch.scheme_defaults()
    scheme.update(sch.families[family])
    return scheme


def family_sections(family: str, schema: Schema | None = None) -> list[Section]:
    """The sections a scene of ``family`` may use, in declaration order."""
    sch = schema if schema is not None else default_schema()
    scheme = family_scheme(family, sch)
    return [s for s in sch.sections.values() if s.is_enabled(scheme)]


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _md_value(value: Any) -> str:
    return "`" + _toml_value(value) + "`"


def parameter_table(family: str, schema: Schema | None = None) -> str:
    """The generated Markdown "Parameters" section of ``family``."""
    sch = schema if schema is not None else default_schema()
    scheme = family_scheme(family, sch)
    fixed = sch.families[family]
    sections = family_sections(family, sch)
    names = {s.name for s in sections}
    lines = [
        "## Parameters",
        "",
        "Generated from `cosmo_spmhd/parameters.py` by `python -m cosmo_spmhd.config docs`; "
        "do not edit between the markers.",
        "",
        "Scenes of this family set `[" + sch.scheme_section + "]` "
        + ", ".join(f"`{k} = {_toml_value(v)}`" for k, v in fixed.items())
        + ". Sections enabled: " + ", ".join(f"`[{s.name}]`" for s in sections) + ".",
        "An unknown section or key, a section of a disabled module, a missing required key, "
        "a wrong type or a value out of range stops the run before any work.",
        "",
        "| Section | Key | Type | Default | Allowed | Unit | Doc |",
        "|---|---|---|---|---|---|---|",
    ]
    for sec in sections:
        for p in sec:
            default = "required" if p.required else _md_value(p.default)
            if p.choices is not None:
                allowed = ", ".join(_md_value(c) for c in p.choices)
            else:
                allowed = _md(p.allowed_text())
            doc = p.doc
            if sec.name == sch.scheme_section and p.key in fixed:
                doc = f"{doc} This family: `{_toml_value(scheme[p.key])}`."
            lines.append(
                f"| {sec.name} | `{p.key}` | {p.type_name} | {default} | {allowed} | "
                f"{_md(p.unit)} | {_md(doc)} |"
            )
    rules = [r for r in sch.rules if all(s in names for s in r.sections)]
    if rules:
        lines += ["", "Cross-checks (after per-key validation):", ""]
        lines += [f"- {_md(r.doc)}" for r in rules]
    return "\n".join(lines) + "\n"


_FAMILY_TITLES = {
    "roberts_flow": "Roberts flow: kinematic dynamo in a prescribed Roberts velocity field",
    "abc_flow": "ABC flow: kinematic dynamo in a prescribed Arnold-Beltrami-Childress velocity field",
}


def write_parameter_docs(path: str | os.PathLike, family: str, schema: Schema | None = None) -> bool:
    """Write the generated Parameters table of ``family`` into the README ``path``.

    Only the text between ``<!-- params:begin -->`` and ``<!-- params:end -->``
    is replaced; a missing file is created with a one-line heading; a file
    without the markers gets them appended.  Returns True if the file changed."""
    path = Path(path)
    block = f"{DOCS_BEGIN}\n{parameter_table(family, schema)}{DOCS_END}"
    if path.exists():
        old = path.read_text(encoding="utf-8")
    else:
        old = None
    if old is None:
        title = _FAMILY_TITLES.get(family, family)
        new = f"# {title}\n\n{block}\n"
    else:
        b = old.find(DOCS_BEGIN)
        e = old.find(DOCS_END, b + len(DOCS_BEGIN)) if b >= 0 else -1
        if b >= 0 and e >= 0:
            new = old[:b] + block + old[e + len(DOCS_END):]
        else:
            new = old + ("" if old.endswith("\n") or not old else "\n") + "\n" + block + "\n"
    if new == old:
        return False
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(new, encoding="utf-8")
    os.replace(tmp, path)
    return True


def _repo_root() -> Path:
    return Path(__file__).resolve().parent.parent


def write_all_parameter_docs(root: str | os.PathLike | None = None, check: bool = False,
                             schema: Schema | None = None) -> list[Path]:
    """Regenerate ``runs/<family>/README.md`` for every family.

    Returns the files that changed (with ``check=True``: that would change,
    without writing)."""
    sch = schema if schema is not None else default_schema()
    root = Path(root) if root is not None else _repo_root()
    changed = []
    for family in sch.families:
        path = root / "runs" / family / "README.md"
        if check:
            import tempfile

            with tempfile.TemporaryDirectory() as d:
                tmp = Path(d) / "README.md"
                if path.exists():
                    tmp.write_bytes(path.read_bytes())
                if write_parameter_docs(tmp, family, sch):
                    changed.append(path)
        elif write_parameter_docs(path, family, sch):
            changed.append(path)
    return changed


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m cosmo_spmhd.config", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("docs", help="regenerate the Parameters tables in runs/<family>/README.md")
    d.add_argument("--root", default=None, help="repository root (default: the one holding this package)")
    d.add_argument("--check", action="store_true", help="only report stale files; exit 1 if any")
    c = sub.add_parser("check", help="validate a scene and print its effective parameters")
    c.add_argument("scene")
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="Section:key=value")
    c.add_argument("--comments", action="store_true", help="annotate the output with docs and units")
    args = ap.parse_args(argv)
    if args.cmd == "docs":
        changed = write_all_parameter_docs(args.root, check=args.check)
        for p in changed:
            print(("stale: " if args.check else "wrote: ") + str(p))
        if not changed:
            print("parameter docs up to date")
        return 1 if (args.check and changed) else 0
    try:
        scene = load_scene(args.scene, args.overrides)
    except SceneError as exc:
        print(exc, file=sys.stderr)
        return 2
    sys.stdout.write(scene.to_toml(comments=args.comments))
    return 0


if __name__ == "__main__":
    # Delegate to the imported module so that parameters.py and this entry
    # point share one set of classes (``python -m`` runs a second copy).
    from cosmo_spmhd.config import main as _main

    sys.exit(_main())
