"""The gear as a spatial rigid multibody system in Exudyn, built from its description.

Bodies (each 6 degrees of freedom): the strut with the wheel (mass m1 + m_wheel; a slender rod of
mass m1 and length L1 about its centre L1/2 plus a point mass m_wheel at L1) and, per stay, links
2 (A-C), 3 (C-B), 4 (D-C), 5 (D-E), each with the description's moment of inertia about its
centre across it (``I1`` .. ``I5``, [kg m^2]) or, where that is 0, a slender rod's m L^2 / 12
(0 about its own axis). Joints:

=====================  ==========================  =========================================
joint                  Exudyn object               constraints
=====================  ==========================  =========================================
O  ground - strut      revolute about X            5
A  ground - link 2     spherical                   3 per stay
C  link 2 - link 3     revolute about n            5 per stay
C  link 3 - link 4     revolute about n            5 per stay
D  link 4 - link 5     revolute about n            5 per stay
B  link 3 - strut      spherical                   3 per stay
E  link 5 - strut      spherical                   3 per stay
actuator  Q - P        ObjectConnectorDistance     1
=====================  ==========================  =========================================

With s stays: 6 (1 + 4 s) coordinates, 5 + 24 s joint constraints: exactly one degree of freedom,
and none once the actuator length is prescribed. The three knee hinges (axes along the stay's
plane normal n) make links 2-5 one assembly that is rigid out of its plane and free in it; the
spherical joints A, B, E hold it as the model's force system does (in-plane forces at A, B, E,
out-of-plane forces from the rigid-assembly balance, no joint moments on the strut or airframe),
so the constraints are independent wherever neither stay is straight (Exudyn's numerical count,
:func:`degrees_of_freedom`, confirms it). Loads: gravity on every body, each stay's unlock force
on link 4 at D along unit(Y x n) (n taken from link 4's current orientation), the pure moment M on
the strut (M > 0 aids retraction, i.e. -M about X). Aerodynamic drag is left out.

The body frames come from mlg's closed-form configuration at one reference strut angle (where
each joint sits on its bodies); at every other angle Exudyn finds the configuration itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mlg_solver.crosscheck import import_exudyn
from mlg_solver.gears.kinematics import P, check_gear_assembly, kinematics
from mlg_solver.gears.params import GearParams

REFERENCE_THETA = math.radians(45.0)  # strut angle of the reference configuration
LINKS = {2: ("A", "C", "L2", "m2"), 3: ("C", "B", "L3", "m3"), 4: ("D", "C", "L4", "m4"), 5: ("D", "E", "L5", "m5")}
# (joint, first item, second item, kind); items: "ground", "strut" or a link number
JOINTS = (
    ("A", "ground", 2, "spherical"),
    ("C", 2, 3, "revolute"),
    ("C", 3, 4, "revolute"),
    ("D", 4, 5, "revolute"),
    ("B", 3, "strut", "spherical"),
    ("E", 5, "strut", "spherical"),
)
CONSTRAINTS = {"spherical": 3, "revolute": 5}


@dataclass(frozen=True)
class BodyPoint:
    """A point fixed on a body: its object index and local coordinates [m]."""

    body: object
    local: tuple


@dataclass(frozen=True)
class ConstraintCount:
    """Coordinates and constraints of the multibody model, by formula and by Exudyn's rank test."""

    bodies: int
    coordinates: int  # 6 per body
    joint_constraints: int
    dof_by_count: int  # coordinates - joint constraints (actuator free)
    dof_numerical: int  # Exudyn's ComputeSystemDegreeOfFreedom, actuator deactivated
    redundant_numerical: int
    dof_with_actuator: int
    redundant_with_actuator: int


def rod_inertia(given: float, mass: float, length: float) -> float:
    """A link's moment of inertia about its centre, across it: the description's (``I1`` ..
    ``I5``) where given (> 0), else the slender rod's m L^2 / 12."""
    return given if given > 0.0 else mass * length**2 / 12.0


class ExudynGear:
    """The Exudyn model of one gear. ``params`` is the gear as modelled (drag removed)."""

    def __init__(self, params: GearParams, theta_ref: float = REFERENCE_THETA):
        exu = import_exudyn()
        from exudyn.utilities import RigidBodyInertia

        self.exu = exu
        self.params = without_drag(params)
        p = self.params
        check_gear_assembly(theta_ref, p)  # an AssemblyError names the stay and the range
        kins = [kinematics(np.array(theta_ref), P.of(p, k)) for k in range(p.n_stays)]
        self.system = exu.SystemContainer()
        mbs = self.mbs = self.system.AddSystem()
        g = [0.0, 0.0, p.gravity]
        ground = mbs.CreateGround()
        c1, s1 = math.cos(theta_ref), math.sin(theta_ref)
        R1 = np.array([[1.0, 0.0, 0.0], [0.0, c1, -s1], [0.0, s1, c1]])  # strut body axes: x = X, y = e_s, z = e_p
        rod = RigidBodyInertia(p.m1, np.diag([1.0, 0.0, 1.0]) * rod_inertia(p.I1, p.m1, p.L1), [0.0, p.L1 / 2, 0.0],
                               True)  # fmt: skip
        wheel = RigidBodyInertia(p.m_wheel, np.zeros((3, 3)), [0.0, p.L1, 0.0], True)
        self.strut = mbs.CreateRigidBody(referencePosition=[0.0, 0.0, 0.0], referenceRotationMatrix=R1,
                                         inertia=rod + wheel, gravity=g)  # fmt: skip
        mbs.CreateRevoluteJoint(itemNumbers=[ground, self.strut], position=[0.0, 0.0, 0.0], axis=[1.0, 0.0, 0.0])
        self._R_ref = {self.strut: R1}
        self._x_ref = {self.strut: np.zeros(3)}
        self.wheel_point = BodyPoint(self.strut, (0.0, p.L1, 0.0))
        self.links: list[dict] = []
        self.joint_points: list[dict[str, list[BodyPoint]]] = []
        self.strut_joints: list[dict[str, object]] = []  # per stay: the spherical joints B and E
        for k, stay in enumerate(p.stays):
            J = {name: np.asarray(v, float) for name, v in kins[k].joints.items()}
            n = np.asarray(kins[k].frame.n, float)
            bodies = {}
            for i, (start, end, L, m) in LINKS.items():
                x = (J[end] - J[start]) / np.linalg.norm(J[end] - J[start])
                z = n - (n @ x) * x
                z /= np.linalg.norm(z)
                R = np.column_stack([x, np.cross(z, x), z])  # x along the link, z along n
                centre = 0.5 * (J[start] + J[end])
                mass, length = getattr(stay, m), getattr(stay, L)
                across = rod_inertia(getattr(stay, "I" + m[1:]), mass, length)
                rod_i = RigidBodyInertia(mass, np.diag([0.0, across, across]), [0.0, 0.0, 0.0], True)
                bodies[i] = mbs.CreateRigidBody(referencePosition=centre, referenceRotationMatrix=R, inertia=rod_i,
                                                gravity=g)  # fmt: skip
                self._R_ref[bodies[i]], self._x_ref[bodies[i]] = R, centre
            items = {"ground": ground, "strut": self.strut, **bodies}
            points: dict[str, list[BodyPoint]] = {"O": [BodyPoint(self.strut, (0.0, 0.0, 0.0))]}
            on_strut = {}
            for joint, first, second, kind in JOINTS:
                pos = J[joint]
                if kind == "spherical":
                    obj = mbs.CreateSphericalJoint(itemNumbers=[items[first], items[second]], position=pos)
                    if second == "strut":
                        on_strut[joint] = obj
                else:
                    mbs.CreateRevoluteJoint(itemNumbers=[items[first], items[second]], position=pos, axis=n)
                for item in (first, second):
                    if item != "ground":
                        points.setdefault(joint, []).append(self._body_point(items[item], pos))
            self.links.append(bodies)
            self.joint_points.append(points)
            self.strut_joints.append(on_strut)
            if stay.unlock_force != 0.0:
                self._add_unlock_force(bodies[4], J["D"], stay.unlock_force)
        if p.moment != 0.0:
            m = mbs.AddMarker(exu.itemInterface.MarkerBodyRigid(bodyNumber=self.strut, localPosition=[0.0, 0.0, 0.0]))
            mbs.AddLoad(exu.itemInterface.LoadTorqueVector(markerNumber=m, loadVector=[-p.moment, 0.0, 0.0]))
        act = p.actuator
        self.actuator = mbs.CreateDistanceConstraint(  # Q on the airframe, P = b e_s on the strut
            itemNumbers=[ground, self.strut], localPosition0=[0.0, act.c, -act.a], localPosition1=[0.0, act.b, 0.0]
        )
        mbs.Assemble()

    def _body_point(self, body, global_pos) -> BodyPoint:
        return BodyPoint(body, tuple(self._R_ref[body].T @ (np.asarray(global_pos) - self._x_ref[body])))

    def _add_unlock_force(self, link4, D, force):
        """The unlock force on link 4 at D along unit(Y x n), n = link 4's current z axis."""
        exu, mbs = self.exu, self.mbs
        at_D = self._body_point(link4, D).local
        marker = mbs.AddMarker(exu.itemInterface.MarkerBodyPosition(bodyNumber=link4, localPosition=list(at_D)))
        rot = exu.OutputVariableType.RotationMatrix

        def load(mbs, t, load_vector):
            n = np.asarray(mbs.GetObjectOutputBody(link4, rot, localPosition=[0.0, 0.0, 0.0])).reshape(3, 3)[:, 2]
            u = np.cross([0.0, 1.0, 0.0], n)
            return list(force * u / np.linalg.norm(u))

        mbs.AddLoad(exu.itemInterface.LoadForceVector(markerNumber=marker, loadVector=[0.0, 0.0, 0.0],
                                                      loadVectorUserFunction=load))  # fmt: skip

    # --- state -------------------------------------------------------------------------------
    def position(self, point: BodyPoint) -> np.ndarray:
        return np.asarray(self.mbs.GetObjectOutputBody(point.body, self.exu.OutputVariableType.Position,
                                                       localPosition=list(point.local)))  # fmt: skip

    def set_actuator_length(self, length: float) -> None:
        self.mbs.SetObjectParameter(self.actuator, "distance", float(length))

    def actuator_force(self, solver: str) -> float:
        """F_act [N], tension positive, from the Lagrange multiplier of the distance constraint after
        the ``solver`` ("static" or "dynamic") has run: Exudyn's ``Force`` output of
        ObjectConnectorDistance is the multiplier, whose sign is negative in tension after
        SolveStatic and positive after SolveDynamic (a mass hanging on the constraint shows it;
        tests/crosscheck checks both against closed forms)."""
        sign = {"static": -1.0, "dynamic": 1.0}[solver]
        return sign * float(self.mbs.GetObjectOutput(self.actuator, self.exu.OutputVariableType.Force))

    def strut_angle(self) -> float:
        """Theta1 [rad] from the wheel point's current position."""
        w = self.position(self.wheel_point)
        return math.atan2(w[2], w[1])

    def strut_reactions(self) -> list[dict[str, np.ndarray]]:
        """Per stay, after a static solve: the force [N, global] on the strut from link 3 at B and
        from link 5 at E (mlg's G1;3 and G1;5): Exudyn's ``Force`` output of each spherical joint,
        whose first marker is on the link and second on the strut."""
        force = self.exu.OutputVariableType.Force
        return [{name: np.asarray(self.mbs.GetObjectOutput(obj, force)) for name, obj in stay.items()}
                for stay in self.strut_joints]  # fmt: skip

    def joint_positions(self) -> list[dict[str, list[np.ndarray]]]:
        """Per stay: joint name -> its position on each body that carries it (O, A, B, C, D, E)."""
        return [{name: [self.position(bp) for bp in pts] for name, pts in stay.items()} for stay in self.joint_points]

    @property
    def coordinates(self):
        """(ODE2 coordinates, algebraic coordinates) of the current state, copies."""
        sd = self.mbs.systemData
        return np.array(sd.GetODE2Coordinates()), np.array(sd.GetAECoordinates())

    def set_initial(self, ode2, ae) -> None:
        """Start the next solve from this state (at rest)."""
        sd, initial = self.mbs.systemData, self.exu.ConfigurationType.Initial
        sd.SetODE2Coordinates(list(ode2), configuration=initial)
        sd.SetODE2Coordinates_t([0.0] * len(ode2), configuration=initial)
        sd.SetAECoordinates(list(ae), configuration=initial)


def without_drag(params: GearParams) -> GearParams:
    """The gear with the air at rest: the cross-check leaves aerodynamic drag out."""
    return params.replace(flow_speed=0.0) if params.flow_speed != 0.0 else params


def degrees_of_freedom(gear: ExudynGear) -> ConstraintCount:
    """Count the model's coordinates and constraints and let Exudyn rank the constraint Jacobian,
    with the actuator deactivated and active."""
    exu, mbs = gear.exu, gear.mbs
    n_bodies = 1 + 4 * gear.params.n_stays
    joint_constraints = 5 + gear.params.n_stays * sum(CONSTRAINTS[kind] for *_, kind in JOINTS)
    out = {}
    for active in (False, True):
        mbs.SetObjectParameter(gear.actuator, "activeConnector", active)
        mbs.Assemble()
        out[active] = exu.solver.ComputeSystemDegreeOfFreedom(mbs)
    return ConstraintCount(
        n_bodies, 6 * n_bodies, joint_constraints, 6 * n_bodies - joint_constraints,
        out[False]["degreeOfFreedom"], out[False]["redundantConstraints"],
        out[True]["degreeOfFreedom"], out[True]["redundantConstraints"],
    )  # fmt: skip
