//! Line plots for the report, drawn with `plotters` into SVG.
//!
//! Every plot has ticks and a grid on both axes, labelled axes (a log axis says so, and its
//! ticks show the real values), one colour and one marker per algorithm (the same in every
//! plot, [`style_of`]), one line style per group (robot or n), a shaded band from the
//! minimum to the maximum over the instances behind each mean, an optional reference line
//! (the 1.0 of a ratio plot) and a legend beside the plot. Text is laid out with the
//! DejaVu Sans font kept in `planner_cli/assets/`, so the pictures are the same on every
//! machine.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::sync::Once;

/// One point of a line: the mean `y` at `x` and the spread `[lo, hi]` behind it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Point {
    /// A point without spread.
    pub fn exact(x: f64, y: f64) -> Self {
        Self { x, y, lo: y, hi: y }
    }

    /// The mean of `values` at `x`, with their minimum and maximum; `None` when empty.
    pub fn over(x: f64, values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let y = values.iter().sum::<f64>() / values.len() as f64;
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Self { x, y, lo, hi })
    }
}

/// One line: an algorithm's points within one group.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    pub algorithm: String,
    /// Robot, `n = ...` or empty; each group gets its own line style.
    pub group: String,
    pub points: Vec<Point>,
}

/// What the axes say.
#[derive(Clone, Debug, PartialEq)]
pub struct Axes {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    /// Start the y axis at zero (counts and rates) rather than near the data's minimum.
    pub zero_y: bool,
    /// A horizontal reference line (1.0 on ratio plots).
    pub reference: Option<f64>,
}

const W: u32 = 900;
const H: u32 = 500;
const LEGEND_W: u32 = 230;
const FONT: &str = "sans-serif";

static FONT_ONCE: Once = Once::new();

fn register() {
    FONT_ONCE.call_once(|| {
        // The bytes are the committed font file; a font that does not parse would fail the
        // report test, which draws every kind of plot.
        let _ = register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        );
    });
}

/// Colour and marker of an algorithm, fixed across plots.
fn style_of(algorithm: &str) -> (RGBColor, usize) {
    const KNOWN: [(&str, RGBColor); 6] = [
        ("strap", RGBColor(31, 119, 180)),
        ("orla", RGBColor(214, 39, 40)),
        ("trlb", RGBColor(44, 160, 44)),
        ("itrlb", RGBColor(148, 103, 189)),
        ("mcts", RGBColor(255, 127, 14)),
        ("orla-ga", RGBColor(140, 86, 75)),
    ];
    const OTHERS: [RGBColor; 4] = [
        RGBColor(23, 190, 207),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
    ];
    match KNOWN.iter().position(|(n, _)| *n == algorithm) {
        Some(i) => (KNOWN[i].1, i),
        None => {
            // Ablations and labelled variants: a stable colour from the name.
            let h = algorithm
                .bytes()
                .fold(0usize, |h, b| h.wrapping_mul(31).wrapping_add(b as usize));
            (OTHERS[h % OTHERS.len()], KNOWN.len() + h % 3)
        }
    }
}

/// Draws marker `kind` at `c` (backend pixels).
fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: usize,
    c: (i32, i32),
    colour: RGBColor,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let s = 4;
    match kind % 6 {
        0 => area.draw(&Circle::new(c, s, colour.filled())).map_err(e),
        1 => area
            .draw(&TriangleMarker::new(c, s + 1, colour.filled()))
            .map_err(e),
        2 => area
            .draw(&Rectangle::new(
                [(c.0 - s, c.1 - s), (c.0 + s, c.1 + s)],
                colour.filled(),
            ))
            .map_err(e),
        3 => area
            .draw(&Cross::new(c, s + 1, colour.stroke_width(2)))
            .map_err(e),
        4 => area
            .draw(&Circle::new(c, s, colour.stroke_width(2)))
            .map_err(e),
        _ => area
            .draw(&TriangleMarker::new(c, s + 1, colour.stroke_width(2)))
            .map_err(e),
    }
}

/// Dash pattern (on, off) in pixels per group index; (0, 0) is solid.
fn dash_of(group: usize) -> (i32, i32) {
    [(0, 0), (10, 6), (3, 4), (16, 4)][group % 4]
}

/// A polyline in backend pixels, dashed by `(on, off)`.
fn polyline<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    pts: &[(i32, i32)],
    style: ShapeStyle,
    (on, off): (i32, i32),
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    if on == 0 {
        return area.draw(&PathElement::new(pts.to_vec(), style)).map_err(e);
    }
    // Walk the path, emitting `on` pixels of every `on + off`.
    let mut phase = 0.0f64;
    let period = (on + off) as f64;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
        let len = dx.hypot(dy);
        let mut t = 0.0;
        while t < len {
            let in_period = phase % period;
            let (drawing, left) = if in_period < on as f64 {
                (true, on as f64 - in_period)
            } else {
                (false, period - in_period)
            };
            let step = left.min(len - t);
            if drawing {
                let p = |s: f64| {
                    (
                        (a.0 as f64 + dx * s / len).round() as i32,
                        (a.1 as f64 + dy * s / len).round() as i32,
                    )
                };
                area.draw(&PathElement::new(vec![p(t), p(t + step)], style))
                    .map_err(e)?;
            }
            t += step;
            phase += step;
        }
    }
    Ok(())
}

/// `v` rounded to two significant digits.
fn sig2(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() - 1.0;
    let m = 10f64.powf(e);
    (v / m).round() * m
}

/// Formats a tick value compactly.
fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e6).contains(&a) {
        format!("{v:.0e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// The plot as an SVG document.
pub fn line_plot(axes: &Axes, lines: &[Line]) -> Result<String, String> {
    register();
    let mut svg = String::new();
    draw(axes, lines, &mut svg)?;
    Ok(svg)
}

fn draw(axes: &Axes, lines: &[Line], svg: &mut String) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<std::io::Error>| e.to_string();
    let root = SVGBackend::with_string(svg, (W, H)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (plot_area, legend) = root.split_horizontally(W - LEGEND_W);
    let tx = |x: f64| if axes.log_x { x.max(1e-12).log10() } else { x };
    let ty = |y: f64| if axes.log_y { y.max(1e-12).log10() } else { y };
    let pts = lines.iter().flat_map(|l| &l.points);
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        for (x, y) in [(p.x, p.lo), (p.x, p.hi), (p.x, p.y)] {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(tx(x));
                x1 = x1.max(tx(x));
                y0 = y0.min(ty(y));
                y1 = y1.max(ty(y));
            }
        }
    }
    if let Some(r) = axes.reference {
        y0 = y0.min(ty(r));
        y1 = y1.max(ty(r));
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if axes.zero_y && !axes.log_y {
        y0 = y0.min(0.0);
    }
    // Room around the data, so markers at the edges are whole.
    let pad = |lo: f64, hi: f64| {
        let d = (hi - lo).abs().max(1e-9 * hi.abs().max(1.0));
        (lo - 0.04 * d, hi + 0.04 * d)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = if axes.zero_y && !axes.log_y && y0 == 0.0 {
        (0.0, pad(y0, y1).1)
    } else {
        pad(y0, y1)
    };
    let log_note = |log: bool| if log { " (log scale)" } else { "" };
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(&axes.title, (FONT, 17))
        .margin(12)
        .x_label_area_size(46)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    // A log axis's ticks are real values to two significant digits (0.32, 3.2, 32).
    let fx = |v: &f64| {
        if axes.log_x {
            tick(sig2(10f64.powf(*v)))
        } else {
            tick(*v)
        }
    };
    let fy = |v: &f64| {
        if axes.log_y {
            tick(sig2(10f64.powf(*v)))
        } else {
            tick(*v)
        }
    };
    chart
        .configure_mesh()
        .x_desc(format!("{}{}", axes.x_label, log_note(axes.log_x)))
        .y_desc(format!("{}{}", axes.y_label, log_note(axes.log_y)))
        .x_labels(9)
        .y_labels(8)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240))
        .draw()
        .map_err(|e| e.to_string())?;
    // Bands first, so the lines lie on top.
    for l in lines {
        let (colour, _) = style_of(&l.algorithm);
        let ok: Vec<&Point> = l
            .points
            .iter()
            .filter(|p| p.x.is_finite() && p.lo.is_finite() && p.hi.is_finite())
            .collect();
        if ok.len() < 2 || ok.iter().all(|p| p.hi - p.lo <= 1e-12 * p.y.abs().max(1.0)) {
            continue;
        }
        let mut poly: Vec<(f64, f64)> = ok.iter().map(|p| (tx(p.x), ty(p.hi))).collect();
        poly.extend(ok.iter().rev().map(|p| (tx(p.x), ty(p.lo))));
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly,
                colour.mix(0.08).filled(),
            )))
            .map_err(|e| e.to_string())?;
    }
    if let Some(r) = axes.reference {
        let y = ty(r);
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, y), (x1, y)],
                8,
                5,
                BLACK.mix(0.7).stroke_width(1),
            ))
            .map_err(|e| e.to_string())?;
    }
    let groups: Vec<&str> = {
        let mut g: Vec<&str> = lines.iter().map(|l| l.group.as_str()).collect();
        g.sort_unstable();
        g.dedup();
        g
    };
    let group_of = |g: &str| groups.iter().position(|x| *x == g).unwrap_or(0);
    let to_px = |x: f64, y: f64| chart.backend_coord(&(tx(x), ty(y)));
    for l in lines {
        let (colour, mk) = style_of(&l.algorithm);
        let px: Vec<(i32, i32)> = l
            .points
            .iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .map(|p| to_px(p.x, p.y))
            .collect();
        polyline(
            &root,
            &px,
            colour.stroke_width(2),
            dash_of(group_of(&l.group)),
        )?;
        // Markers thinned to about 12 per line, so dense curves stay readable.
        let every = px.len().div_ceil(12).max(1);
        for c in px.iter().step_by(every) {
            marker(&root, mk, *c, colour)?;
        }
    }
    // The legend: one row per line, its style drawn beside its name.
    legend
        .draw(&Text::new("legend", (10, 24), (FONT, 13)))
        .map_err(err)?;
    for (i, l) in lines.iter().enumerate() {
        let (colour, mk) = style_of(&l.algorithm);
        let y = 48 + 20 * i as i32;
        if y > H as i32 - 10 {
            break;
        }
        let x = (W - LEGEND_W) as i32;
        polyline(
            &root,
            &[(x + 10, y), (x + 46, y)],
            colour.stroke_width(2),
            dash_of(group_of(&l.group)),
        )?;
        marker(&root, mk, (x + 28, y), colour)?;
        let name = if l.group.is_empty() {
            l.algorithm.clone()
        } else {
            format!("{} ({})", l.algorithm, l.group)
        };
        legend
            .draw(&Text::new(name, (54, y - 7), (FONT, 12)))
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_bands_reference_and_legend_in_svg() {
        let lines = vec![
            Line {
                algorithm: "strap".into(),
                group: "n = 5".into(),
                points: vec![
                    Point {
                        x: 0.1,
                        y: 1.05,
                        lo: 1.0,
                        hi: 1.2,
                    },
                    Point {
                        x: 1.0,
                        y: 1.02,
                        lo: 1.0,
                        hi: 1.1,
                    },
                ],
            },
            Line {
                algorithm: "mcts".into(),
                group: "n = 7".into(),
                points: vec![Point::exact(0.1, 1.3), Point::exact(1.0, 1.2)],
            },
        ];
        let axes = Axes {
            title: "ratio".into(),
            x_label: "budget".into(),
            y_label: "cost / reference".into(),
            log_x: true,
            log_y: false,
            zero_y: false,
            reference: Some(1.0),
        };
        let svg = line_plot(&axes, &lines).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..60.min(svg.len())]);
        assert!(svg.contains("strap (n = 5)") && svg.contains("mcts (n = 7)"));
        assert!(svg.contains("(log scale)"), "the log axis says so");
        assert!(svg.contains("<polygon"), "a min-max band");
        assert!(svg.contains("stroke-dasharray") || svg.matches("<polyline").count() > 8);
        // Ticks: more than the two end labels on each axis.
        assert!(svg.matches("<text").count() > 12, "ticks on both axes");
    }

    #[test]
    fn algorithms_keep_their_colour_and_marker() {
        assert_eq!(style_of("strap"), style_of("strap"));
        assert_ne!(style_of("strap").0, style_of("orla").0);
        assert_ne!(style_of("strap").1, style_of("trlb").1);
        assert_eq!(tick(0.5), "0.5");
        assert_eq!(tick(1200.0), "1200");
        assert_eq!(tick(3.0e-5), "3e-5");
        assert_eq!(tick(sig2(0.316_227)), "0.32");
        assert_eq!(tick(sig2(3.162_27)), "3.2");
    }
}
