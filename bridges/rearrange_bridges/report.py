"""A self-contained HTML replay of a run from the executor's wire log (JSON lines): the
table, every object labelled by name where each look saw it, the goals, the base with its
heading and the path it has driven so far, the arm's target while an arm goal runs, the
executor's belief and the plan still ahead (from its status: ``plan`` and ``believed``),
and the events as text, under a timeline slider with play and pause.

``python -m rearrange_bridges.report LOG -o out/replay.html [--goals task.json]``

The page is one file: the run's streams as JSON in a ``<script type="application/json">``,
drawn into an SVG by a small script at the time the slider says. World-to-page coordinates
are worked out here, once (``world.Table``); the script only picks, for a time, the latest
entry of each stream at or before it. Every drawn element carries its world values as
``data-`` attributes (``#base``: ``data-x``, ``data-y``, ``data-yaw``; each ``g.object``:
``data-name``, ``data-x``, ``data-y``, ``data-seen``; ``#plan``: ``data-actions``,
``data-cost``), so a browser test can read the state at a time from the DOM
(``tests/e2e/test_replay_page.py``).
"""

from __future__ import annotations

import argparse
import html
import json
import math
from pathlib import Path

from .world import Table

SCALE = 400  # pixels per metre
PAD = 0.55  # metres around the table


class _Page:
    """World metres to page pixels: the table frame, `PAD` around it, y up."""

    def __init__(self, table: Table) -> None:
        self.table = table
        self.w = (table.width + 2 * PAD) * SCALE
        self.h = (table.depth + 2 * PAD) * SCALE

    def px(self, p) -> list[float]:
        x, y = self.table.to_table((p[0], p[1]))
        return [round((x + PAD) * SCALE, 2), round(self.h - (y + PAD) * SCALE, 2)]

    def heading(self, yaw: float) -> float:
        """A world yaw as the page's angle (degrees, clockwise: y points down)."""
        return round(-math.degrees(yaw - self.table.yaw), 3)


def streams(entries: list[dict], page: _Page) -> dict:
    """The run as time-ordered streams, times in seconds from the log's first line."""
    t0 = entries[0]["t"]
    looks, bases, arms, plans, believed, events = [], [], [], [], [], []
    goals: dict[str, list[float]] = {}
    open_arm: dict[int, dict] = {}
    last_plan: object = None
    last_belief: object = None

    def base(t: float, p: dict) -> None:
        bases.append({"t": t, "x": p["x"], "y": p["y"], "yaw": p["yaw"],
                      "px": page.px((p["x"], p["y"])), "deg": page.heading(p["yaw"])})

    for n, e in enumerate(entries, 1):
        try:
            m, key, t = e.get("msg"), e["key"], round(e["t"] - t0, 4)
            if not isinstance(m, dict):  # kept as its size and hash, or a count of refusals
                continue
            if e["dir"] == "in" and key.endswith("executor/command"):
                c = m.get("command", {})
                if c.get("kind") == "submit" and not goals:
                    goals = {g["name"]: g["position"] for g in c["task"]["goals"]}
            elif e["dir"] == "in" and key.endswith("robot/observe"):
                looks.append({"t": t, "objects": {o["name"]: {"at": o["position"],
                                                              "px": page.px(o["position"])}
                                                  for o in m["objects"]}})
                base(t, m["robot"])
            elif e["dir"] == "out" and key.endswith("robot/action/goal"):
                c = m["command"]
                if c["kind"] in ("pick", "place"):
                    arm = {"t": t, "end": None, "kind": c["kind"], "object": c["object"],
                           "at": c["position"], "px": page.px(c["position"])}
                    arms.append(arm)
                    open_arm[m["goal_id"]] = arm
            elif e["dir"] == "in" and key.endswith("robot/action/result"):
                if (ended := open_arm.pop(m.get("goal_id", -1), None)) is not None:
                    ended["end"] = t
            elif e["dir"] == "out" and key.endswith("executor/status"):
                if m.get("progress"):
                    base(t, m["progress"]["robot"])
                if m.get("plan") != last_plan:
                    last_plan = m.get("plan")
                    p = m.get("plan")
                    plans.append({"t": t, "plan": None if p is None else {
                        "id": p["plan_id"], "cost": p["remaining_cost"],
                        "actions": [{"object": a["object"], "pick": page.px(a["pick"]),
                                     "place": page.px(a["place"])} for a in p["actions"]]}})
                if m.get("believed") != last_belief:
                    last_belief = m.get("believed")
                    b = m.get("believed")
                    believed.append({"t": t, "objects": None if b is None else {
                        o["name"]: page.px(o["position"]) for o in b}})
            elif e["dir"] == "out" and key.endswith("executor/events"):
                ph = m["phase"]
                phase = ph["phase"] + (f" ({ph['reason']})" if "reason" in ph else "")
                events.append({"t": t, "step": m["step"], "phase": phase,
                               "object": m.get("object") or "", "detail": m["detail"],
                               "failed": ph["phase"] == "failed"})
        except (KeyError, TypeError, IndexError, AttributeError) as err:
            raise ValueError(f"line {n} ({e.get('key')}): not the message its key carries "
                             f"({type(err).__name__}: {err})") from None
    if not looks:
        raise ValueError("the log holds no observations")
    return {"end": round(entries[-1]["t"] - t0, 4), "looks": looks, "bases": bases,
            "arms": arms, "plans": plans, "believed": believed, "events": events,
            "goals": {n: {"at": p, "px": page.px(p)} for n, p in goals.items()},
            "names": sorted({n for look in looks for n in look["objects"]} | set(goals))}


SCRIPT = r"""
const D = JSON.parse(document.getElementById('data').textContent);
const NS = 'http://www.w3.org/2000/svg';
const $ = (id) => document.getElementById(id);
// The latest entry of a time-ordered stream at or before t (null before the first).
function latest(s, t) {
  let lo = 0, hi = s.length;
  while (lo < hi) { const mid = (lo + hi) >> 1; if (s[mid].t <= t) lo = mid + 1; else hi = mid; }
  return lo > 0 ? s[lo - 1] : null;
}
function el(tag, attrs, parent) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}
const objects = {};
for (const name of D.names) {
  const g = el('g', {'class': 'object', 'data-name': name}, $('objects'));
  el('circle', {r: D.radius_px, fill: '#4a78c2', stroke: '#223'}, g);
  const label = el('text', {y: -D.radius_px - 4, 'text-anchor': 'middle', 'font-size': 12}, g);
  label.textContent = name;
  objects[name] = g;
}
const believed = {};
for (const name of D.names) {
  believed[name] = el('circle', {'class': 'believed', 'data-name': name, r: D.radius_px + 3,
    fill: 'none', stroke: '#e99a33', 'stroke-width': 2, 'stroke-dasharray': '3 2'}, $('belief'));
}
const rows = Array.from(document.querySelectorAll('#events tr[data-t]'));
function render(t) {
  $('clock').textContent = 't = ' + t.toFixed(2) + ' s of ' + D.end.toFixed(2) + ' s';
  const look = latest(D.looks, t) || D.looks[0];
  for (const [name, g] of Object.entries(objects)) {
    const o = look.objects[name];
    g.setAttribute('data-seen', o ? 'true' : 'false');
    g.setAttribute('visibility', o ? 'visible' : 'hidden');
    if (o) {
      g.setAttribute('transform', `translate(${o.px[0]},${o.px[1]})`);
      g.setAttribute('data-x', o.at[0]); g.setAttribute('data-y', o.at[1]);
    }
  }
  const b = latest(D.bases, t) || D.bases[0];
  const base = $('base');
  base.setAttribute('transform', `translate(${b.px[0]},${b.px[1]}) rotate(${b.deg})`);
  base.setAttribute('data-x', b.x); base.setAttribute('data-y', b.y);
  base.setAttribute('data-yaw', b.yaw);
  const path = D.bases.filter((p) => p.t <= t);
  $('path').setAttribute('points', path.map((p) => p.px.join(',')).join(' '));
  $('path').setAttribute('data-count', path.length);
  const arm = latest(D.arms, t);
  const armOn = arm && (arm.end === null || arm.end > t);
  $('arm').setAttribute('visibility', armOn ? 'visible' : 'hidden');
  if (armOn) {
    $('arm').setAttribute('cx', arm.px[0]); $('arm').setAttribute('cy', arm.px[1]);
    $('arm').setAttribute('data-object', arm.object);
  }
  const p = (latest(D.plans, t) || {plan: null}).plan;
  const plan = $('plan');
  const ahead = p ? p.actions : [];
  const names = ahead.map((a) => a.object);
  plan.setAttribute('points',
    ahead.flatMap((a) => [a.pick.join(','), a.place.join(',')]).join(' '));
  plan.setAttribute('data-actions', names.join(' '));
  plan.setAttribute('data-cost', p ? p.cost : '');
  $('plan-info').textContent = p
    ? `plan ${p.id}: ${ahead.length} action(s) ahead (${names.join(', ')}), ` +
      `remaining cost ${p.cost.toFixed(0)}`
    : 'no plan running';
  const bel = (latest(D.believed, t) || {objects: null}).objects;
  for (const [name, c] of Object.entries(believed)) {
    const at = bel && bel[name];
    c.setAttribute('visibility', at ? 'visible' : 'hidden');
    if (at) { c.setAttribute('cx', at[0]); c.setAttribute('cy', at[1]); }
  }
  let current = null;
  for (const r of rows) {
    const past = parseFloat(r.dataset.t) <= t;
    r.classList.toggle('past', past);
    r.classList.remove('current');
    if (past) current = r;
  }
  if (current) current.classList.add('current');
  $('now').textContent = current ? current.dataset.text : '';
}
const slider = $('time');
let playing = false, last = null;
function frame(ts) {
  if (!playing) return;
  if (last !== null) {
    let t = parseFloat(slider.value) + (ts - last) / 1000 * parseFloat($('speed').value);
    if (t >= D.end) { t = D.end; setPlaying(false); }
    slider.value = t; render(t);
  }
  last = ts;
  if (playing) requestAnimationFrame(frame);
}
function setPlaying(on) {
  playing = on; last = null;
  $('play').textContent = on ? 'pause' : 'play';
  if (on) {
    if (parseFloat(slider.value) >= D.end) slider.value = 0;
    requestAnimationFrame(frame);
  }
}
$('play').addEventListener('click', () => setPlaying(!playing));
// Scrubbing pauses: the page then shows the time the slider says.
slider.addEventListener('input', () => { setPlaying(false); render(parseFloat(slider.value)); });
render(0);
document.body.setAttribute('data-ready', 'true');
"""


def render(entries: list[dict], table: Table, goals: dict | None = None) -> str:
    page = _Page(table)
    data = streams(entries, page)
    if goals:
        data["goals"] = {n: {"at": p, "px": page.px(p)} for n, p in goals.items()}
        data["names"] = sorted(set(data["names"]) | set(goals))
    r = 0.04 * SCALE
    data["radius_px"] = r
    x0, y1 = page.px(table.to_world((0, 0)))
    x1, y0 = page.px(table.to_world((table.width, table.depth)))
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{page.w:.0f}" '
           f'height="{page.h:.0f}" viewBox="0 0 {page.w:.0f} {page.h:.0f}">',
           f'<rect width="{page.w:.0f}" height="{page.h:.0f}" fill="#f4f4f0"/>',
           f'<rect id="table" x="{min(x0, x1):.1f}" y="{min(y0, y1):.1f}" '
           f'width="{abs(x1 - x0):.1f}" height="{abs(y1 - y0):.1f}" fill="#d9c7a3" '
           'stroke="#7a6a4a" stroke-width="2"/>', '<g id="goals">']
    for name, g in sorted(data["goals"].items()):
        gx, gy = g["px"]
        svg.append(f'<g class="goal" data-name="{html.escape(name)}">'
                   f'<circle cx="{gx}" cy="{gy}" r="{r:.1f}" fill="none" stroke="#3a7" '
                   'stroke-dasharray="4 3" stroke-width="2"/>'
                   f'<text x="{gx}" y="{gy + r + 11:.1f}" font-size="10" text-anchor="middle" '
                   f'fill="#3a7">{html.escape(name)} goal</text></g>')
    svg += ['</g>',
            '<polyline id="path" fill="none" stroke="#666" stroke-width="2" '
            'stroke-dasharray="6 4" points=""/>',
            '<polyline id="plan" fill="none" stroke="#c33" stroke-width="2" points=""/>',
            '<g id="belief"></g>', '<g id="objects"></g>',
            f'<g id="base"><circle r="{0.3 * SCALE:.1f}" fill="#888" fill-opacity="0.35" '
            f'stroke="#333"/><line x1="0" y1="0" x2="{0.3 * SCALE:.1f}" y2="0" '
            'stroke="#333" stroke-width="3"/></g>',
            '<circle id="arm" r="9" fill="none" stroke="#c33" stroke-width="3" '
            'visibility="hidden"/>', '</svg>']
    rows = []
    for ev in data["events"]:
        text = (f"{ev['t']:.2f} s {ev['step']} {ev['phase']}"
                + (f" {ev['object']}" if ev["object"] else "") + f": {ev['detail']}")
        cls = ' class="fail"' if ev["failed"] else ""
        rows.append(f'<tr{cls} data-t="{ev["t"]}" data-text="{html.escape(text)}">'
                    f'<td>{ev["t"]:.2f}</td><td>{html.escape(ev["step"])}</td>'
                    f'<td>{html.escape(ev["phase"])}</td><td>{html.escape(ev["object"])}</td>'
                    f'<td>{html.escape(ev["detail"])}</td></tr>')
    blob = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    end = data["end"]
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>Rearrangement replay</title>"
        "<style>body{font-family:sans-serif;display:flex;gap:16px}"
        "table{font-size:12px;border-collapse:collapse}td{padding:1px 6px;"
        "border-bottom:1px solid #ddd}tr.fail{color:#b00}tr:not(.past){color:#aaa}"
        "tr.current{background:#ffe9a8}#controls{display:flex;gap:8px;align-items:center}"
        "#time{width:420px}</style></head><body>"
        f"<div><h3>Replay ({end:.1f} s)</h3>"
        f"<div id='controls'><button id='play'>play</button>"
        f"<input id='time' type='range' min='0' max='{end}' step='any' value='0'>"
        "<select id='speed'><option value='1'>1x</option><option value='4'>4x</option>"
        "<option value='16'>16x</option></select><span id='clock'></span></div>"
        f"{''.join(svg)}<p id='plan-info'></p><p id='now'></p>"
        "<p>blue: objects where the last look saw them; dashed orange: where the executor "
        "believes them; dashed green: goals; grey: the base (the line is its heading), dashed "
        "grey its path so far; red: the plan ahead (pick to place) and the arm's target</p>"
        "</div><div><h3>Events</h3><table id='events'><tr><th>t (s)</th><th>step</th>"
        f"<th>phase</th><th>object</th><th>detail</th></tr>{''.join(rows)}</table></div>"
        f"<script type='application/json' id='data'>{blob}</script>"
        f"<script>{SCRIPT}</script></body></html>")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="rearrange_bridges.report")
    ap.add_argument("log")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--goals", help="task JSON, to draw the goals (else the log's submit)")
    a = ap.parse_args(argv)
    entries = []
    for n, x in enumerate(Path(a.log).read_text().splitlines(), 1):
        if not x.strip():
            continue
        try:
            e = json.loads(x)
            if not (isinstance(e, dict) and isinstance(e.get("t"), int | float)
                    and e.get("dir") in ("in", "out") and isinstance(e.get("key"), str)):
                raise ValueError("no t, dir and key")
        except ValueError as err:
            raise SystemExit(f"report: {a.log}:{n}: not a wire-log line ({err})") from None
        entries.append(e)
    goals = None
    if a.goals:
        goals = {g["name"]: g["position"] for g in json.loads(Path(a.goals).read_text())["goals"]}
    if not entries:
        raise SystemExit(f"report: {a.log} holds no wire-log lines")
    try:
        page = render(entries, Table(), goals)
    except ValueError as err:
        raise SystemExit(f"report: {a.log}: {err}") from None
    Path(a.output).write_text(page)


if __name__ == "__main__":
    main()
