"""Load cases: the retraction of one gear under several loads, and the case that sizes the actuator.

A :class:`~mlg_solver.gears.gearfile.LoadCase` (``[[case]]`` in a gear file) scales gravity by a
load factor and sets the air speed and flow angle (the drag model), a pure moment and the unlock
force. Each case is a retraction branch of the full model (:func:`~mlg_solver.analysis.retraction.compute_branch`)
with its metrics; the enveloping case is the one with the largest peak force, and the actuator is
sized (:mod:`~mlg_solver.analysis.sizing`) for the largest tension and compression over all cases.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mlg_solver.analysis.metrics import DEFAULT_START, Metrics
from mlg_solver.analysis.retraction import RetractionBranch, compute_branch
from mlg_solver.analysis.sizing import ActuatorSizing, SizingInputs, size_actuator
from mlg_solver.gears.gearfile import LoadCase
from mlg_solver.gears.params import GearParams, ParameterError

DEFAULT_CASE = LoadCase(name="the gear's loads")


@dataclass(frozen=True)
class CaseResult:
    case: LoadCase
    metrics: Metrics
    peak_tension: float  # [N] largest F_act > 0 along the branch (0 if none)
    peak_compression: float  # [N] largest -F_act > 0 along the branch (0 if none)
    completed: bool  # the branch reached the end angle
    stop_message: str
    branch: RetractionBranch


@dataclass(frozen=True)
class CasesResult:
    results: tuple  # CaseResult per case, in order
    envelope: int  # index of the case with the largest peak force (among completed ones)
    sizing: ActuatorSizing
    elapsed_s: float

    @property
    def enveloping(self) -> CaseResult:
        return self.results[self.envelope]


def force_extremes(branch: RetractionBranch) -> tuple[float, float]:
    """(largest tension, largest compression) [N], each >= 0: the branch's points and folds."""
    f = np.concatenate([branch.actuator_force, [fo.actuator_force for fo in branch.folds if fo.located]])
    return max(float(f.max()), 0.0), max(float(-f.min()), 0.0)


def run_case(params: GearParams, case: LoadCase, theta_start=DEFAULT_START, theta_end=0.0) -> CaseResult:
    """The retraction of ``params`` under ``case`` (F_unlock fixed at the case's value)."""
    br = compute_branch(case.apply(params), theta_start, theta_end, "fixed")
    done = br.reached(theta_end)
    tension, compression = force_extremes(br)
    return CaseResult(case, br.metrics, tension, compression, done, br.stop_message, br)


def run_cases(params: GearParams, cases=(), theta_start=DEFAULT_START, theta_end=0.0,
              sizing: SizingInputs = SizingInputs()) -> CasesResult:  # fmt: skip
    """Every case (none: the gear's own loads as one case), the envelope and the sizing."""
    import time

    t0 = time.perf_counter()
    cases = tuple(cases) or (DEFAULT_CASE,)
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        raise ParameterError("cases", f"case names must be unique, got {names}")
    res = tuple(run_case(params, c, theta_start, theta_end) for c in cases)
    done = [i for i, r in enumerate(res) if r.completed] or list(range(len(res)))
    env = max(done, key=lambda i: res[i].metrics.peak_force)
    sz = size_actuator(max(r.peak_tension for r in res), max(r.peak_compression for r in res),
                       res[env].metrics.stroke, sizing)  # fmt: skip
    return CasesResult(res, env, sz, time.perf_counter() - t0)


__all__ = ["CaseResult", "CasesResult", "DEFAULT_CASE", "force_extremes", "run_case", "run_cases"]
