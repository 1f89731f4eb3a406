"""Gear files: a gear in TOML, read with :mod:`tomllib`.

A file holds only what differs from the defaults of ``mlg params`` (the paper's gear); SI units,
angles as ``*_deg`` in degrees. The keys are the names of ``--set`` and ``mlg params``::

    [strut]               # L1, m1, m_wheel
    [loads]               # gravity, moment, flow_speed, flow_angle_deg, air_density, ...
    [actuator]            # a, b, psi_d_deg
    psi_d_deg = 6
    [[sidestay]]          # one table per sidestay assembly, in order; none = the paper's one stay
    A = [0.61878433, 1.35897094, 0.25376302]    # global X, Y, Z; B and E in strut body x, s, p
    [[case]]              # optional load cases (:class:`LoadCase`), each with a name
    name = "2.5 g"
    load_factor = 2.5

Every value is tracked: :attr:`GearFile.provenance` maps its dotted key (``actuator.psi_d_deg``,
``sidestay[2].L3``) to ``"file"`` or ``"default"``. A bad file raises :class:`GearFileError` (a
:class:`ParameterError`) whose ``field`` is that dotted key and whose message carries the file and,
where it can be found, the line. :func:`gear_to_toml` writes every value of a gear; loading it back
gives the same gear exactly (an angle in rad that no degree value maps onto comes back within 1 ulp).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field, fields
from typing import Iterator

from mlg_solver.gears.params import ActuatorGeometry, GearParams, ParameterError, Sidestay, finite_number

STRUT_NAMES = ("L1", "m1", "m_wheel", "I1")
STAY_SECTION = "sidestay"
CASE_SECTION = "case"
DIRECTIONS = ("retraction", "extension")


def _case_field(default, unit: str, doc: str, kind: str = "load"):
    return field(default=default, metadata={"unit": unit, "doc": doc, "kind": kind})


@dataclass(frozen=True)
class LoadCase:
    """One load case of a gear (a ``[[case]]`` table): the loads the actuator works against.

    Gravity is the gear's scaled by ``load_factor``; the other loads replace the gear's own where
    given (None: the gear's value). ``direction`` only labels the case: the quasi-static force of
    an extension is that of the retraction through the same states. SI units, angles in rad.
    """

    name: str = _case_field("", "-", "the case's name, unique in the file", "text")
    load_factor: float = _case_field(1.0, "1", "n: gravity scaled by n, > 0")
    flow_speed: float | None = _case_field(None, "m/s", "U_inf: air speed (default the gear's), >= 0")
    flow_angle: float | None = _case_field(None, "rad", "alpha: flow direction from the global Y axis", "angle")
    moment: float | None = _case_field(None, "N m", "pure moment M on the strut about X, > 0 aids retraction")
    unlock_force: float | None = _case_field(None, "N", "stay 1's unlock force (default the gear's)")
    direction: str = _case_field("retraction", "-", "retraction or extension (a label)", "text")

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise ParameterError("name", f"must be a non-empty string, got {self.name!r}")
        if not finite_number("load_factor", self.load_factor) > 0:
            raise ParameterError("load_factor", f"must be > 0, got {self.load_factor!r}")
        for name in ("flow_speed", "flow_angle", "moment", "unlock_force"):
            if getattr(self, name) is not None:
                finite_number(name, getattr(self, name))
        if self.flow_speed is not None and not self.flow_speed >= 0:
            raise ParameterError("flow_speed", f"must be >= 0 m/s, got {self.flow_speed!r}")
        if self.direction not in DIRECTIONS:
            raise ParameterError("direction", f"must be one of {', '.join(DIRECTIONS)}, got {self.direction!r}")

    def apply(self, params: GearParams) -> GearParams:
        """The gear under this case's loads."""
        kw = {k: getattr(self, k) for k in ("flow_speed", "flow_angle", "moment", "unlock_force")}
        return params.replace(gravity=params.gravity * self.load_factor, **{k: v for k, v in kw.items() if v is not None})


class GearFileError(ParameterError):
    """A gear file is unreadable or invalid. ``field`` is the dotted key (``sidestay[2].L3``),
    ``source`` the file, ``line`` its line number where known (else None), ``reason`` the bare message."""

    def __init__(self, key: str, reason: str, source: str, line: int | None = None):
        where = f"{source}:{line}" if line else source
        ValueError.__init__(self, f"{where}: {key}: {reason}")
        self.field, self.reason, self.source, self.line = key, reason, source, line


@dataclass(frozen=True)
class Key:
    """One key of a section: the file's (and ``--set``'s) name for a dataclass field."""

    field: object  # dataclasses.Field

    @property
    def kind(self) -> str:
        return self.field.metadata.get("kind", "")

    @property
    def name(self) -> str:
        return self.field.name + "_deg" if self.kind == "angle" else self.field.name

    @property
    def unit(self) -> str:
        return "deg" if self.kind == "angle" else self.field.metadata["unit"]

    @property
    def doc(self) -> str:
        return self.field.metadata["doc"]

    def to_si(self, value):
        return math.radians(value) if self.kind == "angle" else value

    def from_si(self, value):
        return _degrees_exact(value) if self.kind == "angle" else value


def _keys(cls, keep) -> tuple[Key, ...]:
    return tuple(Key(f) for f in fields(cls) if keep(f))


SECTIONS: dict[str, tuple[Key, ...]] = {
    "strut": _keys(GearParams, lambda f: f.name in STRUT_NAMES),
    "loads": _keys(GearParams, lambda f: f.name not in STRUT_NAMES and f.metadata["kind"] not in ("stays", "actuator")),
    "actuator": _keys(ActuatorGeometry, lambda f: True),
    STAY_SECTION: _keys(Sidestay, lambda f: True),
    CASE_SECTION: _keys(LoadCase, lambda f: True),
}  # fmt: skip


def _degrees_exact(rad: float) -> float:
    """The shortest degree value d with ``math.radians(d) == rad``; if there is none, the nearest."""
    d = math.degrees(rad)
    candidates = [round(d, n) for n in range(18)] + [math.nextafter(d, -math.inf), math.nextafter(d, math.inf)]
    return next((c for c in candidates if math.radians(c) == rad), d)


@dataclass(frozen=True)
class Entry:
    """One value of a gear as a file states it (degrees for angles, lists for points)."""

    path: str  # dotted key in the file: "actuator.psi_d_deg", "sidestay[2].L3"
    section: str
    stay: int | None  # 1-based stay number, None outside [[sidestay]]
    key: Key
    value: object

    @property
    def set_name(self) -> str:
        """The ``--set`` / ``mlg params`` name: ``psi_d_deg``, ``L3`` (stay 1), ``stay2.L3``."""
        return self.key.name if self.stay in (None, 1) else f"stay{self.stay}.{self.key.name}"


def entries(params: GearParams) -> Iterator[Entry]:
    """Every value of ``params``, section by section, in file units."""
    owners = {"strut": params, "loads": params, "actuator": params.actuator}
    for section, owner in owners.items():
        for key in SECTIONS[section]:
            value = key.from_si(getattr(owner, key.field.name))
            yield Entry(f"{section}.{key.name}", section, None, key, value)
    for k, stay in enumerate(params.stays, 1):
        for key in SECTIONS[STAY_SECTION]:
            value = key.from_si(getattr(stay, key.field.name))
            yield Entry(f"{STAY_SECTION}[{k}].{key.name}", STAY_SECTION, k, key, value)


@dataclass(frozen=True)
class GearFile:
    """A gear read from a file: the validated parameters and where each value came from."""

    params: GearParams
    source: str
    provenance: dict = field(default_factory=dict)  # dotted key -> "file" | "default"
    cases: tuple = ()  # LoadCase of every [[case]] table, in order


# --- reading ------------------------------------------------------------------------------------
class _Lines:
    """Best-effort line numbers of section headers and ``key =`` lines (tomllib reports a line only
    for a syntax error)."""

    def __init__(self, text: str):
        self.where: dict = {}
        section, stay, counts = None, None, {}
        for i, line in enumerate(text.splitlines(), 1):
            s = line.strip()
            if m := re.match(r"\[\[\s*([\w-]+)\s*\]\]", s):
                section = m[1]
                stay = counts[section] = counts.get(section, 0) + 1
                self.where.setdefault((section, stay, None), i)
            elif m := re.match(r"\[\s*([\w-]+)\s*\]", s):
                section, stay = m[1], None
                self.where.setdefault((section, None, None), i)
            elif m := re.match(r"([\w-]+)\s*=", s):
                self.where.setdefault((section, stay, m[1]), i)

    def line(self, section, stay=None, key=None):
        return self.where.get((section, stay, key)) or self.where.get((section, stay, None))


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _toml_type(v) -> str:
    names = {str: "a string", bool: "a boolean", int: "an integer", float: "a float", list: "an array", dict: "a table"}
    return names.get(type(v), type(v).__name__)


def _typed(key: Key, v):
    """The file value ``v`` of ``key`` in SI; ValueError(reason) if its TOML type does not fit."""
    if key.kind == "point":
        if not (isinstance(v, list) and len(v) == 3 and all(_is_number(x) for x in v)):
            raise ValueError(f"must be 3 numbers [{', '.join('XYZ' if key.name == 'A' else 'xsp')}], got {v!r}")
        return tuple(float(x) for x in v)
    if key.kind == "text":
        if not isinstance(v, str):
            raise ValueError(f"must be a string, got {v!r} ({_toml_type(v)})")
        return v
    if key.kind == "flag":
        if not isinstance(v, bool):
            raise ValueError(f"must be true or false, got {v!r} ({_toml_type(v)})")
        return v
    if not _is_number(v):
        raise ValueError(f"must be a number [{key.unit}], got {v!r} ({_toml_type(v)})")
    return key.to_si(float(v))


class _Reader:
    def __init__(self, text: str, source: str):
        self.source, self.lines = source, _Lines(text)
        self.present: set = set()

    def error(self, key, reason, section=None, stay=None, name=None):
        return GearFileError(key, reason, self.source, self.lines.line(section, stay, name))

    def table(self, section: str, stay: int | None, table) -> dict:
        """Dataclass keyword arguments (SI) from one section's table."""
        prefix = section if stay is None else f"{section}[{stay}]"
        header = f"[[{section}]]" if stay is not None else f"[{section}]"
        if not isinstance(table, dict):
            raise self.error(prefix, f"must be a table {header}, got {table!r}", section, stay)
        keys = {k.name: k for k in SECTIONS[section]}
        kw = {}
        for name, v in table.items():
            if name not in keys:
                raise self.error(f"{prefix}.{name}", f"unknown key; allowed in {header}: {', '.join(keys)}",
                                 section, stay, name)  # fmt: skip
            try:
                kw[keys[name].field.name] = _typed(keys[name], v)
            except ValueError as exc:
                raise self.error(f"{prefix}.{name}", str(exc), section, stay, name) from None
            self.present.add(f"{prefix}.{name}")
        return kw

    def build(self, cls, kw: dict, section_of, stay: int | None = None):
        """``cls(**kw)``, with a validation error renamed to the file key of the failing field."""
        try:
            return cls(**kw)
        except ParameterError as exc:
            reason = str(exc).removeprefix(f"{exc.field}: ")
            base, _, index = exc.field.partition("[")
            section = section_of(base)
            key = next((k for k in SECTIONS.get(section, ()) if k.field.name == base), None)
            name = key.name if key else base
            prefix = section if stay is None else f"{section}[{stay}]"
            raise self.error(f"{prefix}.{name}" + (f"[{index}" if index else ""), reason, section, stay, name) from None


def gear_file_from_text(text: str, source: str = "<string>") -> GearFile:
    """Parse and validate a gear file's text; ``source`` names it in error messages."""
    rd = _Reader(text, source)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        line = getattr(exc, "lineno", None) or (int(m[1]) if m else None)
        raise GearFileError("toml", f"not valid TOML: {exc}", source, line) from None
    for name, value in doc.items():
        if name in SECTIONS:
            continue
        if isinstance(value, (dict, list)):
            raise rd.error(name, f"unknown section; sections: {', '.join(SECTIONS)}", name)
        reason = f"a key outside the sections; keys go in a section: {', '.join(SECTIONS)}"
        raise rd.error(name, reason, None, None, name)
    kw = {section: rd.table(section, None, doc.get(section, {})) for section in ("strut", "loads", "actuator")}
    raw_stays = doc.get(STAY_SECTION, [{}])
    if not isinstance(raw_stays, list) or not raw_stays:
        hint = f"; write [[{STAY_SECTION}]], not [{STAY_SECTION}]" if isinstance(raw_stays, dict) else ""
        raise rd.error(STAY_SECTION, f"must be one or more [[{STAY_SECTION}]] tables, got {raw_stays!r}{hint}",
                       STAY_SECTION)  # fmt: skip
    stays = tuple(
        rd.build(Sidestay, rd.table(STAY_SECTION, k, t), lambda _: STAY_SECTION, k) for k, t in enumerate(raw_stays, 1)
    )
    actuator = rd.build(ActuatorGeometry, kw["actuator"], lambda _: "actuator")
    params = rd.build(
        GearParams, {**kw["strut"], **kw["loads"], "stays": stays, "actuator": actuator},
        lambda name: "strut" if name in STRUT_NAMES else "loads",
    )  # fmt: skip
    provenance = {e.path: "file" if e.path in rd.present else "default" for e in entries(params)}
    return GearFile(params, source, provenance, _cases(rd, doc.get(CASE_SECTION, [])))


def _cases(rd: _Reader, raw) -> tuple:
    """The LoadCase of every ``[[case]]`` table; each needs a name, unique in the file."""
    if not isinstance(raw, list):
        hint = f"; write [[{CASE_SECTION}]], not [{CASE_SECTION}]" if isinstance(raw, dict) else ""
        raise rd.error(CASE_SECTION, f"must be [[{CASE_SECTION}]] tables, got {raw!r}{hint}", CASE_SECTION)
    cases, seen = [], {}
    for k, t in enumerate(raw, 1):
        kw = rd.table(CASE_SECTION, k, t)
        if "name" not in kw:
            raise rd.error(f"{CASE_SECTION}[{k}].name", "missing: every case needs a name", CASE_SECTION, k)
        if kw["name"] in seen:
            raise rd.error(f"{CASE_SECTION}[{k}].name", f"{kw['name']!r} repeats case {seen[kw['name']]}",
                           CASE_SECTION, k, "name")  # fmt: skip
        seen[kw["name"]] = k
        cases.append(rd.build(LoadCase, kw, lambda _: CASE_SECTION, k))
    return tuple(cases)


def read_gear_file(path) -> GearFile:
    """Read and validate the gear file at ``path`` (UTF-8 TOML)."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise GearFileError("file", f"cannot read the gear file: {exc}", str(path)) from None
    return gear_file_from_text(text, str(path))


def load_gear(path) -> GearParams:
    """The gear of the file at ``path``."""
    return read_gear_file(path).params


def gear_from_toml_text(text: str, source: str = "<string>") -> GearParams:
    """The gear of a gear file's text."""
    return gear_file_from_text(text, source).params


# --- writing ------------------------------------------------------------------------------------
def toml_value(v) -> str:
    """A value in TOML syntax; floats by ``repr``, which reads back to the same float."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(float(v))


def gear_to_toml(params: GearParams, header: str = "") -> str:
    """Every value of ``params`` as a gear file, each key with its unit and description."""
    lines = [f"# {h}".rstrip() for h in header.splitlines()] if header else []
    lines.append("# mlg gear file: SI units, *_deg in degrees; A global (X, Y, Z), B and E strut body (x, s, p)")
    section = stay = None
    for e in entries(params):
        if (e.section, e.stay) != (section, stay):
            section, stay = e.section, e.stay
            lines += ["", f"[[{section}]]  # stay {stay}" if stay else f"[{section}]"]
        lines.append(f"{e.key.name + ' = ' + toml_value(e.value):<48}  # [{e.key.unit}] {e.key.doc}")
    return "\n".join(lines) + "\n"


def resolved_table(gear: GearFile) -> list[dict]:
    """One row per value of the gear: dotted ``key``, ``--set`` ``name``, ``value`` (file units),
    ``unit``, ``from`` ("file" or "default") and ``description``."""
    return [
        {"key": e.path, "name": e.set_name, "value": list(e.value) if isinstance(e.value, tuple) else e.value,
         "unit": e.key.unit, "from": gear.provenance.get(e.path, "default"), "description": e.key.doc}
        for e in entries(gear.params)
    ]  # fmt: skip
