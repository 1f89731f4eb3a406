"""Benchmark of `mlg explore` (a script, not a timed test).

Runs, in this one command on this machine:
  * the single-branch baseline: the default retraction branch (compute_branch, 89.5 -> 0 deg,
    both folds located), best of 9;
  * N designs (default 2,000) that vary hardpoints (a Latin hypercube over A_X, A_Y, B_s, E_s:
    every design its own branch), serially in this process;
  * the same designs on a Dask LocalCluster(n_workers=2, threads_per_worker=1) on 127.0.0.1 as
    `mlg explore --workers 2` runs them (explore.local_cluster: Dask's profiler off, its periodic
    monitors rare), the cluster's start-up (its worker processes import
    mlg_solver and load the compiled gear code) included in the wall time;
  * the start-up alone, and the designs on that cluster once it runs, with the CPU time of each
    worker process during the run (the cost of distributing, whatever else runs on the machine);
each kind run --repeat times (default 2), interleaved, the fastest shown; and prints the wall
times, the speed-ups (serial / cluster) as ratios, the per-design cost beside
the single-branch cost, and whether every run wrote identical rows. The wall-time ratios need the
two cores to themselves: the 1-min load average before and after is printed beside them.

Run: .venv/bin/python bench/bench_explore.py [--n 2000] [--chunk 32] [--repeat 2]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from mlg_solver.analysis.explore import (  # noqa: E402
    DEFAULT_CHUNK, DesignSpace, dask_results, explore, local_cluster, parse_vary, read_table,
)  # fmt: skip
from mlg_solver.analysis.retraction import compute_branch  # noqa: E402
from mlg_solver.gears.params import GearParams  # noqa: E402

RANGES = ("A_X=0.60:0.64", "A_Y=1.34:1.38", "B_s=1.62:1.66", "E_s=0.31:0.35")


def same_rows(a, b) -> bool:
    def key(v):
        return "nan" if isinstance(v, float) and math.isnan(v) else v

    return len(a) == len(b) and all({k: key(v) for k, v in x.items()} == {k: key(v) for k, v in y.items()}
                                    for x, y in zip(a, b))  # fmt: skip


def _cpu():
    return time.process_time()


def on_running_cluster(base, space, out, chunk):
    """Start a 2-worker LocalCluster and load the compiled code on each worker (start-up, timed),
    then run the designs on it: (start-up s, ExploreSummary, CPU s of each worker during the run,
    CPU s of this process, the client and the scheduler, during the run)."""
    from distributed import Client

    t0 = time.perf_counter()
    with local_cluster(2) as cluster, Client(cluster) as client:
        client.run(lambda: compute_branch(GearParams(), math.radians(89.5), math.radians(89.0)))
        t_start = time.perf_counter() - t0
        cpu0, own0 = client.run(_cpu), _cpu()
        s = explore(base, space, [], out, lambda *a: dask_results(*a, scheduler=cluster.scheduler_address), chunk=chunk)
        cpu1, own1 = client.run(_cpu), _cpu()
    return t_start, s, [cpu1[w] - cpu0[w] for w in cpu0], own1 - own0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="designs (default 2000)")
    ap.add_argument("--chunk", type=int, default=DEFAULT_CHUNK, help=f"branches per task (default {DEFAULT_CHUNK})")
    ap.add_argument("--repeat", type=int, default=2, help="runs of each kind, interleaved; the fastest is shown")
    args = ap.parse_args()
    base = GearParams()
    load0 = os.getloadavg()[0]
    compute_branch(base)  # warm-up: loads the compiled code in this process
    t, c = [], []
    for _ in range(9):
        t0, c0 = time.perf_counter(), time.process_time()
        compute_branch(base)
        t.append(time.perf_counter() - t0)
        c.append(time.process_time() - c0)
    t_branch, t_branch_med, c_branch = min(t), statistics.median(t), statistics.median(c)

    space = DesignSpace(tuple(parse_vary(r) for r in RANGES), "lhs", n=args.n, seed=1)
    runs = {"serial": [], "cluster": [], "running": []}  # per repeat, interleaved: the fastest is kept
    identical = True
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            out_s, out_d, out_r = (os.path.join(tmp, f"{n}{k}.parquet") for n in ("serial", "cluster", "running"))
            c0 = time.process_time()
            s = explore(base, space, [], out_s, chunk=args.chunk)
            runs["serial"].append((s.elapsed_s, s, time.process_time() - c0))
            d = explore(base, space, [], out_d, lambda *a: dask_results(*a, workers=2), chunk=args.chunk)
            runs["cluster"].append((d.elapsed_s, d))
            t_start, r, cpu_workers, cpu_client = on_running_cluster(base, space, out_r, args.chunk)
            runs["running"].append((r.elapsed_s, r, t_start, cpu_workers, cpu_client))
            rows = read_table(out_s)
            identical &= same_rows(rows, read_table(out_d)) and same_rows(rows, read_table(out_r))
    _, s, c_serial = min(runs["serial"], key=lambda x: x[0])
    _, d = min(runs["cluster"], key=lambda x: x[0])
    _, r, t_start, cpu_workers, cpu_client = min(runs["running"], key=lambda x: x[0])

    print(f"designs: {args.n} (Latin hypercube over {', '.join(r.split('=')[0] for r in RANGES)}), "
          f"{s.n_branches} branches, status {s.status_counts}; {args.chunk} branches per task; "
          f"the fastest of {args.repeat} interleaved runs of each kind")  # fmt: skip
    print("| run | wall time | per design (wall) | per design (CPU) | ratio |")
    print("|---|---|---|---|---|")
    print(f"| single branch (compute_branch, default gear; best / median of 9) | {t_branch * 1e3:.1f} / "
          f"{t_branch_med * 1e3:.1f} ms | - | {c_branch * 1e3:.1f} ms | 1 |")  # fmt: skip
    print(f"| serial, this process | {s.elapsed_s:.2f} s | {s.elapsed_s / args.n * 1e3:.1f} ms | "
          f"{c_serial / args.n * 1e3:.1f} ms | {c_serial / args.n / c_branch:.2f}x the single branch (CPU) |")  # fmt: skip
    print(f"| LocalCluster(n_workers=2, threads_per_worker=1), start-up included | {d.elapsed_s:.2f} s | "
          f"{d.elapsed_s / args.n * 1e3:.1f} ms | - | speed-up {s.elapsed_s / d.elapsed_s:.2f}x over serial (wall) |")  # fmt: skip
    print(f"| its start-up alone (2 workers started, compiled code loaded) | {t_start:.2f} s | - | - | - |")
    print(f"| the same cluster already running | {r.elapsed_s:.2f} s | {r.elapsed_s / args.n * 1e3:.1f} ms | "
          f"{sum(cpu_workers) / args.n * 1e3:.1f} ms (workers {', '.join(f'{c:.1f}' for c in cpu_workers)} s) | "
          f"speed-up {s.elapsed_s / r.elapsed_s:.2f}x (wall); worker CPU / serial CPU {sum(cpu_workers) / c_serial:.2f}, "
          f"client and scheduler {cpu_client:.2f} s |")  # fmt: skip
    print(f"rows identical (serial vs both cluster runs, every repeat): {identical}; 1-min load average {load0:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after (2 cores; other processes share them)")  # fmt: skip


if __name__ == "__main__":
    main()
