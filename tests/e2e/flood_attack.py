"""The review's status flood against the shipped secure profile, measured (docs/SECURITY.md;
#34): four viewer sessions (``flooder.py``, another process; two on the router's TLS port,
two on its QUIC port) ask the executor's status as fast as they can during a task,
``--rounds`` floods of a second each; once each is under way an operator session reads the
status, and in the last one it aborts. Each run prints one
JSON line: status reads answered and lost (with how long a lost one took to end), the
abort's latency, the liveliness changes of the executor's and the robot's tokens, whether
the bridge's dead-man fired, how many flood queries reached the executor against how many
were sent, and whether the task's submission is still in the wire log.

    REARRANGE_BIN_DIR=target/debug PYTHONPATH=tests .venv/bin/python tests/e2e/flood_attack.py \\
        --runs 5 [--no-cut]

``--no-cut`` runs the router without the profile's per-client cut of status reads, the
setting the review measured. ``tests/e2e/test_secure.py`` runs it once with the cut and asserts
every part of it; this script repeats it and prints the figures (BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import zenoh  # noqa: E402
from harness import Stack, close_session  # noqa: E402
from rearrange_bridges import protocol as P  # noqa: E402


def without_cut(profile: Path) -> None:
    """The router file less its ``downsampling`` block."""
    f = profile / "router.json5"
    text = f.read_text()
    f.write_text(re.sub(r"\n  downsampling: \[.*?\n  \],\n", "\n", text, flags=re.S))


def run(tmp: Path, seed: int, rounds: int = 10, cut: bool = True, flood_s: float = 1.0) -> dict:
    stack = Stack(tmp, n=10, seed=seed, secure=True, time_scale=1.0)
    if not cut:
        without_cut(stack.profile)
    with stack as s:
        watcher = zenoh.open(P.zenoh_config(connect=[s.py_endpoint],
                                            file=str(s.profile / "operator.json5")))
        changes: list[str] = []
        subs = [watcher.liveliness().declare_subscriber(
            key, lambda sample: changes.append(f"{sample.kind} {sample.key_expr}"))
            for key in (s.keys.executor_alive, s.keys.robot_alive)]
        task = s.task()
        s.submit(task)
        s.wait_status(lambda st: st.get("progress") is not None, 60, "the first goal")
        flood = subprocess.Popen(
            [sys.executable, str(Path(__file__).parent / "flooder.py"), "--connect", s.endpoint,
             "--connect", s.py_endpoint,
             "--zenoh-config", str(s.profile / "viewer.json5"), "--key", s.keys.status_view],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        answered: list[float] = []
        lost: list[float] = []
        flooded, abort, took = 0.0, False, float("nan")
        try:
            assert flood.stdin is not None and flood.stdout is not None
            assert "flooding" in flood.stdout.readline()
            for k in range(rounds):
                # A flood of `flood_s`; once it is under way, the operator's read (the
                # last round: the abort).
                t0 = time.monotonic()
                flood.stdin.write(f"{flood_s}\n")
                flood.stdin.flush()
                assert "under_way" in flood.stdout.readline()
                t1 = time.monotonic()
                if k < rounds - 1:
                    got = [r for r in s.session.get(s.keys.status_view, timeout=5.0,
                                                    payload=P.encode({
                                                        "v": P.VERSION,
                                                        "command_id": uuid.uuid4().hex,
                                                        "command": {"kind": "status"}}))
                           if r.ok is not None]
                    (answered if got else lost).append(round(time.monotonic() - t1, 4))
                else:
                    try:
                        abort = s.command("abort")["accepted"]
                    except TimeoutError:
                        abort = False
                    took = time.monotonic() - t1
                assert "flooded" in flood.stdout.readline()
                flooded += time.monotonic() - t0
            out, _ = flood.communicate(timeout=30)
        finally:
            if flood.poll() is None:
                flood.kill()
            for sub in subs:
                sub.undeclare()
            close_session(watcher)
        sent = json.loads(out.splitlines()[-1])["sent"]
        try:
            final = s.wait_done(task["task_id"], 30)["state"]
        except TimeoutError:
            final = "not ended"
        deadman = "dead-man" in (s.tmp / "bridge.log").read_text()
        router = s.procs["router"].poll()
        entries = s.entries()
    arrived = sum(1 for e in entries if e.get("dir") == "in" and e.get("key") == s.keys.status_view
                  and str((e.get("msg") or {}).get("command_id", "")).startswith("flood-"))
    submitted = any(e.get("dir") == "in" and e.get("key") == s.keys.operator_command
                    and (e.get("msg") or {}).get("command", {}).get("kind") == "submit"
                    for e in entries)
    return {"seed": seed, "cut": cut, "reads_answered": len(answered),
            "reads_lost": len(lost), "lost_ended_after_s": lost,
            "slowest_answer_s": max(answered, default=None), "abort_accepted": abort,
            "abort_s": round(took, 4), "final": final, "liveliness_changes": len(changes),
            "dead_man": deadman, "flood_sent": sum(sent), "flood_reached_executor": arrived,
            "flood_s": round(flooded, 2), "submission_logged": submitted,
            "router_exit": router}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--seed", type=int, default=47)
    ap.add_argument("--no-cut", action="store_true")
    ap.add_argument("--keep", type=Path, help="keep each run's logs in DIR/<k> (default: none)")
    a = ap.parse_args()
    for k in range(a.runs):
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d) if a.keep is None else a.keep / str(k)
            tmp.mkdir(parents=True, exist_ok=True)
            print(json.dumps(run(tmp, a.seed + k, a.rounds, not a.no_cut)), flush=True)


if __name__ == "__main__":
    main()
