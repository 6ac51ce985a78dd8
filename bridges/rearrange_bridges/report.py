"""A self-contained HTML replay of a run from the executor's event log: an SVG animation
(SMIL, no scripts) of the table, the objects as perception saw them, the base, and the arm's
current target, with the event list beside it.

``python -m rearrange_bridges.report LOG -o out/replay.html [--goals task.json]``
"""

from __future__ import annotations

import argparse
import html
import json
from pathlib import Path

from .world import Table

SCALE = 400  # pixels per metre
PAD = 0.55  # metres around the table


Frame = tuple[float, dict, dict | None]  # time, robot pose, object positions (None: a goal)
Target = tuple[float, list, str, str]  # time, position, pick or place, object


def frames(entries: list[dict]) -> tuple[list[Frame], list[Target]]:
    """(time, robot pose, object positions) per observation and navigation goal; (time,
    target, kind, object) per arm goal."""
    obs: list[Frame] = []
    targets: list[Target] = []
    for e in entries:
        m = e["msg"]
        if m is None:  # kept as its size and hash, or a count of refusals
            continue
        if e["dir"] == "in" and e["key"].endswith("robot/observe"):
            obs.append((e["t"], m["robot"], {o["name"]: o["position"] for o in m["objects"]}))
        elif e["dir"] == "out" and e["key"].endswith("robot/action/goal"):
            c = m["command"]
            if c["kind"] in ("pick", "place"):
                targets.append((e["t"], c["position"], c["kind"], c["object"]))
            else:
                p = c["pose"]
                obs.append((e["t"], p, None))
    return obs, targets


def render(entries: list[dict], table: Table, goals: dict | None = None) -> str:
    obs, targets = frames(entries)
    if not obs:
        raise ValueError("the log holds no observations")
    t_end = max(e["t"] for e in entries) or 1.0
    W = (table.width + 2 * PAD) * SCALE
    H = (table.depth + 2 * PAD) * SCALE

    def px(p):
        x, y = table.to_table((p[0], p[1]))
        return ((x + PAD) * SCALE, H - (y + PAD) * SCALE)

    def anim(attr, times, values):
        kt = ";".join(f"{min(max(t / t_end, 0), 1):.5f}" for t in times)
        vs = ";".join(values)
        return (f'<animate attributeName="{attr}" dur="{t_end:.3f}s" repeatCount="indefinite" '
                f'calcMode="discrete" keyTimes="{kt}" values="{vs}"/>')

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.0f}" height="{H:.0f}" '
             f'viewBox="0 0 {W:.0f} {H:.0f}">',
             f'<rect width="{W:.0f}" height="{H:.0f}" fill="#f4f4f0"/>']
    x0, y1 = px(table.to_world((0, 0)))
    x1, y0 = px(table.to_world((table.width, table.depth)))
    parts.append(f'<rect x="{x0:.1f}" y="{y0:.1f}" width="{x1 - x0:.1f}" height="{y1 - y0:.1f}" '
                 'fill="#d9c7a3" stroke="#7a6a4a" stroke-width="2"/>')
    r = 0.04 * SCALE
    for name, g in sorted((goals or {}).items()):
        gx, gy = px(g)
        parts.append(f'<circle cx="{gx:.1f}" cy="{gy:.1f}" r="{r:.1f}" fill="none" '
                     'stroke="#3a7" stroke-dasharray="4 3" stroke-width="2"/>')
        parts.append(f'<text x="{gx:.1f}" y="{gy + 3:.1f}" font-size="9" text-anchor="middle" '
                     f'fill="#3a7">{html.escape(name)}</text>')
    names = sorted({n for _, _, o in obs if o for n in o})
    obj_frames = [(t, o) for t, _, o in obs if o is not None]
    t0 = [0.0] + [t for t, _ in obj_frames]
    for name in names:
        xs, ys, vis = [], [], []
        last = None
        for _, o in obj_frames:
            if name in o:
                last = px(o[name])
            xs.append(f"{last[0]:.1f}" if last else "-100")
            ys.append(f"{last[1]:.1f}" if last else "-100")
            vis.append("visible" if name in o else "hidden")
        xs, ys, vis = [xs[0]] + xs, [ys[0]] + ys, [vis[0]] + vis
        parts.append(f'<g><circle r="{r:.1f}" fill="#4a78c2" stroke="#223" stroke-width="1">'
                     + anim("cx", t0, xs) + anim("cy", t0, ys) + anim("visibility", t0, vis)
                     + "</circle></g>")
    # The base: a circle with a heading tick, moving on each navigate goal / observation.
    rt = [0.0] + [t for t, _, _ in obs]
    rp = [obs[0][1]] + [p for _, p, _ in obs]
    cx = [f"{px((p['x'], p['y']))[0]:.1f}" for p in rp]
    cy = [f"{px((p['x'], p['y']))[1]:.1f}" for p in rp]
    parts.append(f'<circle r="{0.3 * SCALE:.1f}" fill="#888" fill-opacity="0.35" stroke="#333">'
                 + anim("cx", rt, cx) + anim("cy", rt, cy) + "</circle>")
    if targets:
        tt = [0.0] + [t for t, *_ in targets]
        tx = ["-100"] + [f"{px(p)[0]:.1f}" for _, p, _, _ in targets]
        ty = ["-100"] + [f"{px(p)[1]:.1f}" for _, p, _, _ in targets]
        parts.append('<circle r="9" fill="none" stroke="#c33" stroke-width="3">'
                     + anim("cx", tt, tx) + anim("cy", tt, ty) + "</circle>")
    parts.append("</svg>")
    rows = []
    for e in entries:
        if e["key"].endswith("executor/events") and e["msg"] is not None:
            m = e["msg"]
            ph = m["phase"]["phase"] + (f" ({m['phase']['reason']})" if "reason" in m["phase"]
                                         else "")
            cls = "fail" if m["phase"]["phase"] == "failed" else ""
            rows.append(f'<tr class="{cls}"><td>{m["t"]:.2f}</td><td>{html.escape(m["step"])}'
                        f'</td><td>{html.escape(ph)}</td><td>{html.escape(m.get("object") or "")}'
                        f'</td><td>{html.escape(m["detail"])}</td></tr>')
    return ("<!doctype html><html><head><meta charset='utf-8'><title>Rearrangement replay"
            "</title><style>body{font-family:sans-serif;display:flex;gap:16px}"
            "table{font-size:12px;border-collapse:collapse}td{padding:1px 6px;"
            "border-bottom:1px solid #ddd}tr.fail{color:#b00}</style></head><body>"
            f"<div><h3>Replay ({t_end:.1f} s, looping)</h3>{''.join(parts)}"
            "<p>blue: objects as observed; dashed green: goals; grey: base; red ring: arm target"
            "</p></div><div><h3>Events</h3><table><tr><th>t</th><th>step</th><th>phase</th>"
            f"<th>object</th><th>detail</th></tr>{''.join(rows)}</table></div></body></html>")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="rearrange_bridges.report")
    ap.add_argument("log")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--goals", help="task JSON, to draw the goals")
    a = ap.parse_args(argv)
    entries = [json.loads(x) for x in Path(a.log).read_text().splitlines() if x.strip()]
    goals = None
    if a.goals:
        goals = {g["name"]: g["position"] for g in json.loads(Path(a.goals).read_text())["goals"]}
    Path(a.output).write_text(render(entries, Table(), goals))


if __name__ == "__main__":
    main()
