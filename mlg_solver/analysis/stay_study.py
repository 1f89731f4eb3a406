"""The dual-stay design study: retraction loads against the plane angle of one sidestay.

The varied stay's airframe hardpoint A moves on the cone of docs/model.md, 'Hardpoints and the default geometry'
(:func:`mlg_solver.gears.params.hardpoint_A_rule` with that stay's B, E and lengths): every A on
it keeps both of that stay's links straight at deployment, and the cone angle ``phi`` sets the
stay's plane. The paper's stay is phi = 65 deg; its mirror image in X (the aft stay of
``gears/dual_sidestay.toml``) is phi = 115 deg.

Per phi the study reports the actuator metrics of :func:`mlg_solver.analysis.metrics.scan` (peak
force, its kind and angle, efficiency, stroke) and the axial force of the varied stay's lock links
along the retraction [0, 89.5] deg, and over phi:

* the range of phi where the stay assembles over the whole retraction, and its boundary angles
  (bisection to 1e-6 deg of the smallest closure margin over the retraction), naming the closure
  (``stay2.sidestay``: |AB| beyond L2 + L3; ``stay2.lockstay``: |CE| beyond L4 + L5) that fails;
* the angles phi where a lock link's axial force changes sign somewhere along the retraction
  (its minimum or its maximum over the retraction crosses zero), by bisection to 1e-6 deg;
* the fold locus in (phi, F_act): the interior maxima and minima of F_act(Theta1), continued in
  phi as fold curves of the full model (:func:`mlg_solver.analysis.retraction.fold_curve_run`
  along :func:`phi_path`, the exact derivative dA/dphi of the cone), through cusps, where a
  maximum and a minimum meet and the pair of folds appears or disappears (located by the
  engine's test function). Every fold of the representative angles seeds a curve unless a curve
  already passes through it.

Lock-link axial force, sign convention (tension positive). ``F4_5`` is the force on link 4 (D->C)
exerted by link 5 (D->E) at the lockstay knee D, in the stay's local (y, z) plane. With the unit
link directions e4 = (cos theta4, sin theta4) (from D to C) and e5 = (cos theta5, sin theta5)
(from D to E):

* link 4 at D: a link in tension is pulled at D away from C, i.e. along -e4, so
  ``N4 = -F4_5 . e4``;
* link 5 at D: the force on it there is F5_4 = -F4_5, tension pulls along -e5, so
  ``N5 = F4_5 . e5``.

Near deployment the lockstay is nearly straight (e5 ~ -e4) and N4 ~ N5; they differ by the
unlock force and the link weights, which act at D and along link 4. Compression (N < 0) is the
load a lockstay carries as a strut; tension is the published finding's "lock links in tension".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mlg_solver.analysis.metrics import DEFAULT_START, Metrics, scan, start_point_unlock_force
from mlg_solver.analysis.problem import ParameterPath
from mlg_solver.analysis.retraction import compute_branch, fold_curve_run
from mlg_solver.gears.layout import layout_for
from mlg_solver.gears.params import GearParams, hardpoint_A_rule, param_vector
from mlg_solver.gears.statics import statics

PHI_TOL = math.radians(1e-6)
LINKS = (4, 5)


@dataclass(frozen=True)
class AssemblyBoundary:
    """An end of the range of phi where the stay assembles over the whole retraction."""

    phi: float  # [rad]
    side: str  # "lower" | "upper": which end of the assembling range
    closure: str  # the closure that fails just outside, e.g. "stay2.lockstay"
    theta1: float  # [rad] the strut angle where that closure is marginal (the stay straight)


@dataclass(frozen=True)
class AxialSignChange:
    """An angle phi where lock link ``link``'s axial force starts or stops changing sign along the
    retraction: its minimum (``extreme = "min"``) or maximum (``"max"``) over Theta1 crosses 0."""

    phi: float  # [rad]
    link: int  # 4 or 5
    extreme: str  # "min" | "max"
    theta1: float  # [rad] where the axial force touches zero at this phi


@dataclass(frozen=True)
class FoldLocusPoint:
    """An interior extremum (fold of the retraction branch) of F_act(Theta1) at one phi."""

    phi: float  # [rad]
    kind: str  # "maximum" | "minimum"
    theta1: float  # [rad]
    actuator_force: float  # [N]


@dataclass(frozen=True)
class LocusCusp:
    """A cusp of the fold locus: a maximum and a minimum of F_act(Theta1) meet at this phi."""

    phi: float  # [rad]
    theta1: float  # [rad]
    actuator_force: float  # [N]
    kind_before: str  # the fold kind before the cusp, in the direction the curve was traced
    kind_after: str


@dataclass(frozen=True)
class FoldLocusCurve:
    """One connected piece of the fold locus, continued in phi (points in the order traced)."""

    phi: np.ndarray  # [rad]
    theta1: np.ndarray  # [rad]
    actuator_force: np.ndarray  # [N]
    kind: tuple  # per point: "maximum" | "minimum"
    cusps: tuple  # LocusCusp
    ends: tuple  # (reason, reason): why each end stopped

    def passes_through(self, phi: float, theta1: float, kind: str, tol: float = 1e-2) -> bool:
        """Whether the curve has a point of this kind at (phi, theta1), within ``tol`` [rad] of
        Theta1 interpolated between its neighbours in phi."""
        p, t = self.phi, self.theta1
        for i in np.nonzero((p[:-1] - phi) * (p[1:] - phi) <= 0.0)[0]:
            w = 0.0 if p[i + 1] == p[i] else (phi - p[i]) / (p[i + 1] - p[i])
            j = i if w < 0.5 else i + 1
            if self.kind[j] == kind and abs(t[i] + w * (t[i + 1] - t[i]) - theta1) < tol:
                return True
        return False


@dataclass(frozen=True)
class AxialRange:
    """Axial force of one lock link over the retraction [N], tension positive."""

    link: int
    min: float
    theta1_min: float  # [rad]
    max: float
    theta1_max: float  # [rad]

    @property
    def changes_sign(self) -> bool:
        return self.min < 0.0 < self.max


@dataclass(frozen=True)
class StayPhiRow:
    """The study at one phi."""

    phi: float  # [rad]
    A: tuple  # the varied stay's airframe hardpoint [m], global
    metrics: Metrics
    axial: tuple  # AxialRange of links 4 and 5
    folds: tuple  # FoldLocusPoint at this phi

    def axial_of(self, link: int) -> AxialRange:
        return self.axial[LINKS.index(link)]


@dataclass(frozen=True)
class StayStudy:
    stay: int  # 1-based
    unlock: str
    unlock_force: float  # [N] the first stay's unlock force used (start mode: at the paper's phi)
    phi_current: float  # [rad] the cone angle of the stay's A in the given gear
    phi_range: tuple  # (lo, hi) [rad] where the stay assembles over the retraction (lo may be < 0)
    theta_range: tuple  # (start, end) [rad]
    boundaries: tuple  # AssemblyBoundary
    rows: tuple  # StayPhiRow at the representative angles (ascending phi)
    sign_changes: tuple  # AxialSignChange
    fold_locus: tuple  # FoldLocusPoint: the points of fold_curves
    n_dense: int = 0
    notes: tuple = field(default=())
    fold_curves: tuple = ()  # FoldLocusCurve, continued in phi
    cusps: tuple = ()  # LocusCusp of every curve

    def row_at(self, phi: float) -> StayPhiRow:
        return min(self.rows, key=lambda r: abs(r.phi - phi))


# --------------------------------------------------------------------------------------------
# The cone of A


def stay_A(params: GearParams, stay: int, phi: float) -> tuple:
    """A of stay ``stay`` (1-based) at cone angle ``phi`` [rad], from that stay's B, E and lengths."""
    s = params.stays[stay - 1]
    return hardpoint_A_rule(s.B, s.E, s.L2, s.L3, s.L4, s.L5, phi)


def cone_angle(params: GearParams, stay: int) -> float:
    """The cone angle [rad] of the stay's present A (its direction from B projected onto the cone's
    (e1, e2) basis; exact when A lies on the cone)."""
    centre, e1, e2 = cone_circle(params, stay)
    d = np.asarray(params.stays[stay - 1].A, float) - centre
    return math.atan2(float(d @ e2) / float(e2 @ e2), float(d @ e1) / float(e1 @ e1))


def cone_circle(params: GearParams, stay: int) -> tuple:
    """(c, e1, e2) of the circle A(phi) = c + cos(phi) e1 + sin(phi) e2 that stay_A traces:
    c the centre, e1 = A(0) - c, e2 = A(pi/2) - c."""
    a0, a90, a180 = (np.array(stay_A(params, stay, a)) for a in (0.0, math.pi / 2, math.pi))
    centre = 0.5 * (a0 + a180)
    return centre, a0 - centre, a90 - centre


def gear_at(params: GearParams, stay: int, phi: float) -> GearParams:
    return params.with_stay(stay - 1, A=stay_A(params, stay, phi))


def phi_path(params: GearParams, stay: int) -> ParameterPath:
    """The cone angle of stay ``stay``'s A as one continuation parameter ``stay<k>.phi`` [rad]:
    A(phi) = stay_A(phi) on the cone's circle (:func:`cone_circle`), so
    dA/dphi = -sin(phi) e1 + cos(phi) e2 exactly."""
    pre = layout_for(params.n_stays).stay_prefix(stay - 1)
    _centre, e1, e2 = cone_circle(params, stay)
    return ParameterPath(
        name=f"stay{stay}.phi", targets=tuple(f"{pre}A_{c}" for c in "XYZ"),
        value=lambda phi: np.array(stay_A(params, stay, phi)),
        slope=lambda phi: -math.sin(phi) * e1 + math.cos(phi) * e2,
        gear_at=lambda p, phi: gear_at(p, stay, phi), scale=1.0,
    )  # fmt: skip


def _vec_at(params: GearParams, stay: int, phis) -> list:
    """The parameter vector with the stay's A as arrays over ``phis`` (shape (n, 1))."""
    lay = layout_for(params.n_stays)
    pre = lay.stay_prefix(stay - 1)
    A = np.array([stay_A(params, stay, float(p)) for p in np.atleast_1d(phis)])
    vec = list(param_vector(params))
    for j, c in enumerate("XYZ"):
        vec[lay.param_index[f"{pre}A_{c}"]] = A[:, j : j + 1]
    return vec


# --------------------------------------------------------------------------------------------
# Closure margins


def _margins(params, stay, phis, theta):
    """Smallest closure margin over ``theta`` (h2 [m^2], < 0: cannot close) per phi, the closure
    that attains it and its angle."""
    phis = np.atleast_1d(np.asarray(phis, float))
    th = np.broadcast_to(theta, (len(phis), len(theta)))
    st = statics(th, params, vec=_vec_at(params, stay, phis))
    k = st.kins[stay - 1]
    h = np.stack([k.sidestay_h2, k.lockstay_h2])  # (2, n_phi, n_theta)
    h = np.where(np.isfinite(h), h, -np.inf)
    flat = h.transpose(1, 0, 2).reshape(len(phis), -1)
    i = np.argmin(flat, axis=1)
    which, j = np.divmod(i, len(theta))
    return flat[np.arange(len(phis)), i], which, theta[j]


def _margin_refined(params, stay, phi, theta):
    m, which, t = _margins(params, stay, [phi], theta)
    i = int(np.argmin(np.abs(theta - t[0])))
    lo, hi = theta[max(i - 1, 0)], theta[min(i + 1, len(theta) - 1)]
    fine = np.linspace(min(lo, hi), max(lo, hi), 201)
    m2, which2, t2 = _margins(params, stay, [phi], fine)
    return float(min(m[0], m2[0])), int(which2[0] if m2[0] <= m[0] else which[0]), float(t2[0] if m2[0] <= m[0] else t[0])


def _bisect(f, a, b, tol=PHI_TOL):
    """Root of the sign change of f between a and b (f(a), f(b) of opposite signs)."""
    fa = f(a)
    while abs(b - a) > tol:
        m = 0.5 * (a + b)
        fm = f(m)
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def assembly_range(params: GearParams, stay: int, theta, n_scan=721, phi_centre=None):
    """The interval of phi, containing ``phi_centre`` (default the stay's present cone angle), on
    which the stay assembles over ``theta``; its ends as :class:`AssemblyBoundary` (empty when the
    whole circle assembles)."""
    c = cone_angle(params, stay) if phi_centre is None else phi_centre
    grid = c + np.linspace(-math.pi, math.pi, n_scan)
    m, _, _ = _margins(params, stay, grid, theta)
    ok = m >= 0
    if ok.all():
        return (grid[0], grid[-1]), ()
    i0 = int(np.argmin(np.abs(grid - c)))
    if not ok[i0]:
        cand = np.nonzero(ok)[0]
        if not len(cand):
            raise ValueError(f"stay {stay} does not assemble over the retraction at any cone angle")
        i0 = int(cand[np.argmin(np.abs(cand - i0))])
    lo = i0
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = i0
    while hi < len(grid) - 1 and ok[hi + 1]:
        hi += 1
    names = ("sidestay", "lockstay")
    pre = f"stay{stay}."

    def g(p):
        return _margin_refined(params, stay, p, theta)[0]

    bounds = []
    ends = []
    for side, inside, outside in (("lower", lo, lo - 1), ("upper", hi, hi + 1)):
        if outside < 0 or outside >= len(grid):
            ends.append(grid[inside])
            continue
        phi_b = _bisect(g, grid[inside], grid[outside])
        _, which, t = _margin_refined(params, stay, phi_b + (PHI_TOL if side == "upper" else -PHI_TOL), theta)
        bounds.append(AssemblyBoundary(phi_b, side, pre + names[which], t))
        ends.append(phi_b)
    return (ends[0], ends[1]), tuple(bounds)


# --------------------------------------------------------------------------------------------
# Lock-link axial forces


def lock_axial(z, layout, stay: int):
    """(N4, N5): axial forces [N] of links 4 and 5 of stay ``stay`` at the knee D, tension positive,
    from variables ``z`` (..., n_variables) in ``layout`` (see the module docstring)."""
    pre = layout.stay_prefix(stay - 1)
    ix = layout.index
    fy, fz = z[..., ix[pre + "F4_5y"]], z[..., ix[pre + "F4_5z"]]
    t4, t5 = z[..., ix[pre + "theta4"]], z[..., ix[pre + "theta5"]]
    return -(fy * np.cos(t4) + fz * np.sin(t4)), fy * np.cos(t5) + fz * np.sin(t5)


def _axial_grid(params, stay, phis, theta, fu):
    phis = np.atleast_1d(np.asarray(phis, float))
    th = np.broadcast_to(theta, (len(phis), len(theta)))
    st = statics(th, params, fu, vec=_vec_at(params, stay, phis))
    return lock_axial(st.z, layout_for(params.n_stays), stay)


def _axial_extreme(params, stay, phi, theta, fu, link, extreme):
    """Min or max over the retraction of link ``link``'s axial force at ``phi``: grid, then a
    fine grid around the grid extremum (and its angle)."""
    sgn = 1.0 if extreme == "max" else -1.0
    n = _axial_grid(params, stay, [phi], theta, fu)[LINKS.index(link)][0]
    i = int(np.argmax(sgn * n))
    lo, hi = theta[max(i - 1, 0)], theta[min(i + 1, len(theta) - 1)]
    fine = np.linspace(min(lo, hi), max(lo, hi), 401)
    nf = _axial_grid(params, stay, [phi], fine, fu)[LINKS.index(link)][0]
    j = int(np.argmax(sgn * nf))
    return (float(nf[j]), float(fine[j])) if sgn * nf[j] >= sgn * n[i] else (float(n[i]), float(theta[i]))


def axial_ranges(params, stay, phi, theta, fu) -> tuple:
    return tuple(
        AxialRange(link, *_axial_extreme(params, stay, phi, theta, fu, link, "min"),
                   *_axial_extreme(params, stay, phi, theta, fu, link, "max"))  # fmt: skip
        for link in LINKS
    )


# --------------------------------------------------------------------------------------------
# The study


def _unlock_force(params, unlock, theta_start):
    return start_point_unlock_force(params, theta_start) if unlock == "start" else params.unlock_force


def run_stay_study(params: GearParams, stay: int = 2, phi_range=None, n_phi: int = 10, unlock: str = "fixed",
                   n_dense: int = 121, n_theta: int = 1441, theta_start: float = DEFAULT_START,
                   theta_end: float = 0.0, n_scan: int = 721) -> StayStudy:  # fmt: skip
    """The study of stay ``stay`` (1-based) over its cone angle phi (see the module docstring).

    ``phi_range`` (lo, hi) [rad] restricts the study (default: the interval of phi around the
    stay's present angle where it assembles over [theta_end, theta_start]); ``n_phi``
    representative angles (evenly inside the range) carry the full metrics, plus the sign-change
    angles; ``n_dense`` angles give the fold locus and the sign-change brackets; ``n_theta`` the
    retraction grid. ``unlock``: "fixed" (the gear's unlock forces) or "start" (the first stay's
    unlock force held at its start-point value, computed once for the given gear).
    """
    if not 1 <= stay <= params.n_stays:
        raise ValueError(f"stay must be in 1..{params.n_stays}, got {stay}")
    if unlock not in ("fixed", "start"):
        raise ValueError(f"unlock must be 'fixed' or 'start', got {unlock!r}")
    theta = np.linspace(theta_end, theta_start, n_theta)
    phi_now = cone_angle(params, stay)
    (lo, hi), bounds = assembly_range(params, stay, theta, n_scan, phi_now)
    if phi_range is not None:
        lo, hi = max(lo, phi_range[0]), min(hi, phi_range[1])
    fu = _unlock_force(params, unlock, theta_start)
    inset = 1e-3 * (hi - lo)
    dense = np.linspace(lo + inset, hi - inset, n_dense)

    # sign changes of the lock-link axial forces along the retraction
    changes = []
    N4, N5 = _axial_grid(params, stay, dense, theta, fu)
    for link, N in zip(LINKS, (N4, N5)):
        for extreme, vals in (("min", N.min(axis=1)), ("max", N.max(axis=1))):
            s = np.sign(vals)
            for i in np.nonzero(s[:-1] * s[1:] < 0)[0]:
                def g(p, link=link, extreme=extreme):
                    return _axial_extreme(params, stay, p, theta, fu, link, extreme)[0]

                p0 = _bisect(g, dense[i], dense[i + 1])
                changes.append(AxialSignChange(p0, link, extreme, _axial_extreme(params, stay, p0, theta, fu, link, extreme)[1]))
    changes.sort(key=lambda c: c.phi)

    # full rows at the representative and sign-change angles; their folds seed the fold locus
    reps = sorted(set(np.linspace(lo + inset, hi - inset, n_phi).tolist()) | {c.phi for c in changes} | {phi_now})
    rows = tuple(_row(params, stay, p, theta, fu, theta_start, theta_end) for p in reps if lo <= p <= hi)
    curves = fold_locus_curves(params, stay, fu, (lo + inset, hi - inset), [f for r in rows for f in r.folds],
                               theta_start, theta_end)  # fmt: skip
    locus = tuple(FoldLocusPoint(float(p), k, float(t), float(f))
                  for c in curves for p, t, f, k in zip(c.phi, c.theta1, c.actuator_force, c.kind))  # fmt: skip
    return StayStudy(stay, unlock, fu, phi_now, (lo, hi), (theta_start, theta_end), bounds, rows, tuple(changes),
                     locus, n_dense, fold_curves=tuple(curves), cusps=tuple(c for cv in curves for c in cv.cusps))  # fmt: skip


def fold_locus_curves(params, stay, fu, phi_range, seeds, theta_start=DEFAULT_START, theta_end=0.0) -> list:
    """The fold locus in (phi, Theta1, F_act) through the ``seeds`` (FoldLocusPoint): from each seed
    no curve passes through yet, its fold located on the full model at the seed's phi is continued
    in phi both ways to the ends of ``phi_range`` (or where it leaves the retraction range),
    through cusps."""
    path = phi_path(params, stay)
    p_fu = params.with_stay(0, unlock_force=fu)
    lo, hi = phi_range
    curves = []
    for seed in sorted(seeds, key=lambda f: (f.phi, f.theta1)):
        if any(c.passes_through(seed.phi, seed.theta1, seed.kind) for c in curves):
            continue
        folds = [f for f in compute_branch(path.gear_at(p_fu, seed.phi), theta_start, theta_end).folds
                 if f.located and f.kind == seed.kind]  # fmt: skip
        if not folds:
            continue
        start = min(folds, key=lambda f: abs(f.theta1 - seed.theta1))
        halves = [fold_curve_run(p_fu, path, seed.phi, end, seed.kind, theta_start, theta_end, start_fold=start)
                  if end != seed.phi else None for end in (lo, hi)]  # fmt: skip
        curves.append(_joined(*halves))
    return curves


def _joined(down, up) -> FoldLocusCurve:
    """One curve from its two halves traced from the same start (``down`` reversed, then ``up``
    without its repeated first point; a half is None where the start is an end of the range)."""
    def cusp(c, flip):
        before, after = (c["kind_after"], c["kind_before"]) if flip else (c["kind_before"], c["kind_after"])
        return LocusCusp(c["mu"], math.radians(c["theta1_deg"]), c["actuator_force"], before, after)

    parts = [(down, slice(None, None, -1), True), (up, slice(1 if down is not None else 0, None), False)]
    parts = [(h, sl, flip) for h, sl, flip in parts if h is not None]
    return FoldLocusCurve(
        np.concatenate([h.mu[sl] for h, sl, _ in parts]), np.concatenate([h.theta1[sl] for h, sl, _ in parts]),
        np.concatenate([h.actuator_force[sl] for h, sl, _ in parts]),
        tuple(k for h, sl, _ in parts for k in h.kind[sl]),
        tuple(cusp(c, flip) for h, _, flip in parts for c in (h.cusps[::-1] if flip else h.cusps)),
        tuple("" if h is None else h.end.get("reason", "") for h in (down, up)),
    )  # fmt: skip


def _scan_fu(params, stay, phi, fu, theta_start, theta_end):
    """``metrics.scan`` at phi with the first stay's unlock force fixed at ``fu``."""
    return scan(gear_at(params, stay, phi).with_stay(0, unlock_force=fu), theta_start, theta_end, n=2001)


def _row(params, stay, phi, theta, fu, theta_start, theta_end) -> StayPhiRow:
    g = gear_at(params, stay, phi)
    _, _, _, extrema, met = _scan_fu(params, stay, phi, fu, theta_start, theta_end)
    folds = tuple(FoldLocusPoint(phi, kind, t, f) for kind, t, f in extrema)
    return StayPhiRow(phi, g.stays[stay - 1].A, met, axial_ranges(params, stay, phi, theta, fu), folds)


# --------------------------------------------------------------------------------------------
# Output (the CLI edge converts to JSON)


def study_dict(res: StayStudy) -> dict:
    deg = math.degrees
    return {
        "stay": res.stay, "unlock": res.unlock, "unlock_force": res.unlock_force,
        "phi_current_deg": deg(res.phi_current),
        "phi_range_deg": [deg(res.phi_range[0]), deg(res.phi_range[1])],
        "theta1_range_deg": [deg(res.theta_range[0]), deg(res.theta_range[1])],
        "assembly_boundaries": [
            {"phi_deg": deg(b.phi), "side": b.side, "closure": b.closure, "theta1_deg": deg(b.theta1)}
            for b in res.boundaries
        ],
        "axial_sign_changes": [
            {"phi_deg": deg(c.phi), "link": c.link, "extreme": c.extreme, "theta1_deg": deg(c.theta1)}
            for c in res.sign_changes
        ],
        "rows": [
            {"phi_deg": deg(r.phi), "A": list(r.A), "peak_force": r.metrics.peak_force,
             "peak_kind": str(r.metrics.peak_kind), "peak_theta1_deg": deg(r.metrics.peak_theta1),
             "efficiency": r.metrics.efficiency, "stroke": r.metrics.stroke,
             "axial": [{"link": a.link, "min": a.min, "theta1_min_deg": deg(a.theta1_min), "max": a.max,
                        "theta1_max_deg": deg(a.theta1_max)} for a in r.axial],
             "folds": [{"kind": f.kind, "theta1_deg": deg(f.theta1), "actuator_force": f.actuator_force}
                       for f in r.folds]}
            for r in res.rows
        ],
        "fold_locus": [
            {"phi_deg": deg(f.phi), "kind": f.kind, "theta1_deg": deg(f.theta1), "actuator_force": f.actuator_force}
            for f in res.fold_locus
        ],
        "fold_curves": [
            {"n_points": len(c.phi), "phi_deg_range": [deg(float(c.phi.min())), deg(float(c.phi.max()))],
             "ends": list(c.ends), "kinds": sorted(set(c.kind))}
            for c in res.fold_curves
        ],
        "cusps": [
            {"phi_deg": deg(c.phi), "theta1_deg": deg(c.theta1), "actuator_force": c.actuator_force,
             "kind_before": c.kind_before, "kind_after": c.kind_after}
            for c in res.cusps
        ],
    }  # fmt: skip


def study_text(res: StayStudy) -> str:
    deg = math.degrees
    out = [
        f"stay {res.stay}: cone angle phi of A (present {deg(res.phi_current):.3f} deg), assembles over "
        f"Theta1 [{deg(res.theta_range[1]):g}, {deg(res.theta_range[0]):g}] deg for phi in "
        f"[{deg(res.phi_range[0]):.6f}, {deg(res.phi_range[1]):.6f}] deg; unlock {res.unlock} ({res.unlock_force:.1f} N)"
    ]
    for b in res.boundaries:
        out.append(f"  {b.side} boundary phi = {deg(b.phi):.6f} deg: {b.closure} cannot close beyond "
                   f"(marginal at Theta1 = {deg(b.theta1):.3f} deg)")  # fmt: skip
    for c in res.sign_changes:
        out.append(f"  link {c.link} axial force: its {c.extreme} over the retraction crosses 0 at phi = "
                   f"{deg(c.phi):.6f} deg (Theta1 = {deg(c.theta1):.3f} deg)")  # fmt: skip
    out.append(f"{'phi deg':>9} {'peak kN':>9} {'kind':>15} {'at deg':>7} {'eff %':>6} {'stroke m':>8} "
               f"{'N4 min kN':>10} {'N4 max kN':>10} {'N5 min kN':>10} {'N5 max kN':>10}")  # fmt: skip
    for r in res.rows:
        m = r.metrics
        a4, a5 = r.axial_of(4), r.axial_of(5)
        out.append(f"{deg(r.phi):9.4f} {m.peak_force / 1e3:9.2f} {str(m.peak_kind):>15} {deg(m.peak_theta1):7.2f} "
                   f"{100 * m.efficiency:6.1f} {m.stroke:8.4f} {a4.min / 1e3:10.2f} {a4.max / 1e3:10.2f} "
                   f"{a5.min / 1e3:10.2f} {a5.max / 1e3:10.2f}")  # fmt: skip
    out.append(f"fold locus: {len(res.fold_curves)} curves continued in phi, {len(res.fold_locus)} points")
    for c in res.cusps:
        out.append(f"  cusp at phi = {deg(c.phi):.6f} deg: a maximum and a minimum of F_act meet at Theta1 = "
                   f"{deg(c.theta1):.3f} deg, F_act = {c.actuator_force / 1e3:.2f} kN")  # fmt: skip
    return "\n".join(out)
