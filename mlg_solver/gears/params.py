"""Gear parameters: frozen, validated, SI units (lengths in m, masses in kg, angles in rad).

The default is the paper's gear (Knowles, Krauskopf & Lowenberg, Table 1) with the hardpoints
given below (B and E from the paper's Eq. 17, E turned onto the line OB; A by the straight-stay
rule of :func:`hardpoint_A_rule`). The primary geometry is the hardpoints A (global), B and E
(strut body coordinates (x, s, p): P = x e_X + s e_s + p e_p), not the paper's angle pairs.

Every field carries its unit and a one-line description in ``dataclasses.field(metadata=...)``;
``mlg params`` prints them. Invalid values raise :class:`ParameterError`, whose message names the
field, quotes the value and states the allowed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Iterator

import numpy as np


class ParameterError(ValueError):
    """A parameter value is invalid. ``field`` names the offending parameter."""

    def __init__(self, field_name: str, message: str):
        super().__init__(f"{field_name}: {message}")
        self.field = field_name


class AssemblyError(ParameterError):
    """The mechanism cannot be assembled at the requested strut angle.

    ``constraint`` names the failing closure (``sidestay`` or ``lockstay``) and ``ranges`` lists
    the strut-angle intervals [rad] over [0, 90 deg] on which it fails.
    """

    def __init__(self, constraint: str, message: str, ranges: tuple = ()):
        super().__init__(constraint, message)
        self.constraint = constraint
        self.ranges = ranges


def _f(default, unit: str, doc: str, kind: str = "length"):
    return field(default=default, metadata={"unit": unit, "doc": doc, "kind": kind})


# Paper Table 1 quantities that give B and E (Eq. 17), kept for users who think in them.
PAPER_L13 = 0.270  # [m] strut cg to sidestay attachment B
PAPER_OMEGA1 = math.radians(142.0)  # [rad] angle of l13 to the strut centreline (global)
PAPER_L15 = 1.12  # [m] strut cg to lockstay attachment E
PAPER_OMEGA2 = math.radians(1.77)  # [rad] angle of l15 to the strut centreline (global)
# The paper's local angles omega1 = 136 deg, omega2 = 1.90 deg are not used: with the global pair
# they do not describe one rigid geometry (docs/model.md, 'Hardpoints and the default geometry').
PAPER_OMEGA1_LOCAL = math.radians(136.0)
PAPER_OMEGA2_LOCAL = math.radians(1.90)

DEFAULT_B = (0.0, 1.6627629, -0.1662286)
DEFAULT_E = (0.0, 0.33069136, -0.03305965)
DEFAULT_A = (0.61878433, 1.35897094, 0.25376302)


def hardpoint_from_paper(L1: float, l: float, Omega: float) -> tuple[float, float, float]:
    """Body coordinates (x, s, p) of a strut attachment from the paper's (l, Omega), Eq. 17.

    ``s = L1/2 - l cos(Omega)``, ``p = -l sin(Omega)``. For E the paper prints ``-Omega2``; the
    consistent sign is ``+Omega2`` (docs/model.md, 'Hardpoints and the default geometry').
    """
    return (0.0, L1 / 2 - l * math.cos(Omega), -l * math.sin(Omega))


def turn_onto_line(point: tuple, through: tuple) -> tuple[float, float, float]:
    """Rotate a body point about O onto the line O-``through``, keeping its distance to O."""
    p = np.asarray(point, float)
    d = np.asarray(through, float)
    return tuple(float(v) for v in np.linalg.norm(p) * d / np.linalg.norm(d))


def hardpoint_A_rule(B_body, E_body, L2, L3, L4, L5, phi=math.radians(65.0)):
    """The rule that produced the default A (global, at Theta1 = 90 deg; docs/model.md, 'Hardpoints
    and the default geometry').

    Both stays straight when deployed: |AB| = L2 + L3 and |CE| = L4 + L5 with C on AB, which leaves
    a cone of directions for AB around w = (B - E)/|B - E|; ``phi`` picks one on the cone.
    """
    es = np.array([0.0, 0.0, 1.0])
    ep = np.array([0.0, -1.0, 0.0])
    ex = np.array([1.0, 0.0, 0.0])
    B = B_body[0] * ex + B_body[1] * es + B_body[2] * ep
    E = E_body[0] * ex + E_body[1] * es + E_body[2] * ep
    be = np.linalg.norm(B - E)
    w = (B - E) / be
    cosang = ((L4 + L5) ** 2 - be**2 - L3**2) / (2 * L3 * be)
    if not -1.0 <= cosang <= 1.0:
        raise AssemblyError("lockstay", "no straight-stay deployed configuration exists for these lengths")
    e1 = ex - (ex @ w) * w
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(w, e1)
    sinang = math.sqrt(1 - cosang**2)
    u = cosang * w + sinang * (math.cos(phi) * e1 + math.sin(phi) * e2)
    return tuple(float(v) for v in B + (L2 + L3) * u)


@dataclass(frozen=True)
class ActuatorGeometry:
    """Retraction actuator placement (paper Sec. 3.1, Fig. 7), in the strut rotation plane.

    Strut attachment P = b e_s (on the centreline, lever from the pivot O); airframe attachment
    Q = (0, c, -a) with c = (a + b) tan(psi_d).
    """

    a: float = _f(0.290, "m", "vertical distance from the pivot O up to the airframe attachment Q")
    b: float = _f(0.290, "m", "moment arm: distance from O along the strut to the attachment P")
    psi_d: float = _f(math.radians(6.0), "rad", "deployed angle between actuator and strut, in (0, 90) deg", "angle")

    def __post_init__(self):
        for name in ("a", "b", "psi_d"):
            _finite(name, getattr(self, name))
        if not self.a > 0:
            raise ParameterError("a", f"must be > 0 m, got {self.a!r}")
        if not self.b > 0:
            raise ParameterError("b", f"must be > 0 m, got {self.b!r}")
        if not 0 < self.psi_d < math.pi / 2:
            raise ParameterError(
                "psi_d", f"must be in (0, 90) deg, got {math.degrees(self.psi_d):.6g} deg"
            )

    @property
    def c(self) -> float:
        """Horizontal offset of Q from O [m]: (a + b) tan(psi_d)."""
        return (self.a + self.b) * math.tan(self.psi_d)


def finite_number(name, value) -> float:
    """``float(value)``, or a ParameterError naming ``name`` if it is not a finite number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(name, f"must be finite, got {value!r}")
    return v


_finite = finite_number


def _validate_fields(obj, cls):
    for f in fields(cls):
        v = getattr(obj, f.name)
        kind = f.metadata.get("kind")
        if kind == "point":
            if len(v) != 3:
                raise ParameterError(f.name, f"needs 3 coordinates, got {v!r}")
            for i, x in enumerate(v):
                _finite(f"{f.name}[{i}]", x)
            object.__setattr__(obj, f.name, tuple(float(x) for x in v))
        elif kind in ("length", "mass", "force", "drag", "angle"):
            _finite(f.name, v)
        if kind == "length" and not v > 0:
            raise ParameterError(f.name, f"must be > 0 m, got {v!r}")
        if kind == "mass" and not v >= 0:
            raise ParameterError(f.name, f"must be >= 0 kg, got {v!r}")
        if kind == "inertia" and not (math.isfinite(v) and v >= 0):
            raise ParameterError(f.name, f"must be a finite number >= 0 kg m^2 (0: slender rod), got {v!r}")


@dataclass(frozen=True)
class Sidestay:
    """One sidestay assembly: the sidestay (links 2 A-C and 3 C-B) and its lockstay (links 4 D-C
    and 5 D-E), in its own plane through A, B and E. SI units. The moments of inertia I2 .. I5
    (about a link's centre, across it; 0: the slender rod's m L^2 / 12) enter only the dynamic
    cross-check: the quasi-static equations do not depend on them."""

    A: tuple = _f(DEFAULT_A, "m", "sidestay airframe hardpoint A, global (X, Y, Z)", "point")
    B: tuple = _f(DEFAULT_B, "m", "sidestay strut hardpoint B, strut body (x, s, p)", "point")
    E: tuple = _f(DEFAULT_E, "m", "lockstay strut hardpoint E, strut body (x, s, p)", "point")
    L2: float = _f(0.777, "m", "upper sidestay length, link 2 (A to C)")
    L3: float = _f(1.17, "m", "lower sidestay length, link 3 (C to B)")
    L4: float = _f(0.419, "m", "upper lockstay length, link 4 (D to C)")
    L5: float = _f(0.628, "m", "lower lockstay length, link 5 (D to E)")
    m2: float = _f(200.0, "kg", "upper sidestay mass", "mass")
    m3: float = _f(110.0, "kg", "lower sidestay mass", "mass")
    m4: float = _f(7.0, "kg", "upper lockstay mass", "mass")
    m5: float = _f(7.0, "kg", "lower lockstay mass", "mass")
    I2: float = _f(0.0, "kg m^2", "upper sidestay moment of inertia about its centre (0: slender rod)", "inertia")
    I3: float = _f(0.0, "kg m^2", "lower sidestay moment of inertia about its centre (0: slender rod)", "inertia")
    I4: float = _f(0.0, "kg m^2", "upper lockstay moment of inertia about its centre (0: slender rod)", "inertia")
    I5: float = _f(0.0, "kg m^2", "lower lockstay moment of inertia about its centre (0: slender rod)", "inertia")
    unlock_force: float = _f(0.0, "N", "unlock actuator force on link 4 at D, along unit(Y x n)", "force")
    other_lock_knee: bool = field(
        default=False,
        metadata={"unit": "-", "doc": "lockstay knee D on the side of line CE away from B", "kind": "flag"},
    )

    def __post_init__(self):
        _validate_fields(self, Sidestay)
        if np.linalg.norm(np.subtract(self.B, self.E)) < 1e-9:
            raise ParameterError("E", "coincides with B: the sidestay plane is undefined")

    @property
    def mass(self) -> float:
        return self.m2 + self.m3 + self.m4 + self.m5


STAY_FIELDS = tuple(f.name for f in fields(Sidestay))


@dataclass(frozen=True)
class GearParams:
    """A main landing gear: the strut, one or more sidestay assemblies, the actuator and the loads
    (SI units, angles in rad). The default is the paper's one-stay gear.

    Frames: O at the strut pivot, X the strut rotation axis, Y the retraction direction, Z down
    along gravity. Theta1 = 90 deg deployed, 0 retracted. The first stay's fields read as
    ``params.L2``, ``params.A``, ... (the one-stay names); ``params.stays[k]`` is stay k + 1.
    """

    L1: float = _f(2.90, "m", "shock strut length (pivot O to wheel axle)")
    m1: float = _f(2300.0, "kg", "shock strut mass (cg at L1/2)", "mass")
    m_wheel: float = _f(400.0, "kg", "wheel assembly mass (at the strut end, L1)", "mass")
    I1: float = _f(0.0, "kg m^2", "shock strut moment of inertia about its centre (0: slender rod)", "inertia")
    stays: tuple = field(default=(Sidestay(),), metadata={"kind": "stays"})
    actuator: ActuatorGeometry = field(default_factory=ActuatorGeometry, metadata={"kind": "actuator"})
    moment: float = _f(0.0, "N m", "pure moment M on the strut about X; M > 0 aids retraction", "force")
    flow_speed: float = _f(0.0, "m/s", "U_inf: air speed in the (Y, Z) plane", "drag")
    flow_angle: float = _f(0.0, "rad", "alpha: flow direction from the global Y axis, towards Z", "angle")
    air_density: float = _f(1.225, "kg/m^3", "rho", "drag")
    strut_diameter: float = _f(0.5, "m", "d: main fitting diameter (drag area L1 d)", "drag")
    wheel_radius: float = _f(0.4, "m", "r: wheel radius (drag area pi r^2)", "drag")
    cd_strut: float = _f(0.600, "1", "C_Dss: strut drag coefficient", "drag")
    cd_wheel: float = _f(1.17, "1", "C_Dw: wheel drag coefficient", "drag")
    gravity: float = _f(9.81, "m/s^2", "g, along +Z", "drag")

    def __post_init__(self):
        _validate_fields(self, GearParams)
        stays = tuple(self.stays)
        if not stays or not all(isinstance(s, Sidestay) for s in stays):
            raise ParameterError("stays", f"must be one or more Sidestay, got {self.stays!r}")
        object.__setattr__(self, "stays", stays)
        for name in ("flow_speed", "air_density", "strut_diameter", "wheel_radius", "cd_strut", "cd_wheel"):
            if not getattr(self, name) >= 0:
                raise ParameterError(name, f"must be >= 0, got {getattr(self, name)!r}")
        if not self.gravity > 0:
            raise ParameterError("gravity", f"must be > 0 m/s^2, got {self.gravity!r}")
        if not isinstance(self.actuator, ActuatorGeometry):
            raise ParameterError("actuator", f"must be an ActuatorGeometry, got {self.actuator!r}")

    # --- the first stay under its one-stay names ------------------------------------------------
    def __getattr__(self, name):
        if name in STAY_FIELDS:
            return getattr(self.stays[0], name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def n_stays(self) -> int:
        return len(self.stays)

    # --- conveniences -------------------------------------------------------------------------
    def with_actuator(self, **kw) -> "GearParams":
        return replace(self, actuator=replace(self.actuator, **kw))

    def with_stay(self, k: int, **kw) -> "GearParams":
        """The gear with stay k (0-based) changed."""
        stays = list(self.stays)
        stays[k] = replace(stays[k], **kw)
        return replace(self, stays=tuple(stays))

    def replace(self, **kw) -> "GearParams":
        """Change fields; actuator names (a, b, psi_d) and first-stay names (L2, A, ...) included."""
        act = {k: kw.pop(k) for k in ("a", "b", "psi_d") if k in kw}
        stay = {k: kw.pop(k) for k in STAY_FIELDS if k in kw}
        out = replace(self, **kw)
        if stay:
            out = out.with_stay(0, **stay)
        return out.with_actuator(**act) if act else out

    @property
    def total_mass(self) -> float:
        return self.m1 + self.m_wheel + sum(s.mass for s in self.stays)

    @property
    def force_scale(self) -> float:
        """Weight of the whole gear [N], used to scale force residuals."""
        return self.gravity * max(self.total_mass, 1.0)

    @property
    def gravity_moment_peak(self) -> float:
        """Peak gravity moment of strut and wheel about X [N m]: (m1/2 + m_wheel) g L1."""
        return (self.m1 / 2 + self.m_wheel) * self.gravity * self.L1


# Numeric parameter vector used by the equations (complex-step friendly). Order is fixed.
PARAM_NAMES = (
    "L1", "L2", "L3", "L4", "L5",
    "m1", "m2", "m3", "m4", "m5", "m_wheel",
    "A_X", "A_Y", "A_Z", "B_x", "B_s", "B_p", "E_x", "E_s", "E_p",
    "a", "b", "psi_d", "moment",
    "flow_speed", "flow_angle", "air_density", "strut_diameter", "wheel_radius",
    "cd_strut", "cd_wheel", "gravity",
)  # fmt: skip
PARAM_INDEX = {n: i for i, n in enumerate(PARAM_NAMES)}


STAY_PARAM_NAMES = (
    "L2", "L3", "L4", "L5", "m2", "m3", "m4", "m5",
    "A_X", "A_Y", "A_Z", "B_x", "B_s", "B_p", "E_x", "E_s", "E_p",
)  # fmt: skip


def _stay_values(s: Sidestay) -> dict:
    return {"L2": s.L2, "L3": s.L3, "L4": s.L4, "L5": s.L5, "m2": s.m2, "m3": s.m3, "m4": s.m4, "m5": s.m5,
            "A_X": s.A[0], "A_Y": s.A[1], "A_Z": s.A[2], "B_x": s.B[0], "B_s": s.B[1], "B_p": s.B[2],
            "E_x": s.E[0], "E_s": s.E[1], "E_p": s.E[2]}  # fmt: skip


def param_vector(p: GearParams) -> np.ndarray:
    """Every numeric parameter, in the order of ``GearLayout(p.n_stays).param_names``: the one-stay
    PARAM_NAMES (the first stay's values), then each further stay's STAY_PARAM_NAMES."""
    act = p.actuator
    common = {"L1": p.L1, "m1": p.m1, "m_wheel": p.m_wheel, "a": act.a, "b": act.b, "psi_d": act.psi_d,
              "moment": p.moment, "flow_speed": p.flow_speed, "flow_angle": p.flow_angle,
              "air_density": p.air_density, "strut_diameter": p.strut_diameter, "wheel_radius": p.wheel_radius,
              "cd_strut": p.cd_strut, "cd_wheel": p.cd_wheel, "gravity": p.gravity}  # fmt: skip
    first = {**common, **_stay_values(p.stays[0])}
    values = [first[n] for n in PARAM_NAMES]
    for s in p.stays[1:]:
        sv = _stay_values(s)
        values += [sv[n] for n in STAY_PARAM_NAMES]
    return np.array(values, dtype=float)


def stay_vector(vec, k: int):
    """The one-stay parameter vector (PARAM_NAMES order) of stay k (0-based) of a full vector:
    the common parameters with stay k's in place of the first stay's."""
    if k == 0:
        return vec[: len(PARAM_NAMES)]
    start = len(PARAM_NAMES) + (k - 1) * len(STAY_PARAM_NAMES)
    if all(np.ndim(v) == 0 for v in vec[: start + len(STAY_PARAM_NAMES)]):
        out = np.array(vec[: len(PARAM_NAMES)])
    else:  # some entries are arrays (statics over many parameter values at once): a list
        out = list(vec[: len(PARAM_NAMES)])
    for j, name in enumerate(STAY_PARAM_NAMES):
        out[PARAM_INDEX[name]] = vec[start + j]
    return out


def params_from_vector(base: GearParams, vec) -> GearParams:
    """Inverse of :func:`param_vector` (validated); flags and unlock forces are taken from ``base``."""
    v = [float(x) for x in vec]
    d = dict(zip(PARAM_NAMES, v))
    stays = []
    for k, s in enumerate(base.stays):
        sv = dict(zip(PARAM_NAMES, [float(x) for x in stay_vector(np.asarray(v), k)]))
        stays.append(replace(
            s, L2=sv["L2"], L3=sv["L3"], L4=sv["L4"], L5=sv["L5"], m2=sv["m2"], m3=sv["m3"], m4=sv["m4"],
            m5=sv["m5"], A=(sv["A_X"], sv["A_Y"], sv["A_Z"]), B=(sv["B_x"], sv["B_s"], sv["B_p"]),
            E=(sv["E_x"], sv["E_s"], sv["E_p"])))  # fmt: skip
    return replace(
        base, L1=d["L1"], m1=d["m1"], m_wheel=d["m_wheel"], stays=tuple(stays),
        actuator=ActuatorGeometry(d["a"], d["b"], d["psi_d"]), moment=d["moment"],
        flow_speed=d["flow_speed"], flow_angle=d["flow_angle"], air_density=d["air_density"],
        strut_diameter=d["strut_diameter"], wheel_radius=d["wheel_radius"],
        cd_strut=d["cd_strut"], cd_wheel=d["cd_wheel"], gravity=d["gravity"],
    )  # fmt: skip


def _describe_fields(obj, cls, prefix=""):
    for f in fields(cls):
        kind = f.metadata.get("kind")
        val = getattr(obj, f.name)
        if kind == "point":
            yield prefix + f.name, "m", ",".join(f"{x:.8g}" for x in val), f.metadata["doc"]
        elif kind == "angle":
            yield prefix + f.name + "_deg", "deg", f"{math.degrees(val):.6g}", f.metadata["doc"]
        elif kind == "flag":
            yield prefix + f.name, "-", str(val).lower(), f.metadata["doc"]
        elif kind not in ("stays", "actuator"):
            yield prefix + f.name, f.metadata["unit"], f"{val:.6g}", f.metadata["doc"]


def describe_parameters(p: GearParams | None = None) -> Iterator[tuple[str, str, str, str]]:
    """(name as accepted by ``--set``, unit, value, description) for every user parameter of ``p``
    (default: the paper's gear). Stay k >= 2's names carry the prefix ``stayk.``; a bare stay name
    means the first stay."""
    p = p or GearParams()
    yield from _describe_fields(p, GearParams)
    yield from _describe_fields(p.actuator, ActuatorGeometry)
    for k, s in enumerate(p.stays):
        yield from _describe_fields(s, Sidestay, "" if k == 0 else f"stay{k + 1}.")
    yield "l13", "m", f"{PAPER_L13:.6g}", "paper Eq. 17: sets B from (l13, Omega1)"
    yield "Omega1_deg", "deg", f"{math.degrees(PAPER_OMEGA1):.6g}", "paper Eq. 17: sets B from (l13, Omega1)"
    yield "l15", "m", f"{PAPER_L15:.6g}", "paper Eq. 17: sets E from (l15, Omega2), turned onto OB"
    yield "Omega2_deg", "deg", f"{math.degrees(PAPER_OMEGA2):.6g}", "paper Eq. 17: sets E from (l15, Omega2), turned onto OB"


def split_stay_name(name: str, n_stays: int) -> tuple[int | None, str]:
    """('stay2.L3') -> (1, 'L3'); a bare stay name -> (0, name); a strut, actuator or load name ->
    (None, name). Raises ParameterError for a stay number outside 1..n_stays."""
    if name.startswith("stay") and "." in name:
        head, bare = name.split(".", 1)
        try:
            k = int(head[4:]) - 1
        except ValueError:
            raise ParameterError(name, "a stay name is stayN.NAME with N = 1, 2, ...") from None
        if not 0 <= k < n_stays:
            raise ParameterError(name, f"stay {k + 1} does not exist: this gear has stays 1..{n_stays}")
        return k, bare
    if name in STAY_FIELDS or name in ("l13", "Omega1_deg", "l15", "Omega2_deg"):
        return 0, name
    return None, name


def _point(name, raw):
    vals = tuple(float(x) for x in (raw.split(",") if isinstance(raw, str) else raw))
    if len(vals) != 3:
        raise ParameterError(name, f"needs 3 comma-separated coordinates, got {raw!r}")
    return vals


def apply_overrides(base: GearParams, overrides: dict[str, str | float]) -> GearParams:
    """Apply ``--set NAME=VALUE`` style overrides (SI; ``*_deg`` names in degrees).

    Points take ``X,Y,Z`` strings or 3-sequences. ``stayN.NAME`` changes stay N; a bare stay name
    (``L3``, ``A``, ``unlock_force``, ...) the first stay. Unknown names raise :class:`ParameterError`.
    """
    kw: dict = {}
    act: dict = {}
    stay_kw: dict = {}
    paper: dict = {}
    names = {f.name: f for f in fields(GearParams)}
    for name, raw in overrides.items():
        k, bare = split_stay_name(name, base.n_stays)
        try:
            if k is not None and bare in ("A", "B", "E"):
                stay_kw.setdefault(k, {})[bare] = _point(name, raw)
                continue
            if bare == "other_lock_knee" and k is not None:
                stay_kw.setdefault(k, {})[bare] = str(raw).lower() in ("1", "true", "yes", "on")
                continue
            value = _finite(name, float(raw))
        except (TypeError, ValueError) as exc:
            if isinstance(exc, ParameterError):
                raise
            raise ParameterError(name, f"not a number: {raw!r}") from None
        if k is not None and bare in ("l13", "Omega1_deg", "l15", "Omega2_deg"):
            paper.setdefault(k, {})[bare] = value
        elif k is not None and bare in STAY_FIELDS:
            stay_kw.setdefault(k, {})[bare] = value
        elif k is None and bare in ("a", "b"):
            act[bare] = value
        elif k is None and bare in ("psi_d_deg", "psi_d"):
            act["psi_d"] = math.radians(value) if bare.endswith("_deg") else value
        elif k is None and bare == "flow_angle_deg":
            kw["flow_angle"] = math.radians(value)
        elif k is None and bare in names and names[bare].metadata.get("kind") not in ("stays", "actuator"):
            kw[bare] = value
        else:
            known = ", ".join(n for n, *_ in describe_parameters(base))
            raise ParameterError(name, f"unknown parameter; known: {known}")
    out = replace(base, **kw)
    if act:
        out = replace(out, actuator=replace(out.actuator, **act))
    for k, skw in stay_kw.items():
        out = out.with_stay(k, **skw)
    for k, pk in paper.items():
        if "l13" in pk or "Omega1_deg" in pk:
            om = math.radians(pk.get("Omega1_deg", math.degrees(PAPER_OMEGA1)))
            out = out.with_stay(k, B=hardpoint_from_paper(out.L1, pk.get("l13", PAPER_L13), om))
        if "l15" in pk or "Omega2_deg" in pk:
            om = math.radians(pk.get("Omega2_deg", math.degrees(PAPER_OMEGA2)))
            E = turn_onto_line(hardpoint_from_paper(out.L1, pk.get("l15", PAPER_L15), om), out.stays[k].B)
            out = out.with_stay(k, E=E)
    return out
