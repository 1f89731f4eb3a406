"""Load benchmark of solver_node's equilibrium service over loopback (a script, not a timed test).

Starts solver_node as its own process (resolved as `ros2 run mlg_ros solver_node` resolves it, on
the shipped loopback-only Fast DDS profile, in a random ROS_DOMAIN_ID) and reports, in one run:

1. the ceiling: the in-process solve rate, the node's own service callback called in this process
   on the same requests (no DDS), requests per second, measured before and after the client runs
   (the machine may be shared: the higher one is the ceiling);
2. for 1, 4 and 16 client processes, each keeping ``--window`` requests in flight (``call_async``)
   at distinct strut angles over 5..85 deg: the service rate (all clients together) as a ratio to
   the ceiling, p50 / p99 / max latency (call_async to the response), responses lost (every
   request must get a successful, finite answer: must be 0) and the node's resident memory (RSS
   from /proc) before and after; 10,000 requests per run by default;
3. the delay a slow request adds to a fast one: the latency of a MODE_THETA request sent right
   behind 20 MODE_FORCE requests, against the latency of the same request alone (medians);
4. a longer fuzz: ``--fuzz`` hostile requests (mlg_ros.client.fuzz, seeded) from one client;
   every one answered, none an internal error, the node alive and its memory after.

Goals: no response lost, p99 bounded, memory flat, the slow-behind-fast delay a small fraction of
a slow request's time.

Run:  .venv/bin/python bench/bench_ros_load.py [--requests 10000] [--window 8] [--fuzz 20000]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLIENT_COUNTS = (1, 4, 16)
FORCE_BURST = 20  # MODE_FORCE requests in front of the fast one (the case)


def ros_env(domain: int, log_dir: str) -> dict:
    from mlg_ros.config import loopback_environment

    env = loopback_environment()
    env.update(ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=log_dir, AMENT_PREFIX_PATH=sys.prefix)
    return env


def node_command() -> list[str]:
    """lib/mlg_ros/solver_node in the package prefix, found as ros2run finds it."""
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    from ament_index_python.packages import get_package_prefix

    exe = Path(get_package_prefix("mlg_ros")) / "lib" / "mlg_ros" / "solver_node"
    return [str(exe)]


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return -1


def theta_request(i: int, offset: float):
    """The i-th load request: MODE_THETA at a distinct angle in 5..85 deg (golden-ratio spread)."""
    from mlg_msgs.srv import SolveEquilibrium

    r = SolveEquilibrium.Request()
    r.mode = SolveEquilibrium.Request.MODE_THETA
    r.theta1 = math.radians(5.0 + 80.0 * ((offset + i * 0.6180339887498949) % 1.0))
    return r


def force_request(i: int):
    from mlg_msgs.srv import SolveEquilibrium

    r = SolveEquilibrium.Request(mode=SolveEquilibrium.Request.MODE_FORCE, theta1=math.radians(60.0))
    r.actuator_force = 2.0e5 + 1e3 * (i % 30)  # distinct forces, each with roots on the default gear
    return r


# --- the ceiling ------------------------------------------------------------------------------
def in_process_rate(n: int) -> float:
    """Requests per second through SolverNode's service callback in this process (no DDS)."""
    import rclpy
    from rclpy.context import Context

    from mlg_msgs.srv import SolveEquilibrium
    from mlg_ros.nodes.solver_node import SolverNode

    context = Context()
    rclpy.init(context=context, domain_id=0)
    node = SolverNode(context=context, node_name="bench_ceiling")
    try:
        requests = [theta_request(i, 0.0) for i in range(n)]
        for r in requests[:50]:
            node.answer(r, SolveEquilibrium.Response())
        t0 = time.perf_counter()
        for r in requests:
            assert node.answer(r, SolveEquilibrium.Response()).success
        return n / (time.perf_counter() - t0)
    finally:
        node.destroy_node()
        context.try_shutdown()


# --- the client process -----------------------------------------------------------------------
def client_main(args) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from mlg_msgs.srv import SolveEquilibrium
    from mlg_ros.client.fuzz import hostile_request
    from mlg_ros.nodes.solver_node import SERVICE_QOS

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f"bench_client_{os.getpid()}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = node.create_client(SolveEquilibrium, "solve_equilibrium", qos_profile=SERVICE_QOS)
    out = sys.stdout
    try:
        if not client.wait_for_service(timeout_sec=30.0):
            print(json.dumps({"error": "service not discovered in 30 s"}), file=out, flush=True)
            return 1
        offset = random.Random(args.seed).random()
        fuzz_rng = random.Random(args.seed)

        def make(i):
            return hostile_request(fuzz_rng) if args.kind == "fuzz" else theta_request(i, offset)

        def run(n, make_request, report_every=0):
            latencies, errors = [], []
            state = {"sent": 0}

            def send():
                i = state["sent"]
                if i >= n:
                    return
                state["sent"] = i + 1
                t0 = time.perf_counter()
                client.call_async(make_request(i)).add_done_callback(lambda f, t0=t0: done(f, t0))

            def done(future, t0):
                latencies.append(time.perf_counter() - t0)
                res = future.result()
                if args.kind == "fuzz":
                    if res is None or not res.message or "internal error" in res.message:
                        errors.append(res.message if res is not None else "no response")
                elif res is None or not res.success or not math.isfinite(res.state.actuator_force):
                    errors.append(res.message if res is not None else "no response")
                if report_every and len(latencies) % report_every == 0:
                    print(json.dumps({"progress": len(latencies)}), file=out, flush=True)
                send()

            start = time.time()
            for _ in range(min(args.window, n)):
                send()
            deadline = time.monotonic() + args.timeout
            while len(latencies) < n and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.1)
            return start, time.time(), latencies, errors

        def one(request):
            t0 = time.perf_counter()
            future = client.call_async(request)
            while not future.done():
                executor.spin_once(timeout_sec=0.05)
            return time.perf_counter() - t0, future

        run(args.warmup, lambda i: theta_request(i, offset))  # first round trips, discovery of the response path
        print(json.dumps({"ready": True}), file=out, flush=True)
        if sys.stdin.readline().strip() != "go":  # the parent says go (all clients start together)
            return 1
        if args.kind == "delay":
            alone, behind, burst = [], [], []
            for rep in range(7):
                alone.append(one(theta_request(rep, offset))[0])
                t0 = time.perf_counter()
                slow = [client.call_async(force_request(rep * FORCE_BURST + k)) for k in range(FORCE_BURST)]
                dt, _ = one(theta_request(rep + 100, offset))
                behind.append(dt)
                while not all(f.done() for f in slow):
                    executor.spin_once(timeout_sec=0.05)
                burst.append(time.perf_counter() - t0)
            result = {"alone": alone, "behind": behind, "burst": burst}
        else:
            start, end, lat, errors = run(args.requests, make, args.report_every)
            result = {"start": start, "end": end, "latencies": lat, "errors": errors[:20], "n_errors": len(errors),
                      "n": len(lat), "wanted": args.requests}  # fmt: skip
        print(json.dumps(result), file=out, flush=True)
        return 0
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        context.try_shutdown()


# --- the parent -------------------------------------------------------------------------------
def percentile(values, q):
    s = sorted(values)
    if not s:
        return math.nan
    k = min(len(s) - 1, max(0, math.ceil(q / 100 * len(s)) - 1))
    return s[k]


def run_clients(n_clients, per_client, env, args, node_pid, kind="load", report=False):
    procs = []
    for k in range(n_clients):
        cmd = [sys.executable, __file__, "--client", "--kind", kind, "--requests", str(per_client), "--window",
               str(args.window), "--warmup", str(args.warmup), "--seed", str(k), "--timeout", str(args.timeout),
               "--report-every", "1000" if report else "0"]  # fmt: skip
        procs.append(subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True))
    rss_log = []
    try:
        for p in procs:  # wait (bounded by the clients' own timeouts) until each is warmed up
            msg = json.loads(p.stdout.readline() or "{}")
            if not msg.get("ready"):
                raise RuntimeError(f"client {p.pid} failed to start: {msg}")
        rss_start = rss_kib(node_pid)
        rss_log.append((0, rss_start))
        for p in procs:
            p.stdin.write("go\n")
            p.stdin.flush()
        results = []
        for p in procs:
            while True:
                line = p.stdout.readline()
                if not line:
                    raise RuntimeError(f"client {p.pid} ended without a result")
                msg = json.loads(line)
                if "progress" in msg:
                    rss_log.append((msg["progress"], rss_kib(node_pid)))
                    continue
                results.append(msg)
                break
        for p in procs:
            p.wait(timeout=30)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    if kind == "delay":
        return results[0]
    lat = [x for r in results for x in r["latencies"]]
    return {
        "clients": n_clients,
        "requests": len(lat),
        "lost": sum(r["wanted"] - r["n"] for r in results),
        "errors": sum(r["n_errors"] for r in results),
        "error_samples": [e for r in results for e in r["errors"]][:5],
        "rate": len(lat) / (max(r["end"] for r in results) - min(r["start"] for r in results)),
        "p50_ms": 1e3 * percentile(lat, 50),
        "p99_ms": 1e3 * percentile(lat, 99),
        "max_ms": 1e3 * max(lat),
        "rss_start_kib": rss_start,
        "rss_end_kib": rss_kib(node_pid),
        "rss_log": rss_log,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=10_000, help="requests per load run (split over the clients)")
    ap.add_argument("--window", type=int, default=8, help="requests in flight per client")
    ap.add_argument("--warmup", type=int, default=100, help="requests per client before measuring")
    ap.add_argument("--fuzz", type=int, default=20_000, help="hostile requests of the fuzz run (0: none)")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per client run (then unanswered = lost)")
    ap.add_argument("--ros-args", dest="node_args", nargs=argparse.REMAINDER, default=[],
                    help="the rest is passed to solver_node after --ros-args (e.g. -p executor.slow_workers:=1)")
    ap.add_argument("--client", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--kind", default="load", choices=("load", "delay", "fuzz"), help=argparse.SUPPRESS)
    ap.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--report-every", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.client:
        return client_main(args)

    domain = random.randint(0, 101)
    log_dir = os.environ.get("ROS_LOG_DIR") or str(ROOT / ".ros_log")  # nothing written outside the project
    env = ros_env(domain, log_dir)
    from mlg_ros.config import use_environment

    use_environment(env)  # the ceiling's node in this process: the same profile
    ceilings = [in_process_rate(min(args.requests, 2000))]
    cmd = node_command() + (["--ros-args", *args.node_args] if args.node_args else [])
    node = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    print(f"solver_node: {' '.join(cmd)} (pid {node.pid}), ROS_DOMAIN_ID={domain}, rmw_fastrtps_cpp, "
          f"loopback-only profile; {os.cpu_count()} CPU cores")  # fmt: skip
    print(f"load requests: MODE_THETA at distinct angles in 5..85 deg, {args.requests} per run, window {args.window} "
          f"per client, {args.warmup} warm-up requests per client")  # fmt: skip
    try:
        runs = [run_clients(n, args.requests // n, env, args, node.pid, report=(n == 1)) for n in CLIENT_COUNTS]
        delay = run_clients(1, 0, env, args, node.pid, kind="delay")
        fuzz = run_clients(1, args.fuzz, env, args, node.pid, kind="fuzz") if args.fuzz else None
        alive = node.poll() is None
        ceilings.append(in_process_rate(min(args.requests, 2000)))
        rss_final = rss_kib(node.pid)
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=10)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()
    print()
    ceiling = max(ceilings)
    print(f"ceiling: in-process service callback {ceiling:.1f} requests/s (no DDS; "
          f"{ceilings[0]:.1f} before and {ceilings[1]:.1f} after the client runs)")  # fmt: skip
    print(f"{'clients':>7} {'requests':>9} {'lost':>5} {'errors':>6} {'req/s':>8} {'/ceiling':>8} {'p50 ms':>7} "
          f"{'p99 ms':>7} {'max ms':>7} {'node RSS before -> after':>26}")  # fmt: skip
    for r in runs:
        print(f"{r['clients']:>7} {r['requests']:>9} {r['lost']:>5} {r['errors']:>6} {r['rate']:>8.1f} "
              f"{r['rate'] / ceiling:>8.2f} {r['p50_ms']:>7.2f} {r['p99_ms']:>7.2f} {r['max_ms']:>7.2f} "
              f"{r['rss_start_kib'] / 1024:>12.1f} -> {r['rss_end_kib'] / 1024:.1f} MiB")  # fmt: skip
        for e in r["error_samples"]:
            print(f"        error: {e}")
    single = runs[0]
    log = single["rss_log"]
    print("node RSS during the single-client run (requests done: MiB): "
          + ", ".join(f"{n}: {kib / 1024:.1f}" for n, kib in log))
    growth = (log[-1][1] - log[0][1]) / 1024 if len(log) > 1 else math.nan
    alone, behind = statistics.median(delay["alone"]), statistics.median(delay["behind"])
    burst = statistics.median(delay["burst"])
    print(f"slow before fast: a MODE_THETA request alone {1e3 * alone:.2f} ms, behind {FORCE_BURST} MODE_FORCE "
          f"requests {1e3 * behind:.2f} ms (+{1e3 * (behind - alone):.2f} ms; the {FORCE_BURST} force requests "
          f"took {1e3 * burst:.1f} ms, {1e3 * burst / FORCE_BURST:.2f} ms each); medians of 7")  # fmt: skip
    checks = [
        ("no response lost (1, 4, 16 clients)", all(r["lost"] == 0 for r in runs)),
        ("every load response a finite success", all(r["errors"] == 0 for r in runs)),
        (f"memory flat over {single['requests']} requests (growth {growth:+.1f} MiB < 5 MiB)", growth < 5),
        ("a fast request behind slow ones waits less than half the slow burst", behind - alone < 0.5 * burst),
    ]
    if fuzz is not None:
        print(f"fuzz: {fuzz['requests']} hostile requests, {fuzz['lost']} lost, {fuzz['errors']} internal errors, "
              f"{fuzz['rate']:.0f} req/s, p99 {fuzz['p99_ms']:.2f} ms; node RSS {fuzz['rss_start_kib'] / 1024:.1f} MiB before, "
              f"{rss_final / 1024:.1f} MiB at the end; node alive: {alive}")  # fmt: skip
        checks.append(("fuzz: every hostile request answered, none an internal error, node alive",
                       fuzz["lost"] == 0 and fuzz["errors"] == 0 and alive))  # fmt: skip
    for text, ok in checks:
        print(f"  [{'ok' if ok else 'MISSED'}] {text}")
    return 0 if all(ok for _, ok in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
