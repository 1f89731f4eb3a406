"""Load benchmark of solver_node's equilibrium service over loopback (a script, not a timed test).

Starts solver_node as its own process (resolved as `ros2 run mlg_ros solver_node` resolves it,
in a random ROS_DOMAIN_ID, discovery on localhost), then runs client processes that each keep
``--window`` requests in flight (``call_async``) and send ``--requests`` requests in total, at
distinct strut angles spread over 5..85 deg (Theta1 given, F_act free). Every response is checked
(success and a finite force). Prints, for one client and for ``--clients`` clients:

  requests per second (wall time over all clients), p50 / p99 / max latency (call_async to the
  response, per request), errors, and the node's resident memory (RSS from /proc) after the
  warm-up, every 1000 requests of the single-client run, and at the end.

Goal: 300 requests/s from one client, p99 < 20 ms, no error, memory flat over 10,000 requests.

Run:  .venv/bin/python bench/bench_ros_load.py [--requests 10000] [--clients 4] [--window 8]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def ros_env(domain: int, log_dir: str) -> dict:
    env = dict(os.environ)
    env.update(RMW_IMPLEMENTATION="rmw_fastrtps_cpp", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=log_dir, AMENT_PREFIX_PATH=sys.prefix)  # fmt: skip
    env.pop("ROS_LOCALHOST_ONLY", None)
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


# --- the client process -----------------------------------------------------------------------
def client_main(args) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from mlg_msgs.srv import SolveEquilibrium

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f"bench_client_{os.getpid()}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = node.create_client(SolveEquilibrium, "solve_equilibrium")
    out = sys.stdout
    try:
        if not client.wait_for_service(timeout_sec=30.0):
            print(json.dumps({"error": "service not discovered in 30 s"}), file=out, flush=True)
            return 1
        rng = random.Random(args.seed)
        golden = 0.6180339887498949
        offset = rng.random()

        def request(i):
            r = SolveEquilibrium.Request()
            r.mode = SolveEquilibrium.Request.MODE_THETA
            r.theta1 = math.radians(5.0 + 80.0 * ((offset + i * golden) % 1.0))
            return r

        def run(n, report_every=0):
            latencies, errors = [], []
            state = {"sent": 0}

            def send():
                i = state["sent"]
                if i >= n:
                    return
                state["sent"] = i + 1
                t0 = time.perf_counter()
                future = client.call_async(request(i))
                future.add_done_callback(lambda f, t0=t0: done(f, t0))

            def done(future, t0):
                latencies.append(time.perf_counter() - t0)
                res = future.result()
                if res is None or not res.success or not math.isfinite(res.state.actuator_force):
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

        run(args.warmup)  # first round trips, discovery of the response path
        print(json.dumps({"ready": True}), file=out, flush=True)
        line = sys.stdin.readline()  # the parent says go (all clients start together)
        if line.strip() != "go":
            return 1
        start, end, lat, errors = run(args.requests, args.report_every)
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


def run_clients(n_clients, per_client, env, args, node_pid, rss_log):
    procs = []
    for k in range(n_clients):
        cmd = [sys.executable, __file__, "--client", "--requests", str(per_client), "--window", str(args.window),
               "--warmup", str(args.warmup), "--seed", str(k), "--timeout", str(args.timeout),
               "--report-every", "1000" if n_clients == 1 else "0"]  # fmt: skip
        procs.append(subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True))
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
    lat = [x for r in results for x in r["latencies"]]
    start = min(r["start"] for r in results)
    end = max(r["end"] for r in results)
    return {
        "clients": n_clients,
        "requests": len(lat),
        "wanted": sum(r["wanted"] for r in results),
        "errors": sum(r["n_errors"] for r in results) + sum(r["wanted"] - r["n"] for r in results),
        "error_samples": [e for r in results for e in r["errors"]][:5],
        "rate": len(lat) / (end - start),
        "p50_ms": 1e3 * percentile(lat, 50),
        "p99_ms": 1e3 * percentile(lat, 99),
        "max_ms": 1e3 * max(lat),
        "rss_start_kib": rss_start,
        "rss_end_kib": rss_kib(node_pid),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=10_000, help="requests per run (split over the clients)")
    ap.add_argument("--clients", type=int, default=4, help="client processes of the second run")
    ap.add_argument("--window", type=int, default=4, help="requests in flight per client")
    ap.add_argument("--warmup", type=int, default=200, help="requests per client before measuring")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds per client run (then unanswered = errors)")
    ap.add_argument("--client", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--report-every", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.client:
        return client_main(args)

    domain = random.randint(0, 101)
    log_dir = os.environ.get("ROS_LOG_DIR") or str(ROOT / ".ros_log")  # nothing written outside the project
    env = ros_env(domain, log_dir)
    cmd = node_command()
    node = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    print(f"solver_node: {' '.join(cmd)} (pid {node.pid}), ROS_DOMAIN_ID={domain}, rmw_fastrtps_cpp, localhost")
    print(f"requests: Theta1 given at distinct angles in 5..85 deg, window {args.window} per client, "
          f"{args.warmup} warm-up requests per client; {os.cpu_count()} CPU cores")
    rss_log = []
    try:
        runs = [run_clients(1, args.requests, env, args, node.pid, rss_log)]
        if args.clients > 1:
            runs.append(run_clients(args.clients, args.requests // args.clients, env, args, node.pid, []))
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=10)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()
    print()
    print(f"{'clients':>7} {'requests':>9} {'errors':>6} {'req/s':>8} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} "
          f"{'node RSS start -> end':>24}")  # fmt: skip
    for r in runs:
        print(f"{r['clients']:>7} {r['requests']:>9} {r['errors']:>6} {r['rate']:>8.1f} {r['p50_ms']:>7.2f} "
              f"{r['p99_ms']:>7.2f} {r['max_ms']:>7.2f} {r['rss_start_kib'] / 1024:>10.1f} -> "
              f"{r['rss_end_kib'] / 1024:.1f} MiB")  # fmt: skip
        for e in r["error_samples"]:
            print(f"        error: {e}")
    print()
    print("node RSS during the single-client run (requests done: MiB): "
          + ", ".join(f"{n}: {kib / 1024:.1f}" for n, kib in rss_log))
    growth = (rss_log[-1][1] - rss_log[0][1]) / 1024 if len(rss_log) > 1 else math.nan
    single = runs[0]
    checks = [
        ("300 requests/s from one client", single["rate"] >= 300),
        ("p99 under 20 ms (one client)", single["p99_ms"] < 20),
        ("no error", all(r["errors"] == 0 for r in runs)),
        (f"memory flat over {single['requests']} requests (growth {growth:+.1f} MiB < 5 MiB)", growth < 5),
    ]
    for text, ok in checks:
        print(f"  [{'ok' if ok else 'MISSED'}] {text}")
    return 0 if all(ok for _, ok in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
