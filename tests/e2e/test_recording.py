"""The executor's MCAP recording (#35; executor/src/recording.rs): one file per task, named
by its start (UTC) and its id, read back with the `mcap` package and checked against the
executor's JSON-lines wire log: its `/wire/...` channels rebuild that task's slice of the log
exactly, `/events` and `/status` carry one `foxglove.Log` per event and status line,
`/metrics` the metrics of every status that carries them, and the scene topics and `/tf` draw
what the wire says: the table, the goals, each look's objects by name, the base and the arm's
target, the executor's belief and the plan ahead with its remaining cost."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

from foxglove_ws import FoxgloveClient
from harness import BIN, ROOT, TABLE, Stack, free_port

TERMINAL = {"succeeded", "failed", "aborted"}


def task_slice(log: Path, task_id: str) -> list[str]:
    """The log's lines from the task's `submit` to its terminal status, both included."""
    lines = log.read_text().splitlines()
    first = next(i for i, line in enumerate(lines)
                 if (e := json.loads(line))["dir"] == "in"
                 and e["key"].endswith("executor/command")
                 and (e["msg"] or {}).get("command", {}).get("kind") == "submit"
                 and e["msg"]["command"]["task"]["task_id"] == task_id)
    last = next(i for i, line in enumerate(lines) if i > first
                and (e := json.loads(line))["dir"] == "out"
                and e["key"].endswith("executor/status")
                and e["msg"].get("task_id") == task_id and e["msg"]["state"] in TERMINAL)
    return lines[first:last + 1]


def read_mcap(path: Path) -> tuple[dict, list[tuple[str, bytes]]]:
    """The channels (topic -> (schema name, schema encoding, message encoding)) and every
    message (topic, data) in file order."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, f"{path} has no summary (not finished)"
        channels = {c.topic: (summary.schemas[c.schema_id].name,
                              summary.schemas[c.schema_id].encoding, c.message_encoding)
                    for c in summary.channels.values()}
        messages = [(channel.topic, message.data)
                    for _, channel, message in reader.iter_messages(log_time_order=False)]
    return channels, messages


def test_each_task_is_recorded_to_an_mcap_that_rebuilds_its_slice_of_the_wire_log(tmp_path):
    with Stack(tmp_path, n=4, seed=8) as s:
        first = s.task()
        s.submit(first)
        assert s.wait_done(first["task_id"], timeout=120)["state"] == "succeeded"
        # A second task (the objects are at their goals already): a file of its own.
        second = s.task()
        s.submit(second)
        assert s.wait_done(second["task_id"], timeout=60)["state"] == "succeeded"
    files = sorted(s.recordings.glob("*.mcap"))
    assert [re.sub(r"^\d{8}T\d{6}Z-", "", f.name) for f in files] == \
        ["task-1.mcap", "task-2.mcap"], files
    for f, task in zip(files, (first, second), strict=True):
        channels, messages = read_mcap(f)
        wire = [(t, d) for t, d in messages if t.startswith("/wire/")]
        expected = task_slice(s.log, task["task_id"])
        # The task's slice of the log, exactly, in the log's order.
        assert [d.decode() for _, d in wire] == expected, f
        for topic, data in wire:
            e = json.loads(data)
            assert topic == f"/wire/{e['dir']}/{e['key']}"
        for topic, (schema, encoding, message_encoding) in channels.items():
            want = ("rearrange.WireLogLine" if topic.startswith("/wire/") else
                    "rearrange.Metrics" if topic == "/metrics" else
                    "foxglove.SceneUpdate" if topic.startswith("/scene/") else
                    "foxglove.FrameTransforms" if topic == "/tf" else "foxglove.Log")
            assert (schema, encoding, message_encoding) == (want, "jsonschema", "json"), topic
        assert {"/events", "/status", "/metrics", "/tf", "/scene/table", "/scene/goals",
                "/scene/observed", "/scene/believed", "/scene/plan"} <= set(channels), channels
        # The metrics of every status that carries them, in order: the last is the task's
        # final account (its time by step kind, the executed cost).
        statuses = [json.loads(x)["msg"] for x in expected]
        statuses = [m for m, x in zip(statuses, expected, strict=True)
                    if json.loads(x)["dir"] == "out" and json.loads(x)["key"].endswith(
                        "executor/status") and m.get("metrics")]
        metrics = [json.loads(d) for t, d in messages if t == "/metrics"]
        assert metrics == [m["metrics"] for m in statuses] and metrics, (len(metrics),
                                                                          len(statuses))
        assert metrics[-1]["elapsed_s"] >= metrics[0]["elapsed_s"]
        # One Foxglove log per outgoing event and status line, readable text at its level.
        for topic, tail in (("/events", "executor/events"), ("/status", "executor/status")):
            lines = [json.loads(x) for x in expected]
            mine = [e for e in lines if e["dir"] == "out" and e["key"].endswith(tail)]
            logs = [json.loads(d) for t, d in messages if t == topic]
            assert len(logs) == len(mine) > 0, (topic, len(logs), len(mine))
            for log, e in zip(logs, mine, strict=True):
                assert log["level"] in (2, 4) and log["name"] == "executor"
                assert log["timestamp"]["sec"] == int(e["wall"])
                if topic == "/events":
                    assert log["message"].startswith(e["msg"]["step"]), log
                    assert e["msg"]["detail"] in log["message"]
                else:
                    assert log["message"].startswith(e["msg"]["state"]), log
        assert any(json.loads(d)["message"].startswith("task succeeded")
                   for t, d in messages if t == "/events")


def entities(messages: list[tuple[str, bytes]], topic: str) -> list[dict]:
    """Each scene update on ``topic``: its one entity, or ``{"deleted": id}``."""
    out = []
    for t, d in messages:
        if t == topic:
            u = json.loads(d)
            out += u["entities"] + [{"deleted": x["id"]} for x in u["deletions"]]
    return out


def labelled(entity: dict) -> dict[str, tuple[float, float]]:
    """Name -> (x, y) of an entity's objects: each cylinder and the label above it."""
    assert len(entity["cylinders"]) == len(entity["texts"]), entity
    return {tx["text"]: (c["pose"]["position"]["x"], c["pose"]["position"]["y"])
            for c, tx in zip(entity["cylinders"], entity["texts"], strict=True)}


def close(a, b, tol=1e-9) -> bool:
    return all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


def test_the_recording_draws_the_scene_the_wire_describes(tmp_path):
    with Stack(tmp_path, n=5, seed=9) as s:
        task = s.task()
        s.submit(task)
        assert s.wait_done(task["task_id"], timeout=120)["state"] == "succeeded"
    (f,) = sorted(s.recordings.glob("*.mcap"))
    _, messages = read_mcap(f)
    lines = [json.loads(x) for x in task_slice(s.log, task["task_id"])]
    # The table, once, its size and height the executor's.
    (table,) = entities(messages, "/scene/table")
    (cube,) = table["cubes"]
    assert close((cube["size"]["x"], cube["size"]["y"]), (TABLE.width, TABLE.depth))
    assert abs(cube["pose"]["position"]["z"] + cube["size"]["z"] / 2 - TABLE.height) < 1e-9
    # The goals, named, where the task puts them.
    (goals,) = entities(messages, "/scene/goals")
    want = {g["name"]: tuple(g["position"]) for g in task["goals"]}
    got = labelled(goals)
    assert got.keys() == want.keys() and all(close(got[k], want[k]) for k in want), got
    # Each look's objects by name where the look saw them, and the base where it was.
    looks = [e["msg"] for e in lines if e["dir"] == "in" and e["key"].endswith("robot/observe")]
    observed = entities(messages, "/scene/observed")
    assert len(observed) == len(looks) > 0
    for ent, look in zip(observed, looks, strict=True):
        seen = {o["name"]: tuple(o["position"]) for o in look["objects"]}
        got = labelled(ent)
        assert got.keys() == seen.keys() and all(close(got[k], seen[k]) for k in seen)
    tfs = [tf for t, d in messages if t == "/tf" for tf in json.loads(d)["transforms"]]
    bases = [tf["translation"] for tf in tfs if tf["child_frame_id"] == "base_link"]
    statuses = [e["msg"] for e in lines if e["dir"] == "out"
                and e["key"].endswith("executor/status")]
    fed = [m["progress"]["robot"] for m in statuses if m.get("progress")]
    assert len(bases) == len(looks) + len(fed)
    assert close((bases[0]["x"], bases[0]["y"]), (looks[0]["robot"]["x"], looks[0]["robot"]["y"]))
    # The arm's target at each pick and place goal's position.
    arm = [e["msg"]["command"]["position"] for e in lines if e["dir"] == "out"
           and e["key"].endswith("robot/action/goal")
           and e["msg"]["command"]["kind"] in ("pick", "place")]
    targets = [tf["translation"] for tf in tfs if tf["child_frame_id"] == "arm_target"]
    assert len(targets) == len(arm) >= 2 * 1
    assert all(close((t["x"], t["y"]), p) for t, p in zip(targets, arm, strict=True))
    # The plan ahead: the status's, drawn when it changes, its first action the one under
    # way, its remaining cost falling as the actions are done, and cleared at the end.
    ahead = [m for m in statuses if m.get("plan")]
    assert ahead, "no status carried the plan ahead"
    for m in ahead:
        if m.get("current_action"):
            a, c = m["plan"]["actions"][0], m["current_action"]
            assert (a["object"], a["pick"], a["place"]) == (c["object"], c["pick"], c["place"])
        assert {o["name"] for o in m["believed"]} == set(want)
    drawn = entities(messages, "/scene/plan")
    assert drawn[-1] == {"deleted": "plan"}, drawn[-1]
    plans = [d for d in drawn if "deleted" not in d]
    meta = [{kv["key"]: kv["value"] for kv in d["metadata"]} for d in plans]
    distinct = []
    for m in ahead:
        if not distinct or distinct[-1] != m["plan"]:
            distinct.append(m["plan"])
    assert [float(x["remaining_cost"]) for x in meta] == \
        [p["remaining_cost"] for p in distinct]
    for d, p in zip(plans, distinct, strict=True):
        points = [(q["x"], q["y"]) for q in d["lines"][0]["points"]]
        assert points == [tuple(x) for a in p["actions"] for x in (a["pick"], a["place"])]
    by_plan: dict[int, list[float]] = {}
    for p in distinct:
        by_plan.setdefault(p["plan_id"], []).append(p["remaining_cost"])
    for costs in by_plan.values():
        assert all(b < a for a, b in zip(costs, costs[1:], strict=False)), by_plan
    believed = entities(messages, "/scene/believed")
    assert believed[-1] == {"deleted": "believed"} and len(believed) >= 2


def test_the_live_view_streams_the_recording_s_channels_to_a_foxglove_client(tmp_path):
    """The executor's Foxglove WebSocket (`[live] listen`): a client is told the server and
    its channels, gets the table drawn before it came, subscribes to each channel as it is
    advertised and receives the run as the recording has it. During the first task it joins
    channels as they appear (their first messages come before it can ask for them); the
    second task it gets exactly as its MCAP file holds it: every event and status, in order."""
    port = free_port()
    with Stack(tmp_path, n=3, seed=12, live=f"127.0.0.1:{port}") as s:
        c = FoxgloveClient("127.0.0.1", port)
        try:
            assert c.headers.get("sec-websocket-protocol") == "foxglove.websocket.v1"
            assert c.json()["op"] == "serverInfo"
            topics: dict[int, str] = {}

            def subscribe(ad: dict) -> None:
                subs = []
                for ch in ad["channels"]:
                    sub = len(topics) + 1
                    topics[sub] = ch["topic"]
                    subs.append({"id": sub, "channelId": ch["id"]})
                c.send({"op": "subscribe", "subscriptions": subs})

            def run(task: dict) -> dict[str, list[dict]]:
                """What the client gets from the task's submit to its terminal status."""
                got: dict[str, list[dict]] = {}
                s.submit(task)
                while not any(m["message"].startswith(("succeeded", "failed", "aborted"))
                              for m in got.get("/status", [])):
                    m = c.recv()
                    if isinstance(m, str):
                        if (msg := json.loads(m))["op"] == "advertise":
                            subscribe(msg)
                        continue
                    sub, _, payload = FoxgloveClient.data(m)
                    got.setdefault(topics[sub], []).append(payload)
                return got

            first = c.json()
            assert first["op"] == "advertise"
            assert {ch["topic"] for ch in first["channels"]} == {"/scene/table"}
            subscribe(first)
            tasks = [s.task(), s.task()]
            live = [run(task) for task in tasks]
        finally:
            c.close()
    files = sorted(s.recordings.glob("*.mcap"))
    assert len(files) == 2
    recorded = [read_mcap(f)[1] for f in files]
    # The table the view drew before the client came, as the file drew it.
    (table,) = live[0]["/scene/table"]
    (drawn,) = [json.loads(d) for t, d in recorded[0] if t == "/scene/table"]
    assert table["entities"][0]["cubes"] == drawn["entities"][0]["cubes"]
    for topic in ("/events", "/status"):
        want = [json.loads(d) for t, d in recorded[1] if t == topic]
        assert live[1][topic] == want and want, topic
        # The first task: a run of its record, from about when the client subscribed.
        first_task = [json.loads(d) for t, d in recorded[0] if t == topic]
        i = first_task.index(live[0][topic][0])
        assert first_task[i:] == live[0][topic], topic


def test_under_the_secure_profile_the_live_view_is_never_off_loopback(tmp_path):
    cfg = tmp_path / "executor.toml"
    cfg.write_text(f"""robot_id = "r"
journal = ""
[zenoh]
config_file = "{ROOT / 'config' / 'secure' / 'executor.json5'}"
[live]
listen = "0.0.0.0:{free_port()}"
allow_remote = true
""")
    p = subprocess.run([str(BIN / "executor"), "--config", str(cfg)], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode != 0, p.stderr
    assert "secure profile" in p.stderr and "ssh -L" in p.stderr, p.stderr
