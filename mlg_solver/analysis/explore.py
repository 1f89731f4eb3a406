"""Design-space exploration: a grid or Latin hypercube of designs x load cases, one row each.

A *design* assigns values to the varied parameters (the names of ``--set`` and ``mlg params``,
plus the hardpoint coordinates under the gear layout's parameter names ``A_X``, ``B_s``,
``stay2.E_p``, ...). A *load case* is a :class:`~mlg_solver.gears.gearfile.LoadCase` (a gear
file's ``[[case]]`` table, or :func:`parse_case` of a command-line string): gravity scaled by the
load factor, air speed and flow angle, pure moment, unlock force.

Every (design, case) pair is one row of metrics of its retraction branch. Designs that differ only
in the actuator (``a``, ``b``, ``psi_d_deg``) share one branch: the sidestay's positions and
internal forces do not depend on the actuator, so each design's F_act is the exact rescaling
M_req / (b sin psi) of :func:`mlg_solver.analysis.retraction.family`, with its folds located on
the full model. A :class:`BranchGroup` is such a set: one hardpoint-and-load combination, one
continuation branch, computed at the base gear's actuator whatever actuators the group holds, so a
design's row does not depend on which other designs share its branch (or on chunking, on the
runner, or on a resumed run). Changing a hardpoint, a length or a load needs a branch of its own.

Groups are batched into chunks (:func:`run_chunk`, one task each) and run serially
(:func:`serial_results`) or on a Dask distributed cluster (:func:`dask_results`; Dask is imported
only there). A design that cannot be built or assembled is a row with status ``failed`` and the
reason; a branch that stops before the end angle gives rows with status ``incomplete``.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
from dataclasses import dataclass, field, fields
from enum import Enum
from typing import Callable, Iterable, Iterator

import numpy as np

from mlg_solver.analysis.metrics import DEFAULT_START
from mlg_solver.analysis.retraction import _check_range, rescaled_members, rescale_samples, compute_branch
from mlg_solver.analysis.cases import DEFAULT_CASE
from mlg_solver.gears.gearfile import CASE_SECTION, SECTIONS, LoadCase
from mlg_solver.gears.layout import layout_for
from mlg_solver.gears.params import (
    STAY_FIELDS,
    STAY_PARAM_NAMES,
    GearParams,
    ParameterError,
    apply_overrides,
    finite_number,
    param_vector,
    params_from_vector,
    split_stay_name,
)

ACTUATOR_NAMES = ("a", "b", "psi_d_deg")
# hardpoint coordinates: the gear layout's parameter names that are not whole fields (A_X .. E_p)
COORDINATES = tuple(n for n in STAY_PARAM_NAMES if n not in STAY_FIELDS)
N_GRID = 721  # uniform angles added to each branch's own for the rescaled members (as family)


class DesignStatus(str, Enum):
    """How a row's branch ended (a str: serialised as its value)."""

    OK = "ok"  # the branch reached the end angle
    INCOMPLETE = "incomplete"  # the branch stopped early: metrics over the range it covered
    FAILED = "failed"  # the design could not be built or assembled: no metrics

    def __str__(self) -> str:
        return self.value


# --------------------------------------------------------------------------------------------
# Designs
@dataclass(frozen=True)
class VaryRange:
    """One varied parameter: ``NAME=LO:HI[:N]`` (N grid points, grid only)."""

    name: str
    lo: float
    hi: float
    n: int | None = None

    @property
    def is_actuator(self) -> bool:
        return self.name in ACTUATOR_NAMES


def parse_vary(text: str) -> VaryRange:
    """``"b=0.25:0.35:5"`` -> VaryRange('b', 0.25, 0.35, 5). Raises ParameterError naming the field."""
    if "=" not in text:
        raise ParameterError("vary", f"takes NAME=LO:HI[:N], got {text!r}")
    name, spec = (s.strip() for s in text.split("=", 1))
    parts = spec.split(":")
    if len(parts) not in (2, 3):
        raise ParameterError(name, f"--vary takes NAME=LO:HI[:N], got {text!r}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        n = int(parts[2]) if len(parts) == 3 else None
    except ValueError:
        raise ParameterError(name, f"LO and HI must be numbers and N an integer, got {spec!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError(name, f"needs finite LO < HI, got {lo!r}:{hi!r}")
    if n is not None and n < 2:
        raise ParameterError(name, f"N must be >= 2 grid points, got {n}")
    return VaryRange(name, lo, hi, n)


@dataclass(frozen=True)
class Design:
    id: int  # index in the design set
    values: tuple  # one value per varied name, in the spec's order (SI; *_deg in degrees)


@dataclass(frozen=True)
class DesignSpace:
    """A grid (every combination of each range's N points) or a Latin hypercube of ``n`` designs."""

    ranges: tuple  # VaryRange, ...
    method: str = "grid"  # "grid" | "lhs"
    n: int = 0  # designs of the Latin hypercube
    seed: int = 0

    def __post_init__(self):
        if not self.ranges:
            raise ParameterError("vary", "need at least one --vary NAME=LO:HI[:N]")
        names = [r.name for r in self.ranges]
        if len(set(names)) != len(names):
            raise ParameterError("vary", f"each name at most once, got {names}")
        if self.method == "grid":
            for r in self.ranges:
                if r.n is None:
                    raise ParameterError(r.name, "a grid needs N points: --vary NAME=LO:HI:N")
        elif self.method == "lhs":
            if self.n < 1:
                raise ParameterError("lhs", f"must be >= 1 designs, got {self.n}")
        else:
            raise ParameterError("method", f"must be grid or lhs, got {self.method!r}")

    @property
    def names(self) -> tuple:
        return tuple(r.name for r in self.ranges)

    def designs(self) -> list:
        if self.method == "grid":
            axes = [np.linspace(r.lo, r.hi, r.n).tolist() for r in self.ranges]
            return [Design(i, tuple(v)) for i, v in enumerate(itertools.product(*axes))]
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(self.ranges), seed=np.random.default_rng(self.seed)).random(self.n)
        lo = np.array([r.lo for r in self.ranges])
        hi = np.array([r.hi for r in self.ranges])
        x = lo + u * (hi - lo)
        return [Design(i, tuple(float(v) for v in row)) for i, row in enumerate(x)]


def design_params(base: GearParams, assignments: dict) -> GearParams:
    """``base`` with ``{name: value}`` applied: names of ``--set`` (``apply_overrides``) and
    hardpoint coordinates (``A_X``, ``stay2.B_s``; the rest of the point kept)."""
    coordinates = {n: v for n, v in assignments.items() if split_stay_name(n, base.n_stays)[1] in COORDINATES}
    params = apply_overrides(base, {n: v for n, v in assignments.items() if n not in coordinates})
    if not coordinates:
        return params
    layout = layout_for(params.n_stays)
    vec = param_vector(params)
    for name, value in coordinates.items():
        k, bare = split_stay_name(name, params.n_stays)
        vec[layout.param_index[layout.stay_prefix(k or 0) + bare]] = finite_number(name, value)
    return params_from_vector(params, vec)


# --------------------------------------------------------------------------------------------
# Load cases: LoadCase of the gear files ([[case]] tables), also from the command line
def parse_case(text: str) -> LoadCase:
    """``"2.5 g:load_factor=2.5,flow_speed=80"`` -> a LoadCase: the name, then the keys of a
    ``[[case]]`` table (``load_factor``, ``flow_speed``, ``flow_angle_deg``, ``moment``,
    ``unlock_force``, ``direction``), SI and degrees as in a gear file."""
    name, _, spec = (s.strip() for s in text.partition(":"))
    keys = {k.name: k for k in SECTIONS[CASE_SECTION] if k.field.name != "name"}
    kw: dict = {"name": name}
    for item in filter(None, (s.strip() for s in spec.split(","))):
        key, _, raw = (s.strip() for s in item.partition("="))
        k = keys.get(key)
        if k is None:
            raise ParameterError(f"case {name}.{key}", f"unknown key; allowed: {', '.join(keys)}")
        kw[k.field.name] = raw if k.kind == "text" else k.to_si(finite_number(f"case {name}.{key}", raw))
    try:
        return LoadCase(**kw)
    except ParameterError as exc:
        raise ParameterError(f"case {name}.{exc.field}", str(exc).split(": ", 1)[-1]) from None


# --------------------------------------------------------------------------------------------
# Rows
def _col(unit: str, doc: str):
    return field(metadata={"unit": unit, "doc": doc})


@dataclass(frozen=True)
class ExploreRow:
    """One (design, case): its branch's metrics. NaN where a quantity does not exist."""

    design: int = _col("-", "index of the design in the design set")
    values: tuple = field(metadata={"unit": "as mlg params", "doc": "one column per varied name"})
    case: str = _col("-", "load case name")
    direction: str = _col("-", "the case's direction: retraction | extension (a label)")
    status: DesignStatus = _col("-", "ok | incomplete (branch stopped early) | failed (no branch)")
    reason: str = _col("-", "why the branch stopped early or the design failed (empty when ok)")
    peak_force: float = _col("N", "peak actuator force over the retraction")
    peak_kind: str = _col("-", "fold_maximum | retracted_hold | start")
    peak_theta1_deg: float = _col("deg", "strut angle of the peak")
    efficiency: float = _col("1", "work / (peak force x stroke)")
    stroke: float = _col("m", "actuator stroke L_act(start) - L_act(end)")
    work: float = _col("J", "actuator work over the retraction")
    fold_max_force: float = _col("N", "largest interior maximum of F_act (fold), NaN if none")
    fold_max_theta1_deg: float = _col("deg", "its strut angle")
    fold_min_force: float = _col("N", "smallest interior minimum of F_act (fold), NaN if none")
    fold_min_theta1_deg: float = _col("deg", "its strut angle")
    n_folds: int = _col("-", "folds located on the branch")
    theta1_end_deg: float = _col("deg", "end angle the branch reached")
    unlock_force: float = _col("N", "unlock force along the branch")
    min_actuator_length: float = _col("m", "shortest actuator length over the retraction")
    max_actuator_length: float = _col("m", "longest actuator length over the retraction")

    def record(self, names) -> dict:
        d = {"design": self.design, **dict(zip(names, self.values))}
        for f in fields(self)[2:]:
            v = getattr(self, f.name)
            d[f.name] = v.value if isinstance(v, Enum) else v
        return d


METRIC_COLUMNS = tuple(f.name for f in fields(ExploreRow)[2:])
COLUMN_UNITS = {f.name: f.metadata["unit"] for f in fields(ExploreRow)}
_STRING_COLUMNS = ("case", "direction", "status", "reason", "peak_kind")
_INT_COLUMNS = ("design", "n_folds")


def columns(names) -> tuple:
    return ("design", *names, *METRIC_COLUMNS)


def _failed(design: "Design", case: LoadCase, reason: str) -> ExploreRow:
    nan = math.nan
    return ExploreRow(design.id, design.values, case.name, case.direction, DesignStatus.FAILED, reason, nan, "", nan, nan, nan, nan,
                      nan, nan, nan, nan, 0, nan, nan, nan, nan)  # fmt: skip


# --------------------------------------------------------------------------------------------
# Branch groups and chunks
@dataclass(frozen=True)
class BranchGroup:
    """Designs x one case that share one branch: the same non-actuator values."""

    case: LoadCase
    branch: tuple  # ((name, value), ...): the non-actuator assignments
    designs: tuple  # Design, ...


@dataclass(frozen=True)
class RunOptions:
    theta_start: float = DEFAULT_START  # [rad]
    theta_end: float = 0.0  # [rad]
    unlock: str = "fixed"  # "fixed" (each case's unlock force) | "start"


def branch_groups(names, designs: Iterable[Design], cases, skip=frozenset()) -> list:
    """Group (design, case) pairs by the branch they need, in first-seen order; pairs whose
    ``(values, case name)`` is in ``skip`` are left out (already computed)."""
    branch_idx = [i for i, n in enumerate(names) if n not in ACTUATOR_NAMES]
    groups: dict = {}
    for case in cases:
        for d in designs:
            if (d.values, case.name) in skip:
                continue
            key = (case.name, tuple(d.values[i] for i in branch_idx))
            groups.setdefault(key, (case, []))[1].append(d)
    return [
        BranchGroup(case, tuple((names[i], v) for i, v in zip(branch_idx, key[1])), tuple(ds))
        for key, (case, ds) in groups.items()
    ]


# Branches per task: about 0.4 s of work at 12 ms a branch, so that the client's and the
# scheduler's cost per task (about 10 ms here) stays near 2 % and the last task is short.
DEFAULT_CHUNK = 32


def chunks(groups: list, size: int) -> list:
    """Consecutive groups, ``size`` per chunk (one task each)."""
    if size < 1:
        raise ParameterError("chunk", f"must be >= 1 branches per task, got {size}")
    return [groups[i : i + size] for i in range(0, len(groups), size)]


_SOLVER_ERRORS = (ValueError, ArithmeticError, np.linalg.LinAlgError, IndexError)


def run_group(base: GearParams, names, group: BranchGroup, opts: RunOptions = RunOptions()) -> list:
    """The rows of one branch group (see the module docstring)."""
    act_idx = [i for i, n in enumerate(names) if n in ACTUATOR_NAMES]
    case = group.case
    try:
        p = design_params(group.case.apply(base), dict(group.branch))
        br = compute_branch(p, opts.theta_start, opts.theta_end, opts.unlock)
    except _SOLVER_ERRORS as exc:
        return [_failed(d, case, _reason(exc)) for d in group.designs]
    ok = br.reached(opts.theta_end)
    status, why = (DesignStatus.OK, "") if ok else (DesignStatus.INCOMPLETE, br.stop_message)
    p_run = p.replace(unlock_force=br.unlock_force)
    rows: dict = {}
    rescaled, pms = [], []
    for d in group.designs:
        try:
            pm = design_params(p_run, {names[i]: d.values[i] for i in act_idx})
        except ParameterError as exc:
            rows[d.id] = _failed(d, case, _reason(exc))
            continue
        if pm.actuator == p_run.actuator:  # the branch's own design
            rows[d.id] = _row(d, case, status, why, br.metrics, [f for f in br.folds if f.located])
        else:
            rescaled.append(d)
            pms.append(pm)
    if rescaled:
        smp = rescale_samples(p_run, opts.theta_start, opts.theta_end, "fixed", N_GRID, base=br)
        for d, m in zip(rescaled, rescaled_members(pms, [d.id for d in rescaled], smp)):
            rows[d.id] = _row(d, case, status, why, m.metrics, m.folds)
    return [rows[d.id] for d in group.designs]


def _reason(exc) -> str:
    return str(exc) if isinstance(exc, ParameterError) else f"{type(exc).__name__}: {exc}"


def _row(d: Design, case: LoadCase, status, why, met, folds) -> ExploreRow:
    maxima = [f for f in folds if f.kind == "maximum"]
    minima = [f for f in folds if f.kind == "minimum"]
    fmax = max(maxima, key=lambda f: f.actuator_force) if maxima else None
    fmin = min(minima, key=lambda f: f.actuator_force) if minima else None
    deg = math.degrees
    return ExploreRow(
        d.id, d.values, case.name, case.direction, status, why, met.peak_force, str(met.peak_kind), deg(met.peak_theta1),
        met.efficiency, met.stroke, met.work,
        fmax.actuator_force if fmax else math.nan, deg(fmax.theta1) if fmax else math.nan,
        fmin.actuator_force if fmin else math.nan, deg(fmin.theta1) if fmin else math.nan,
        len(folds), deg(met.theta1_end), met.unlock_force, met.min_length, met.max_length,
    )  # fmt: skip


def run_chunk(base: GearParams, names, groups, opts: RunOptions = RunOptions()) -> list:
    """One task: every group's rows, as records (dicts of the table's columns)."""
    return [r.record(names) for g in groups for r in run_group(base, names, g, opts)]


# --------------------------------------------------------------------------------------------
# Runners: each yields run_chunk's result per chunk (in any order)
def serial_results(base, names, work: list, opts: RunOptions) -> Iterator[list]:
    for ch in work:
        yield run_chunk(base, names, ch, opts)


# Dask's periodic bookkeeping on the local cluster, made rare: its statistical profiler samples
# every worker thread each 10 ms, the event-loop health tick runs every 20 ms and the memory and
# system monitors every 0.1 and 0.5 s. For tasks of pure computation nobody looks at (no
# dashboard) they only take CPU from the designs: on 2 cores the cluster spent 1.26x the serial
# run's CPU with Dask's defaults and 0.92-1.05x with these (bench/bench_explore.py). And the
# scheduler's HTTP server (on 127.0.0.1 even without a dashboard) answers only /health: no
# pages of worker information or metrics for other local users.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.scheduler.http.routes": ["distributed.http.health"],
}


def local_cluster(workers: int = 2):
    """A Dask LocalCluster of ``workers`` single-threaded processes on 127.0.0.1, no dashboard,
    with :data:`LOCAL_CLUSTER_CONFIG` (its nanny hands the configuration to each worker)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address=None)  # fmt: skip


def dask_results(base, names, work: list, opts: RunOptions, scheduler: str | None = None, workers: int = 2,
                 security=None) -> Iterator[list]:  # fmt: skip
    """Chunks as tasks on a Dask cluster: ``scheduler`` (``tcp://HOST:PORT``, or ``tls://...``
    with ``security``, a distributed.security.Security; None: Dask's configuration) or, without
    it, a :func:`local_cluster` of ``workers`` processes, closed afterwards."""
    from distributed import Client, as_completed

    cluster = None
    if scheduler is None:
        cluster = local_cluster(workers)
        client = Client(cluster)
    else:
        client = Client(scheduler, security=security)
    try:
        futures = [client.submit(run_chunk, base, names, ch, opts, pure=False) for ch in work]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# --------------------------------------------------------------------------------------------
# The table
def _check_name(base, name, value):
    try:
        design_params(base, {name: value})
    except ParameterError as exc:
        if str(exc).startswith(f"{name}: unknown parameter"):
            raise ParameterError(name, f"unknown parameter; --vary takes the names of `mlg params` and the hardpoint "
                                       f"coordinates {', '.join(COORDINATES)} (stayN. prefix for stay N)") from None
        raise


def _renumber(records, names, designs) -> list:
    """Existing rows with the ids of the current design set (matched by their values); rows of
    designs outside it keep their rows, numbered after it in the order met."""
    ids = {d.values: d.id for d in designs}
    out = []
    for r in records:
        key = tuple(float(r[n]) for n in names)
        out.append({**r, "design": ids.setdefault(key, len(ids))})
    return out


def table_format(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".parquet", ".csv"):
        raise ParameterError("out", f"must end in .parquet or .csv, got {path!r}")
    return ext[1:]


def read_table(path: str) -> list:
    """The records of an explore table (empty if the file does not exist)."""
    if not os.path.exists(path):
        return []
    if table_format(path) == "parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    with open(path, newline="") as fh:
        return [{k: _from_text(k, v) for k, v in r.items()} for r in csv.DictReader(fh)]


def _from_text(col: str, v: str):
    if col in _STRING_COLUMNS:
        return v
    return int(v) if col in _INT_COLUMNS else float(v)


def write_table(path: str, records: list, cols) -> None:
    """Write every record (atomically: a temporary file renamed over ``path``)."""
    tmp = f"{path}.tmp{os.getpid()}"
    if table_format(path) == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        def typ(c):
            return pa.string() if c in _STRING_COLUMNS else pa.int64() if c in _INT_COLUMNS else pa.float64()

        schema = pa.schema([(c, typ(c)) for c in cols])
        pq.write_table(pa.Table.from_pylist([{c: r[c] for c in cols} for r in records], schema=schema), tmp)
    else:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(cols)
            w.writerows([_text(r[c]) for c in cols] for r in records)  # repr: floats round-trip exactly
    os.replace(tmp, path)


def _text(v):
    return repr(v) if isinstance(v, float) else v


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ExploreSummary:
    out: str
    n_designs: int
    n_cases: int
    n_rows: int  # rows in the table now
    n_skipped: int  # (design, case) rows already in the table
    n_computed: int
    n_branches: int  # branches computed in this run
    status_counts: dict
    elapsed_s: float


def explore(base: GearParams, space: DesignSpace, cases, out: str, results: Callable | None = None,
            opts: RunOptions = RunOptions(), chunk: int = DEFAULT_CHUNK, on_rows: Callable | None = None,
            flush_every_s: float = 2.0) -> ExploreSummary:  # fmt: skip
    """Compute every (design, case) row missing from ``out`` and write the whole table there.

    ``results(base, names, chunks, opts)`` is a runner (default :func:`serial_results`);
    ``on_rows(n, todo)`` is called with n = 0 before the first chunk and then with the number of
    rows of each finished chunk, ``todo`` the rows this run computes (progress). The table
    is rewritten at most every ``flush_every_s`` seconds while running, and at the end (also when
    interrupted), so an interrupted run resumes where it stopped.
    """
    import time

    t0 = time.perf_counter()
    cases = list(cases) or [DEFAULT_CASE]
    if len({c.name for c in cases}) != len(cases):
        raise ParameterError("case", f"case names must differ, got {[c.name for c in cases]}")
    table_format(out)
    _check_range(opts.theta_start, opts.theta_end)
    names = space.names
    cols = columns(names)
    for r in space.ranges:  # validate both ends of each range on the base gear
        for v in (r.lo, r.hi):
            _check_name(base, r.name, v)
    for c in cases:
        c.apply(base)
    existing = read_table(out)
    if existing and set(existing[0]) != set(cols):
        raise ParameterError("out", f"{out} has columns {sorted(existing[0])}, this run writes {list(cols)}: "
                                    "use another --out or the same --vary names")  # fmt: skip
    done = {(tuple(float(r[n]) for n in names), r["case"]) for r in existing}
    designs = space.designs()
    groups = branch_groups(names, designs, cases, skip=done)
    todo = sum(len(g.designs) for g in groups)
    order = {c.name: i for i, c in enumerate(cases)}
    records = _renumber(existing, names, designs)
    n_new = 0
    run = results or serial_results
    last = time.perf_counter()
    if on_rows is not None:
        on_rows(0, todo)
    try:
        for recs in run(base, names, chunks(groups, chunk), opts):
            records.extend(recs)
            n_new += len(recs)
            if on_rows is not None:
                on_rows(len(recs), todo)
            if time.perf_counter() - last > flush_every_s:
                write_table(out, records, cols)
                last = time.perf_counter()
    finally:
        records.sort(key=lambda r: (r["design"], order.get(r["case"], len(order)), r["case"]))
        write_table(out, records, cols)
    counts: dict = {}
    for r in records:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    return ExploreSummary(out, len(designs), len(cases), len(records), len(designs) * len(cases) - todo, n_new,
                          len(groups), counts, time.perf_counter() - t0)  # fmt: skip


__all__ = [
    "ACTUATOR_NAMES", "COORDINATES", "DesignStatus", "VaryRange", "parse_vary", "Design",
    "DesignSpace", "design_params", "parse_case", "ExploreRow", "METRIC_COLUMNS",
    "COLUMN_UNITS", "columns", "BranchGroup", "RunOptions", "branch_groups", "chunks", "run_group", "run_chunk",
    "DEFAULT_CHUNK", "serial_results", "LOCAL_CLUSTER_CONFIG", "local_cluster", "dask_results", "read_table", "write_table", "ExploreSummary", "explore",
]  # fmt: skip
