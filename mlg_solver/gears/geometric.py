"""Closed forms: the paper's simplified geometric model (Sec. 3.6) and the strut + wheel gear.

* Eq. 26: sin(psi) = (c sin Theta1 + a cos Theta1) / L_act, the actuator's angle to the strut.
* Corrected Eq. 27: F_g = cos(Theta1) / (b sin psi), in units of the peak gravity moment [1/m];
  multiplied by a moment [N m] it is a force. (The printed second factor is inverted.)
* Strut + wheel only (m2..m5 = 0, F_unlock = 0): F = (m1/2 + m_wheel) g L1 cos(Theta1) / (b sin psi).
"""

from __future__ import annotations

import numpy as np

from mlg_solver.gears.kinematics import actuator_length, actuator_lever
from mlg_solver.gears.params import GearParams


def sin_psi(theta1, a, b, psi_d):
    """Sine of the angle between actuator and strut, paper Eq. 26."""
    return actuator_lever(theta1, a, b, psi_d) / b


def geometric_force(theta1, a, b, psi_d, moment_scale=1.0):
    """Corrected Eq. 27: ``moment_scale * cos(Theta1) / (b sin psi)``.

    With the default ``moment_scale = 1`` the result is in units of the peak gravity moment
    (1/m); pass a moment [N m] (e.g. ``GearParams.gravity_moment_peak`` or the peak retraction
    moment of the full model, as the paper's Fig. 15 does) to get newtons.
    """
    return moment_scale * np.cos(theta1) / actuator_lever(theta1, a, b, psi_d)


def strut_wheel_force(params: GearParams, theta1):
    """Actuator force [N] of a gear reduced to strut and wheel (closed form; docs/model.md, 'Closed
    forms and independent checks')."""
    act = params.actuator
    return params.gravity_moment_peak * np.cos(theta1) / actuator_lever(theta1, act.a, act.b, act.psi_d)


def min_retracted_length_psi_d(a, b):
    """psi_d [rad] that minimises the retracted actuator length: c = b, i.e. atan(b / (a + b))."""
    return np.arctan(b / (a + b))


__all__ = ["sin_psi", "geometric_force", "strut_wheel_force", "min_retracted_length_psi_d", "actuator_length"]
