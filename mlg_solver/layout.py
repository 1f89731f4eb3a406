"""State layout of the 39-equation model and the solve modes (which 39 of 41 quantities are unknown).

The model has 41 variable quantities, in the paper's published order:

* 20 positional states ``X_i, Y_i, Z_i, theta_i`` for links i = 1..5 (global cg positions [m];
  ``theta1`` is the strut angle Theta1 [rad], ``theta2..5`` the link angles in the sidestay plane);
* ``L_act``, the actuator length [m];
* 19 forces of paper Eq. 18 [N] (force ON the named link): F2_34, F3_24, F3_1, F4_23, F4_5 (local
  y, z), ``F_unlock``, F5_4, F5_1 (local y, z), G1_3, G1_5 (global Y, Z on the strut);
* ``F_act``, the actuator force [N] (tension > 0).

and 39 equations (19 geometric, 1 actuator length, 19 force and moment). A *mode* fixes two of the
41 (or more, when parameters are freed in exchange) and solves for the remaining 39.
"""

from __future__ import annotations

from dataclasses import dataclass

LINK_STATE_NAMES = tuple(
    name for i in range(1, 6) for name in (f"X{i}", f"Y{i}", f"Z{i}", f"theta{i}")
)
FORCE_NAMES = (
    "F2_34y", "F2_34z", "F3_24y", "F3_24z", "F3_1y", "F3_1z", "F4_23y", "F4_23z",
    "F4_5y", "F4_5z", "F_unlock", "F5_4y", "F5_4z", "F5_1y", "F5_1z",
    "G1_3Y", "G1_3Z", "G1_5Y", "G1_5Z",
)  # fmt: skip
VARIABLE_NAMES = LINK_STATE_NAMES + ("L_act",) + FORCE_NAMES + ("F_act",)
N_VARIABLES = len(VARIABLE_NAMES)  # 41
N_EQUATIONS = 39
IDX = {name: i for i, name in enumerate(VARIABLE_NAMES)}

VARIABLE_UNITS = {n: ("rad" if n.startswith("theta") else "m") for n in LINK_STATE_NAMES}
VARIABLE_UNITS["L_act"] = "m"
VARIABLE_UNITS.update({n: "N" for n in FORCE_NAMES})
VARIABLE_UNITS["F_act"] = "N"

EQUATION_NAMES = (
    "strut X1", "strut Y1", "strut Z1",
    "link2 x", "link2 y", "link2 z",
    "link3 x", "knee C y", "knee C z", "hardpoint B y", "hardpoint B z",
    "link4 x", "link4 y", "link4 z",
    "link5 x", "knee D y", "knee D z", "hardpoint E y", "hardpoint E z",
    "actuator length",
    "link2 moment about A", "link3 force y", "link3 force z", "link3 moment about C",
    "link4 force y", "link4 force z", "link4 moment about C",
    "link5 force y", "link5 force z", "link5 moment about D",
    "strut moment about X",
    "joint C y", "joint C z", "joint D y", "joint D z",
    "joint E Y", "joint E Z", "joint B Y", "joint B Z",
)  # fmt: skip
assert len(EQUATION_NAMES) == N_EQUATIONS
GEOMETRIC_ROWS = slice(0, 20)  # including the actuator length row
FORCE_ROWS = slice(20, 39)
MOMENT_ROWS = (20, 23, 26, 29, 30)


class VariablesView:
    """Named accessors for classes holding the 41 variables as ``z`` (layout order)."""

    @property
    def theta1(self) -> float:
        return float(self.z[IDX["theta1"]])

    @property
    def actuator_force(self) -> float:
        return float(self.z[IDX["F_act"]])

    @property
    def actuator_length(self) -> float:
        return float(self.z[IDX["L_act"]])

    @property
    def unlock_force(self) -> float:
        return float(self.z[IDX["F_unlock"]])


@dataclass(frozen=True)
class Mode:
    """Which quantities are held fixed; the unknowns are the other variables plus ``free_params``.

    ``len(fixed) - len(free_params)`` must be 2 for a square 39 x 39 system (or 3 for a
    continuation problem whose parameter is one of the fixed quantities).
    """

    name: str
    fixed: tuple[str, ...]
    free_params: tuple[str, ...] = ()
    description: str = ""

    def unknowns(self) -> tuple[str, ...]:
        return tuple(n for n in VARIABLE_NAMES if n not in self.fixed) + self.free_params

    def unknown_indices(self) -> list[int]:
        return [IDX[n] for n in VARIABLE_NAMES if n not in self.fixed]


THETA = Mode("theta", ("theta1", "F_unlock"), description="Theta1 given, F_act free (the service)")
FORCE = Mode("force", ("F_act", "F_unlock"), description="F_act given, Theta1 free")
START_POINT = Mode(
    "start_point", ("theta1", "F_act"), description="Theta1 given, F_act = M = 0, F_unlock free (paper 2.4)"
)
BRANCH = Mode(
    "branch", ("F_unlock", "F_act"), description="continuation state: F_act is the parameter, Theta1 a state"
)
MODES = {m.name: m for m in (THETA, FORCE, START_POINT, BRANCH)}


def state_names(mode: str | Mode) -> tuple[str, ...]:
    """Names of the unknowns of a mode, in the published order."""
    m = MODES[mode] if isinstance(mode, str) else mode
    return m.unknowns()
