//! SVG pictures of an instance and, optionally, a plan: start disks solid and numbered, goal
//! disks dashed, each move a numbered arrow, buffer placements marked with a cross.

use crate::geometry::Point;
use crate::plan::Plan;
use crate::problem::Problem;
use std::fmt::Write;

fn colour(i: usize, n: usize) -> String {
    let hue = (i as f64 * 360.0 / n.max(1) as f64) % 360.0;
    format!("hsl({hue:.0},65%,55%)")
}

pub fn svg(problem: &Problem, plan: Option<&Plan>) -> String {
    let t = problem.table();
    let r = problem.radius();
    let pad = 0.05 * t.width.max(t.height);
    let (w, h) = (t.width + 2.0 * pad, t.height + 2.0 * pad);
    let n = problem.len();
    // Flip y so the table's y axis points up as in the paper's figures.
    let tf = |p: Point| (p.x + pad, t.height - p.y + pad);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w:.1} {h:.1}" width="800" height="{:.0}" font-family="sans-serif">"#,
        800.0 * h / w
    );
    let _ = writeln!(
        s,
        r##"<defs><marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="6" markerHeight="6" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="#333"/></marker></defs>"##
    );
    let _ = writeln!(
        s,
        r##"<rect x="{pad:.1}" y="{pad:.1}" width="{:.1}" height="{:.1}" fill="#f4efe6" stroke="#6b5b45" stroke-width="{:.1}"/>"##,
        t.width,
        t.height,
        pad * 0.1
    );
    let fs = r * 0.8;
    for (i, g) in problem.goal().iter().enumerate() {
        let (x, y) = tf(*g);
        let _ = writeln!(
            s,
            r#"<circle cx="{x:.2}" cy="{y:.2}" r="{r:.2}" fill="none" stroke="{}" stroke-width="{:.2}" stroke-dasharray="{:.2}"/>"#,
            colour(i, n),
            r * 0.08,
            r * 0.25
        );
    }
    for (i, p) in problem.start().iter().enumerate() {
        let (x, y) = tf(*p);
        let _ = writeln!(
            s,
            r##"<circle cx="{x:.2}" cy="{y:.2}" r="{r:.2}" fill="{}" fill-opacity="0.85"/><text x="{x:.2}" y="{:.2}" font-size="{fs:.1}" text-anchor="middle" fill="#111">{i}</text>"##,
            colour(i, n),
            y + fs * 0.35
        );
    }
    let (rx, ry) = tf(problem.robot().start);
    let _ = writeln!(
        s,
        r##"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="#222"><title>robot start</title></rect>"##,
        rx - r * 0.4,
        ry - r * 0.4,
        r * 0.8,
        r * 0.8
    );
    if let Some(plan) = plan {
        let goal = problem.goal();
        for (k, a) in plan.actions.iter().enumerate() {
            let (x1, y1) = tf(a.pick);
            let (x2, y2) = tf(a.place);
            let _ = writeln!(
                s,
                r##"<line x1="{x1:.2}" y1="{y1:.2}" x2="{x2:.2}" y2="{y2:.2}" stroke="#333" stroke-width="{:.2}" marker-end="url(#arrow)"/><text x="{:.2}" y="{:.2}" font-size="{:.1}" fill="#a00">{}</text>"##,
                r * 0.06,
                (x1 + x2) / 2.0,
                (y1 + y2) / 2.0,
                fs * 0.7,
                k + 1
            );
            let to_buffer = goal.get(a.object).is_none_or(|g| !g.same_place(a.place));
            if to_buffer {
                let d = r * 0.35;
                let _ = writeln!(
                    s,
                    r##"<path d="M{:.2},{:.2} L{:.2},{:.2} M{:.2},{:.2} L{:.2},{:.2}" stroke="#d60" stroke-width="{:.2}"><title>buffer for object {}</title></path>"##,
                    x2 - d,
                    y2 - d,
                    x2 + d,
                    y2 + d,
                    x2 - d,
                    y2 + d,
                    x2 + d,
                    y2 - d,
                    r * 0.12,
                    a.object
                );
            }
        }
        let _ = writeln!(
            s,
            r##"<text x="{pad:.1}" y="{:.1}" font-size="{:.1}" fill="#333">{}: {} actions, cost {:.1}</text>"##,
            pad * 0.7,
            pad * 0.5,
            plan.algorithm,
            plan.actions.len(),
            plan.cost
        );
    }
    s.push_str("</svg>\n");
    s
}
