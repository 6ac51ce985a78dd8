"""The executor's MCAP recording (#35; executor/src/recording.rs): one file per task, named
by its start (UTC) and its id, read back with the `mcap` package and checked against the
executor's JSON-lines wire log: its `/wire/...` channels rebuild that task's slice of the log
exactly, `/events` and `/status` carry one `foxglove.Log` per event and status line, and
`/metrics` the metrics of every status that carries them."""

from __future__ import annotations

import json
import re
from pathlib import Path

from harness import Stack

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
                    "rearrange.Metrics" if topic == "/metrics" else "foxglove.Log")
            assert (schema, encoding, message_encoding) == (want, "jsonschema", "json"), topic
        assert {"/events", "/status", "/metrics"} <= set(channels), channels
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
