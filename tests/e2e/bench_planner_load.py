"""Plan-reply latency of the planner service under concurrent clients (scripts/
bench-planner-load.sh; figures in BENCHMARKS.md). A router (the `router` binary) on a private
socket, S `planner serve` processes on it (`--workers` each, default one per core), and C
client threads that each send R plan requests one after the other (a generated 15-object
mobile instance, STRAP, budget B) and time each reply from send to answer. Readiness by the
services' liveliness tokens; every wait bounded.

    python tests/e2e/bench_planner_load.py --clients 1 4 16 64 --services 1 2 3 --rounds 4

Clients ``--route choose`` (the default) are the executor's own planner adapter
(``executor/examples/plan_clients.rs``): each request goes to the least loaded live service,
as an executor's does. ``--route shared`` are Python threads asking the shared key, where
zenoh's best matching picks one service for all. Each row says how the replies spread over
the services (the plan's ``stats.service``).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import zenoh

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bridges"))
from harness import BIN, end_processes, wait_until  # noqa: E402
from rearrange_bridges import protocol as P  # noqa: E402


def percentile(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, math.ceil(q * len(s)) - 1))]


def row(services: int, clients: int, budget: float, route: str, latencies: list[float],
        failures: list[str], by_service: dict[str, int]) -> dict:
    return {"services": services, "clients": clients, "budget_s": budget, "route": route,
            "replies": len(latencies), "failures": len(failures),
            "p50_s": percentile(latencies, 0.5) if latencies else None,
            "p95_s": percentile(latencies, 0.95) if latencies else None,
            "max_s": max(latencies) if latencies else None,
            # Replies per service, busiest first.
            "spread": sorted(by_service.values(), reverse=True)}


def run(services: int, clients: int, rounds: int, budget: float, workers: int | None,
        problem: dict, tmp: Path, route: str) -> dict:
    robot = "load-" + uuid.uuid4().hex[:6]
    keys = P.Keys(robot)
    endpoint = f"unixsock-stream/{tmp / (robot + '.sock')}"
    router_log = tmp / f"{robot}-router.log"
    procs = [subprocess.Popen([str(BIN / "router"), "--listen", endpoint, "--id", robot],
                              stdout=open(router_log, "w"), stderr=subprocess.STDOUT)]
    session = None
    try:
        wait_until(lambda: " up on " in router_log.read_text(), 30, "the router to listen")
        deadline = time.monotonic() + 30
        extra = [] if workers is None else ["--workers", str(workers)]
        for k in range(services):
            procs.append(subprocess.Popen(
                [str(BIN / "planner"), "serve", "--robot-id", robot, "--connect", endpoint,
                 "--name", f"svc-{k}", *extra],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        session = zenoh.open(P.zenoh_config(connect=[endpoint]))
        while True:
            alive = list(session.liveliness().get(keys.planner_alive, timeout=1.0))
            if len(alive) >= services:
                break
            if time.monotonic() > deadline:
                raise RuntimeError(f"{len(alive)} of {services} services came up")
        latencies: list[float] = []
        failures: list[str] = []
        by_service: dict[str, int] = {}
        lock = threading.Lock()
        if route == "choose":
            inst = tmp / f"{robot}-problem.json"
            inst.write_text(json.dumps(problem))
            out = subprocess.run(
                [str(BIN / "examples" / "plan_clients"), "--connect", endpoint,
                 "--robot-id", robot, "--problem", str(inst), "--clients", str(clients),
                 "--rounds", str(rounds), "--budget", str(budget), "--services",
                 str(services)], capture_output=True, text=True,
                timeout=rounds * (budget + 35.0) + 60)
            if out.returncode != 0:
                raise RuntimeError(f"plan_clients: {out.stderr.strip()}")
            for line in out.stdout.splitlines():
                r = json.loads(line)
                if r["error"] is not None:
                    failures.append(f"c{r['client']}-r{r['round']}: {r['error']}")
                else:
                    latencies.append(r["latency_s"])
                    by_service[r["service"]] = by_service.get(r["service"], 0) + 1
            return row(services, clients, budget, route, latencies, failures, by_service)

        def client(c: int) -> None:
            for r in range(rounds):
                req = {"v": P.VERSION, "request_id": f"c{c}-r{r}",
                       "header": P.header("table"), "problem": problem, "algorithm": "strap",
                       "timeout_s": budget, "seed": c * 1000 + r}
                t0 = time.monotonic()
                replies = session.get(keys.plan_request, payload=P.encode(req),
                                      timeout=budget + 30.0)
                got = None
                for reply in replies:
                    if reply.ok is not None:
                        got = P.decode("plan_reply", bytes(reply.ok.payload.to_bytes()))
                        break
                dt = time.monotonic() - t0
                with lock:
                    if got is None or got["result"]["status"] != "solved":
                        failures.append(f"{req['request_id']}: {got}")
                    else:
                        latencies.append(dt)
                        svc = got["result"]["plan"]["stats"].get("service", "?")
                        by_service[svc] = by_service.get(svc, 0) + 1

        threads = [threading.Thread(target=client, args=(c,)) for c in range(clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=rounds * (budget + 35.0) + 60)
        return row(services, clients, budget, route, latencies, failures, by_service)
    finally:
        if session is not None:
            session.close()
        end_processes(procs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, nargs="+", default=[1, 4, 16, 64])
    ap.add_argument("--services", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--rounds", type=int, default=4, help="requests per client")
    ap.add_argument("--budget", type=float, default=0.5, help="each request's timeout_s")
    ap.add_argument("--workers", type=int, default=None, help="per service (default: cores)")
    ap.add_argument("--objects", type=int, default=15)
    ap.add_argument("--route", nargs="+", default=["choose"], choices=["choose", "shared"],
                    help="how clients pick a service (module docs); several: one run each")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        inst = Path(d) / "instance.json"
        subprocess.run([str(BIN / "planner"), "generate", "--objects", str(args.objects),
                        "--density", "0.3", "--robot", "mobile", "--seed", "1",
                        "--output", str(inst)], check=True)
        problem = json.loads(inst.read_text())
        rows = []
        for route in args.route:
            for s in args.services:
                for c in args.clients:
                    r = run(s, c, args.rounds, args.budget, args.workers, problem, Path(d),
                            route)
                    rows.append(r)
                    print(json.dumps(r), flush=True)
    print("| route | services | clients | replies | failures | p50 (s) | p95 (s) | max (s) "
          "| p95 / budget | replies per service |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        spread = " / ".join(map(str, r["spread"]))
        if r["p95_s"] is None:
            print(f"| {r['route']} | {r['services']} | {r['clients']} | 0 | {r['failures']} "
                  f"| - | - | - | - | - |")
            continue
        print(f"| {r['route']} | {r['services']} | {r['clients']} | {r['replies']} "
              f"| {r['failures']} | {r['p50_s']:.3f} | {r['p95_s']:.3f} | {r['max_s']:.3f} "
              f"| {r['p95_s'] / r['budget_s']:.2f} | {spread} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
