"""Independent virtual-work evaluation of the actuator force (docs/model.md, 'Closed forms and independent checks')."""

import numpy as np

from mlg_solver.gears.kinematics import P, kinematics, actuator_lever
from mlg_solver.gears.params import GearParams

H = 1e-20


def drag_moment_from_forces(params: GearParams, theta):
    """Moment about X [N m] of the drag forces at the strut centre and the wheel centre."""
    U, alpha, rho = params.flow_speed, params.flow_angle, params.air_density
    es = np.array([0.0, np.cos(theta), np.sin(theta)])
    ep = np.array([0.0, -np.sin(theta), np.cos(theta)])
    v = U * np.array([0.0, np.cos(alpha), np.sin(alpha)])
    vn = v @ ep  # flow component normal to the strut, in the (Y, Z) plane
    total = 0.0
    for r, area, cd in (
        (params.L1 / 2, params.L1 * params.strut_diameter, params.cd_strut),
        (params.L1, np.pi * params.wheel_radius**2, params.cd_wheel),
    ):
        force = 0.5 * rho * area * cd * abs(vn) * vn * ep
        total += np.cross(r * es, force)[0]
    return total


def virtual_work_force(params: GearParams, theta, unlock_force=None):
    """F_act from F dL/dTheta = g sum m dZ/dTheta + sum_k F_u,k u_k.dD_k/dTheta - M + M_D
    (complex step of the closed-form kinematics of every stay); also the first stay's unlock lever.
    ``unlock_force`` replaces the first stay's."""
    g = params.gravity
    total, lever_1 = 0.0, None
    for k, stay in enumerate(params.stays):
        p = P.of(params, k)
        kc = kinematics(np.array(theta + 1j * H), p)
        dZ = {i: kc.cg[i][2].imag / H for i in (2, 3, 4, 5)}
        total += g * (stay.m2 * dZ[2] + stay.m3 * dZ[3] + stay.m4 * dZ[4] + stay.m5 * dZ[5])
        dD = kc.joints["D"].imag / H
        u = -kinematics(np.array(theta), p).frame.T[2, :]  # unit(Y x n)
        fu = stay.unlock_force if (k > 0 or unlock_force is None) else unlock_force
        total += fu * (u @ dD)
        if k == 0:
            lever_1 = u @ dD
            total += g * (params.m1 * kc.cg[1][2].imag / H + params.m_wheel * kc.cg["wheel"][2].imag / H)
    act = params.actuator
    lever = actuator_lever(theta, act.a, act.b, act.psi_d)
    return (total - params.moment + drag_moment_from_forces(params, theta)) / lever, lever_1


def virtual_work_slope(params: GearParams, theta, h=1e-5):
    """dF_act/dTheta1 [N/rad] of the virtual-work force (central difference)."""
    return (virtual_work_force(params, theta + h)[0] - virtual_work_force(params, theta - h)[0]) / (2 * h)


def virtual_work_fold(params: GearParams, lo, hi):
    """(Theta1, F_act) of the fold (dF_act/dTheta1 = 0) of the virtual-work force bracketed by
    [lo, hi] rad: brentq on the slope, independent of the model's 39 equations and its fold search."""
    from scipy.optimize import brentq

    t = brentq(lambda x: virtual_work_slope(params, x), lo, hi, xtol=1e-13, rtol=1e-14)
    return t, virtual_work_force(params, t)[0]


def virtual_work_holding_unlock_force(params: GearParams, theta):
    """The first stay's unlock force that makes F_act = 0 at ``theta`` (F_act is affine in it)."""
    f0, lever_1 = virtual_work_force(params, theta, unlock_force=0.0)
    act = params.actuator
    return -f0 * actuator_lever(theta, act.a, act.b, act.psi_d) / lever_1


def unlock_lever_zero(params: GearParams, lo, hi):
    """Theta1 [rad] in [lo, hi] where the first stay's unlock force does no virtual work."""
    from scipy.optimize import brentq

    return brentq(lambda x: virtual_work_force(params, x)[1], lo, hi, xtol=1e-13)
