"""The HTML replay (#35; ``rearrange_bridges.report``) in a real browser: a task runs on the
mock, its wire log becomes the page, and headless Chromium (``browser.py``) loads it, scrubs
the timeline slider to a moment mid-plan and reads the page's state there from the DOM: the
base where the last pose before that moment put it, every object labelled and where the last
look saw it, the plan ahead as the executor's status gave it, the event of that moment, the
path driven so far. Then play moves the time on and pause holds it. The expectations are
worked out here from the wire log, not by the page's script."""

from __future__ import annotations

import json

from browser import Browser
from harness import Stack
from rearrange_bridges.report import main as write_page


def latest(items: list[tuple[float, object]], t: float):
    before = [v for at, v in items if at <= t]
    return before[-1] if before else None


def test_the_replay_page_scrubs_to_a_time_and_shows_the_run_then(tmp_path):
    with Stack(tmp_path / "stack", n=4, seed=21) as s:
        task = s.task()
        s.submit(task)
        assert s.wait_done(task["task_id"], timeout=120)["state"] == "succeeded"
    page = tmp_path / "replay.html"
    write_page([str(s.log), "-o", str(page)])
    lines = [json.loads(x) for x in s.log.read_text().splitlines()]
    t0 = lines[0]["t"]
    rel = [(e["t"] - t0, e) for e in lines]
    # A moment mid-plan: halfway between the first status whose plan has two actions or more
    # ahead (its first under way) and the line after it.
    k = next(i for i, (_, e) in enumerate(rel) if e["dir"] == "out"
             and e["key"].endswith("executor/status")
             and len((e["msg"].get("plan") or {}).get("actions", [])) >= 2
             and e["msg"].get("current_action"))
    at = (rel[k][0] + rel[k + 1][0]) / 2
    statuses = [(t, e["msg"]) for t, e in rel if e["dir"] == "out"
                and e["key"].endswith("executor/status")]
    looks = [(t, e["msg"]) for t, e in rel if e["dir"] == "in"
             and e["key"].endswith("robot/observe")]
    poses = sorted([(t, m["robot"]) for t, m in looks]
                   + [(t, m["progress"]["robot"]) for t, m in statuses if m.get("progress")],
                   key=lambda p: p[0])
    events = [(t, e["msg"]) for t, e in rel if e["dir"] == "out"
              and e["key"].endswith("executor/events")]
    want_pose, want_look = latest(poses, at), latest(looks, at)
    want_plan = latest(statuses, at)["plan"]
    want_event = latest(events, at)
    assert want_plan and want_look and want_pose and want_event

    b = Browser(tmp_path / "profile")
    try:
        b.open(page.resolve().as_uri())
        b.wait("document.body && document.body.dataset.ready === 'true'", what="the page")
        state = b.eval(f"""(() => {{
            const s = document.getElementById('time');
            s.value = {at!r};
            s.dispatchEvent(new Event('input'));
            const base = document.getElementById('base').dataset;
            const plan = document.getElementById('plan');
            return {{
              slider: parseFloat(s.value),
              base: [parseFloat(base.x), parseFloat(base.y), parseFloat(base.yaw)],
              objects: Array.from(document.querySelectorAll('#objects g.object')).map((g) => ({{
                name: g.dataset.name, seen: g.dataset.seen === 'true',
                label: g.querySelector('text').textContent,
                x: parseFloat(g.dataset.x), y: parseFloat(g.dataset.y)}})),
              plan: plan.dataset.actions, cost: parseFloat(plan.dataset.cost),
              planInfo: document.getElementById('plan-info').textContent,
              now: document.getElementById('now').textContent,
              path: parseInt(document.getElementById('path').dataset.count),
              clock: document.getElementById('clock').textContent,
              playing: document.getElementById('play').textContent,
            }};
        }})()""")
        assert abs(state["slider"] - at) < 1e-9, state
        assert state["clock"].startswith(f"t = {at:.2f} s"), state["clock"]
        assert state["base"] == [want_pose["x"], want_pose["y"], want_pose["yaw"]], state
        assert state["path"] == sum(1 for t, _ in poses if t <= at)
        seen = {o["name"]: o["position"] for o in want_look["objects"]}
        objects = {o["name"]: o for o in state["objects"]}
        assert set(objects) == {g["name"] for g in task["goals"]}, objects
        for name, o in objects.items():
            assert o["label"] == name
            assert o["seen"] == (name in seen), (name, o)
            if name in seen:
                assert [o["x"], o["y"]] == seen[name], (name, o, seen[name])
        assert state["plan"] == " ".join(a["object"] for a in want_plan["actions"]), state
        assert state["cost"] == want_plan["remaining_cost"]
        assert f"remaining cost {want_plan['remaining_cost']:.0f}" in state["planInfo"]
        assert want_event["detail"] in state["now"] and want_event["step"] in state["now"]
        assert state["playing"] == "play", "scrubbing pauses"
        # Play moves the time on from there; pause holds it.
        b.eval("document.getElementById('play').click()")
        moved = b.wait(f"parseFloat(document.getElementById('time').value) > {at} + 0.05"
                       " && document.getElementById('time').value", what="play to move on")
        b.eval("document.getElementById('play').click()")
        held = b.eval("document.getElementById('time').value")
        assert float(held) >= float(moved)
        assert b.eval("document.getElementById('play').textContent") == "play"
        assert b.eval("document.getElementById('time').value") == held
    finally:
        b.close()

