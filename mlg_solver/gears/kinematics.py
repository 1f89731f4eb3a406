"""Geometry of the gear: the moving sidestay frame, closed-form kinematics, assembly checks.

Everything here broadcasts over leading array dimensions (many strut angles at once) and is
complex-step safe (no ``abs``, ``atan2`` or norms on the derivative path), so exact derivatives
with respect to Theta1 or any parameter can be taken by the complex step. Vectors are arrays of
shape ``(..., 3)``; the local frame ``T`` has shape ``(..., 3, 3)`` with rows the local x (= the
sidestay-plane normal n), y and z axes in global coordinates, so ``x_loc = T @ X_glob``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from mlg_solver.gears.equations import numpy_ops, stay_frame
from mlg_solver.gears.params import PARAM_INDEX, AssemblyError, GearParams, param_vector, stay_vector

_NP = numpy_ops()


class P:
    """Attribute view of a numeric parameter vector (entries may be complex or arrays)."""

    __slots__ = tuple(PARAM_INDEX) + ("other_lock_knee",)

    def __init__(self, vec, other_lock_knee: bool = False):
        for name, i in PARAM_INDEX.items():
            setattr(self, name, vec[i])
        self.other_lock_knee = other_lock_knee

    @classmethod
    def of(cls, params: GearParams, stay: int = 0) -> "P":
        """The one-stay view of stay ``stay`` (0-based): common parameters and that stay's."""
        return cls(stay_vector(param_vector(params), stay), params.stays[stay].other_lock_knee)


def stay_views(params: GearParams) -> list:
    """:class:`P` of every stay of the gear."""
    return [P.of(params, k) for k in range(params.n_stays)]


def check_gear_assembly(theta, params: GearParams, kins=None):
    """Raise :class:`AssemblyError` if some stay cannot assemble at ``theta`` (scalar); with more
    than one stay the message and the constraint name say which (``stay2.lockstay``)."""
    for k, p in enumerate(stay_views(params)):
        try:
            check_assembly(theta, p, None if kins is None else kins[k])
        except AssemblyError as exc:
            if params.n_stays == 1:
                raise
            raise AssemblyError(f"stay{k + 1}.{exc.constraint}", f"stay {k + 1}: {exc.args[0].split(': ', 1)[1]}",
                                exc.ranges) from None  # fmt: skip

    @property
    def A(self):
        return _stack3(self.A_X, self.A_Y, self.A_Z)

    @property
    def c(self):
        return (self.a + self.b) * np.tan(self.psi_d)


def _stack3(x, y, z):
    x, y, z = np.broadcast_arrays(*(np.asarray(v) for v in (x, y, z)))
    return np.stack([x, y, z], axis=-1)


def dot(u, v):
    return (u * v).sum(axis=-1)


@dataclass
class Frame:
    """The sidestay plane and its local frame at one or many strut angles."""

    theta: np.ndarray
    es: np.ndarray
    ep: np.ndarray
    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    n: np.ndarray
    T: np.ndarray  # (..., 3, 3), rows n, ey, ez
    frame_margin: np.ndarray  # |n x Y|: the paper's frame is singular where it vanishes


def frame(theta, p: P) -> Frame:
    """The stay's plane and local frame at strut angle(s) ``theta`` [rad], from the same source as
    the equations (:func:`mlg_solver.gears.equations.stay_frame`); complex-step safe."""
    theta = np.asarray(theta)
    c, s = np.cos(theta), np.sin(theta)
    st = SimpleNamespace(c1=c, s1=s)
    fr = stay_frame(_NP, st, lambda name: getattr(p, name))
    shape = np.broadcast_shapes(theta.shape, *(np.shape(x) for x in (*fr.n, *fr.B, *fr.E, *fr.A)))

    def vec(v):
        return np.stack(np.broadcast_arrays(*(np.asarray(x) for x in v), np.zeros(shape))[:3], axis=-1)

    T = np.stack([vec(fr.n), vec(fr.ey), vec(fr.ez)], axis=-2)
    return Frame(theta, vec((0.0 * c, c, s)), vec((0.0 * c, -s, c)), vec(fr.A), vec(fr.B), vec(fr.E),
                 T[..., 0, :], T, np.broadcast_to(fr.margin, shape))  # fmt: skip


def to_local(T, X):
    return np.einsum("...ij,...j->...i", T, X)


def to_global(T, x):
    return np.einsum("...ji,...j->...i", T, x)


def _cross2(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _real(x):
    return np.real(x) if np.iscomplexobj(x) else x


def _circle_intersection(P1, P2, r1, r2, side_ref, same_side: bool, rel_tol=1e-9):
    """Point at distance r1 from P1 and r2 from P2 (2D, local (y, z)).

    Of the two intersections, take the one on the same side of line P1-P2 as ``side_ref`` (or the
    opposite side). Returns (point, h2) where h2 < 0 flags an impossible closure.
    """
    d_vec = P2 - P1
    d2 = dot(d_vec, d_vec)
    d = np.sqrt(d2)
    a = (r1**2 - r2**2 + d2) / (2 * d)
    h2 = r1**2 - a**2
    # straight stays at the deployed dead point give h2 = 0 up to rounding: clamp that
    h2c = np.where(_real(h2) < 0, np.where(_real(h2) > -rel_tol * _real(r1) ** 2, 0 * h2, h2), h2)
    h = np.sqrt(h2c + 0j) if np.iscomplexobj(h2c) else np.sqrt(np.maximum(h2c, 0.0))
    u = d_vec / d[..., None]
    perp = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    side = np.sign(_cross2(_real(d_vec), _real(side_ref - P1)))
    side = np.where(side == 0, 1.0, side)
    if not same_side:
        side = -side
    pt = P1 + a[..., None] * u + (side * h)[..., None] * perp
    return pt, _real(h2)


@dataclass
class Kinematics:
    """Closed-form configuration at given strut angles (paper Fig. 3).

    Joints and cgs in global coordinates [m], shape (..., 3); link angles [rad] in the local
    (y, z) plane (theta2: A->C, theta3: C->B, theta4: D->C, theta5: D->E), not unwrapped.
    """

    frame: Frame
    joints: dict  # O, A, B, C, D, E
    cg: dict  # 1..5 (1: strut cg), 'wheel'
    angles: dict  # 2..5
    sidestay_h2: np.ndarray  # > 0 where the sidestay closes; 0 straight; < 0 impossible
    lockstay_h2: np.ndarray
    sidestay_reach: np.ndarray  # |AB| [m]
    lockstay_reach: np.ndarray  # |CE| [m]

    @property
    def assembles(self):
        return (self.sidestay_h2 >= 0) & (self.lockstay_h2 >= 0)


def kinematics(theta, p: P) -> Kinematics:
    """Closed-form kinematics: circle intersections in the sidestay plane.

    C folds to the side of line AB that faces O; D to the side of line CE that faces B (or away
    from B with ``other_lock_knee``). Where the mechanism cannot close, ``assembles`` is False and
    the affected positions are the clamped (straight-stay) ones.
    """
    fr = frame(theta, p)
    T = fr.T
    xA = dot(fr.n, fr.A)  # plane offset along n (0 when O lies in the plane)
    A2 = to_local(T, fr.A)[..., 1:]
    B2 = to_local(T, fr.B)[..., 1:]
    E2 = to_local(T, fr.E)[..., 1:]
    O2 = np.zeros_like(A2)
    C2, h2_side = _circle_intersection(A2, B2, p.L2, p.L3, O2, True)
    D2, h2_lock = _circle_intersection(C2, E2, p.L4, p.L5, B2, not p.other_lock_knee)

    def glob(q2):
        return to_global(T, np.concatenate([xA[..., None] + 0 * q2[..., :1], q2], axis=-1))

    def ang(frm, to):
        v = to - frm
        if not np.iscomplexobj(v):
            return np.arctan2(v[..., 1], v[..., 0])
        # complex step: arctan2 of the real parts, first-order derivative in the imaginary part
        re, im = v.real, v.imag
        d = (re[..., 0] * im[..., 1] - re[..., 1] * im[..., 0]) / (re[..., 0] ** 2 + re[..., 1] ** 2)
        return np.arctan2(re[..., 1], re[..., 0]) + 1j * d

    C, D = glob(C2), glob(D2)
    joints = {"O": np.zeros_like(fr.B), "A": fr.A + 0 * fr.B, "B": fr.B, "C": C, "D": D, "E": fr.E}
    cg = {
        1: 0.5 * p.L1 * fr.es,
        2: glob(0.5 * (A2 + C2)),
        3: glob(0.5 * (C2 + B2)),
        4: glob(0.5 * (D2 + C2)),
        5: glob(0.5 * (D2 + E2)),
        "wheel": p.L1 * fr.es,
    }
    angles = {2: ang(A2, C2), 3: ang(C2, B2), 4: ang(D2, C2), 5: ang(D2, E2)}
    return Kinematics(
        fr, joints, cg, angles, h2_side, h2_lock,
        _real(np.sqrt(dot(B2 - A2, B2 - A2))), _real(np.sqrt(dot(E2 - C2, E2 - C2))),
    )  # fmt: skip


def assembly_report(p: P, n_grid: int = 1801):
    """Strut-angle intervals in [0, 90] deg where each closure fails: {'sidestay': [(lo, hi)], ...}."""
    theta = np.linspace(0.0, math.pi / 2, n_grid)
    k = kinematics(theta, p)
    out = {}
    for name, h2 in (("sidestay", k.sidestay_h2), ("lockstay", k.lockstay_h2)):
        bad = h2 < 0
        out[name] = _intervals(theta, bad)
    return out


def _intervals(x, mask):
    res = []
    i = 0
    n = len(x)
    while i < n:
        if mask[i]:
            j = i
            while j + 1 < n and mask[j + 1]:
                j += 1
            res.append((float(x[i]), float(x[j])))
            i = j + 1
        else:
            i += 1
    return res


def check_assembly(theta, p: P, k: Kinematics | None = None):
    """Raise :class:`AssemblyError` if the gear cannot assemble at ``theta`` (scalar)."""
    k = k if k is not None else kinematics(theta, p)
    if bool(np.all(k.assembles)):
        return k
    report = assembly_report(p)
    deg = math.degrees
    for name, h2, reach, lo, hi in (
        ("sidestay", k.sidestay_h2, k.sidestay_reach, p.L2, p.L3),
        ("lockstay", k.lockstay_h2, k.lockstay_reach, p.L4, p.L5),
    ):
        if np.all(h2 >= 0):
            continue
        r = float(np.max(reach))
        ends = "|AB|" if name == "sidestay" else "|CE|"
        links = "L2 + L3" if name == "sidestay" else "L4 + L5"
        if r > lo + hi:
            why = f"{ends} = {r:.6g} m > {links} = {lo + hi:.6g} m (cannot reach)"
        else:
            why = f"{ends} = {r:.6g} m < |{links.replace(' + ', ' - ')}| = {abs(lo - hi):.6g} m (cannot fold that short)"
        ranges = report[name]
        rng = ", ".join(f"[{deg(a):.2f}, {deg(b):.2f}]" for a, b in ranges) or "none on [0, 90]"
        raise AssemblyError(
            name,
            f"the {name} cannot close at Theta1 = {deg(float(np.max(k.frame.theta))):.4g} deg: {why}; "
            f"it fails for Theta1 in {rng} deg (allowed: the rest of [0, 90] deg)",
            tuple(ranges),
        )
    return k


def actuator_length(theta, a, b, psi_d):
    """|PQ| [m] with P = b e_s and Q = (0, c, -a); equals the closed form of docs/model.md, 'Actuator'."""
    c = (a + b) * np.tan(psi_d)
    return np.sqrt(a**2 + b**2 + c**2 - 2 * b * c * np.cos(theta) + 2 * a * b * np.sin(theta))


def actuator_lever(theta, a, b, psi_d):
    """dL_act/dTheta1 = b sin(psi) [m]: the actuator's moment arm about O (paper Eq. 26)."""
    c = (a + b) * np.tan(psi_d)
    return b * (c * np.sin(theta) + a * np.cos(theta)) / actuator_length(theta, a, b, psi_d)
