"""A rogue planner service for the end-to-end tests: it serves `planner/request` (and holds
the planner's liveliness token) but every answer is wrong in the way `--mode` says. Any
process on the network can answer that key; the executor must refuse what it gets.

Modes: unknown_object, overlap, off_table, other_problem, nan (a reply that is not JSON),
endless (a valid-looking wrong plan, repeated 2000 times per query), no_plan.
"""

from __future__ import annotations

import argparse
import json

import zenoh
from rearrange_bridges import lifecycle
from rearrange_bridges import protocol as P


def answer(req: dict, mode: str) -> list[bytes]:
    prob = req["problem"]
    start, goal = prob["start"], prob["goal"]
    acts = [{"object": i, "pick": s, "place": g} for i, (s, g) in enumerate(zip(start, goal,
                                                                               strict=True))]
    if mode == "unknown_object":
        acts[0] = {**acts[0], "object": 99}
    elif mode == "overlap":
        acts = [{**a, "place": goal[0]} for a in acts]
    elif mode in ("off_table", "endless"):
        acts[0] = {**acts[0], "place": [1e9, 1e9]}
    elif mode == "other_problem":
        acts = [{**a, "pick": [a["pick"][0] + 7.0, a["pick"][1]]} for a in acts]
    if mode == "nan":
        return [b'{"v": 2, "request_id": "' + req["request_id"].encode() + b'", "result": NaN}']
    if mode == "no_plan":
        result: dict = {"status": "error", "kind": "no_plan", "message": "rogue: no plan"}
    else:
        result = {"status": "solved",
                  "plan": {"algorithm": "rogue", "cost": 1.0, "actions": acts, "stats": {}}}
    reply = {"v": P.VERSION, "request_id": req["request_id"], "header": P.header(P.TABLE_FRAME),
             "result": result}
    return [P.encode(reply)] * (2000 if mode == "endless" else 1)


def main() -> None:
    lifecycle.hold_stop_signals()  # before zenoh starts a thread: see rearrange_bridges.lifecycle
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", required=True)
    ap.add_argument("--robot-id", required=True)
    ap.add_argument("--connect", required=True)
    a = ap.parse_args()
    keys = P.Keys(a.robot_id)
    s = zenoh.open(P.zenoh_config(connect=[a.connect]))
    def on_query(q) -> None:
        req = json.loads(P.payload(q))
        for r in answer(req, a.mode):
            q.reply(q.key_expr, r, encoding=zenoh.Encoding.APPLICATION_JSON)
        print(f"rogue planner: answered {req['request_id']} ({a.mode})", flush=True)

    _q = s.declare_queryable(keys.plan_request, on_query)
    _t = s.liveliness().declare_token(P.Keys.token(keys.planner_alive, s))
    lifecycle.serve_until_stopped(s.close, "rogue planner")


if __name__ == "__main__":
    main()
