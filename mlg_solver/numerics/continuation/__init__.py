"""Pseudo-arclength continuation of R(u, lam) = 0, and of fold curves in two parameters.

A generic engine, independent of the landing-gear model: a problem is any object with

    residual(u, lam) -> (n,)      R
    jacobian(u, lam) -> (n, n)    dR/du
    dparam(u, lam)   -> (n,)      dR/dlam

and optionally, for exact second derivatives (used only at folds and on fold curves),

    jvp_derivative(u, lam, v, w, wlam) -> (n,)         d/deps [J(u + eps w, lam + eps wlam) v]
    jacobian_derivative(u, lam, w, wlam) -> (n, n)     d/deps J(u + eps w, lam + eps wlam)
    jv_derivatives(u, lam, v) -> (B, C)                 B = d(J v)/du (n, n), C = d(J v)/dlam

(a two-parameter problem takes mu after lam and jv_derivatives returns d(J v)/dmu as well); the
first one found of jv_derivatives, jacobian_derivative, jvp_derivative is used.

Optional, for speed only (results are the same as through the three methods above):

    first(u, lam) -> (R, dR/du, dR/dlam)    all three from one evaluation, fresh arrays
    bordered_solve(u, lam, row, rhs)         [[dR/du, dR/dlam], [row]]^-1 rhs, or None to decline

    native_corrector() -> object or None     a compiled corrector: .correct(x, row, rhs, rinv,
                                             tol, ctol, max_iter, max_dist, weight) runs the
                                             engine's Newton corrector from x in place and returns
                                             (status, iterations, rnorm), status 0 = converged,
                                             with the tangent there in .tangent

The engine calls first once per corrector iteration instead of residual, jacobian and dparam
(a two-parameter problem's first(u, lam, mu) returns dR/dmu as well, used by FoldCurveProblem);
with a bordered_solve it calls residual and bordered_solve, and builds matrices only where that
declines; with a native corrector every continuation step is one call of it (the Python
corrector remains for starts, bounds and events).

Without them, second derivatives are central differences of `jacobian` / `dparam` along the null
vector (two Jacobian evaluations, not n); they enter Newton matrices only, never residuals.

`continuation` is a generator: it yields `BranchPoint`s, with `FoldPoint`s and `EventPoint`s
right after the point that closes their bracket, and a final `StopInfo`. Numerical outcomes are
reported in `StopInfo`; exceptions are raised only for misuse, at call time. Vectors are scaled by
`ContinuationOptions.u_scale` and `lam_scale` (arclength, tangent length and turn angle are
measured in x_i / scale_i, x = (u, lam)). The parameter is `lam` (`lambda` is a keyword).

What is where:

- `problems`: the problem interfaces, ContinuationProblem and TwoParameterProblem.
- `options`: ContinuationOptions and its validation helpers.
- `results`: what the streams yield and `collect` returns (BranchPoint, FoldPoint, EventPoint,
  CuspPoint, StopInfo, Branch, FoldLocation) and the enums StopReason and FoldKind.
- `test_functions`: sign changes of test functions, second derivatives, the extended fold
  system, `locate_fold`, the normal-form coefficient and fold kind, null vectors.
- `engine`: the predictor-corrector engine, `continuation`, `collect`, `run_continuation`.
- `fold_curves`: FoldCurveProblem, `fold_curve`, `run_fold_curve`, `split_fold_state`.

Imports point one way: problems, options, results <- test_functions <- engine <- fold_curves.
"""

from .engine import Event, Monitor, collect, continuation, run_continuation
from .fold_curves import FoldCurveProblem, fold_curve, run_fold_curve, split_fold_state
from .options import ContinuationOptions
from .problems import ContinuationProblem, TwoParameterProblem
from .results import (
    Branch,
    BranchPoint,
    CuspPoint,
    EventPoint,
    FoldKind,
    FoldLocation,
    FoldPoint,
    Item,
    StopInfo,
    StopReason,
)
from .test_functions import locate_fold

__all__ = [
    "Branch",
    "BranchPoint",
    "ContinuationOptions",
    "ContinuationProblem",
    "CuspPoint",
    "EventPoint",
    "FoldCurveProblem",
    "FoldKind",
    "FoldLocation",
    "FoldPoint",
    "StopInfo",
    "StopReason",
    "TwoParameterProblem",
    "collect",
    "continuation",
    "fold_curve",
    "locate_fold",
    "run_continuation",
    "run_fold_curve",
    "split_fold_state",
]
