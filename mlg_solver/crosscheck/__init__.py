"""An independent multibody cross-check of the gear in Exudyn (an optional dependency).

The gear description (:class:`~mlg_solver.gears.params.GearParams`, any number of stays) becomes a
spatial rigid multibody system (:mod:`.model`); :mod:`.static` compares its static actuator force
and joint positions with mlg's equilibrium, :mod:`.dynamic` drives the retraction in time and
measures how far the dynamic force is from the quasi-static one. Only this sub-package imports
exudyn, and only when a check runs; the rest of mlg_solver never does.
"""

from __future__ import annotations

INSTALL_HINT = (
    "the cross-check needs Exudyn: pip install 'mlg[crosscheck]' "
    "(or pip install exudyn; scripts/bootstrap.sh installs it)"
)


class ExudynMissing(RuntimeError):
    """exudyn is not importable; the message says how to install it."""


def import_exudyn():
    """The exudyn module, or :class:`ExudynMissing` with the install hint."""
    try:
        import exudyn
    except ImportError as exc:
        raise ExudynMissing(f"{INSTALL_HINT} ({exc})") from None
    return exudyn
