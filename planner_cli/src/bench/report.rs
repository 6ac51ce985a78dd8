//! `planner report`: the paper's tables and plots from a results file.
//!
//! * **Against n** (Fig. 5, and Figs. 7 and 8 when the results hold those algorithms):
//!   success rate, mean travel cost, mean cost over the lower bound, mean actions and mean
//!   time to the best plan, per algorithm and robot, as a table and as `success.svg`,
//!   `cost.svg`, `cost_over_lb.svg`, `actions.svg`, `time.svg`.
//! * **Relative to a reference** (Fig. 6): for each robot and n, the reference's (ORLA*'s)
//!   mean time T over its solved runs; then, for every other algorithm and every factor f,
//!   its cost at time f T divided by the reference's cost on the same instance, averaged over
//!   the instances the reference solved (`relative.md`, `relative-<robot>.svg`). The cost at
//!   time t is read from the run's anytime trace (the best plan reported by t), which is what
//!   a run with deadline t would return: no planner here steers its search by the deadline
//!   before it is reached. A factor whose f T exceeds a run's own budget is not evaluated.
//! * **Anytime curves**: per robot and n, best cost against time (log scale) relative to the
//!   best final cost any algorithm found on the instance, averaged over the instances; an
//!   algorithm gets a curve when it solved every instance (others are named in the title),
//!   and the curve starts once it has a plan on all of them (`anytime-<robot>-n<n>.svg`).
//!
//! * **Reach against closest-edge** (#32, when the results hold runs of a robot with a
//!   reach): each reach run beside the closest-edge run of the same instance, algorithm,
//!   budget and seed, both solved: the base walk's ratio, the plan cost's ratio, and the
//!   mean time to the best plan of each, per algorithm, n and budget (`stands.md`).
//!
//! Plots are drawn by [`super::plot`] (plotters, SVG): ticks, grid, min-max bands over the
//! instances, the 1.0 line on ratio plots, one colour and marker per algorithm.

use super::RunResult;
use super::plot::{Axes, Line, Point, line_plot};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What [`report`] compares against.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportOptions {
    /// The algorithm label whose mean time sets the relative budgets (Fig. 6); the relative
    /// section is left out when the results hold no solved run of it.
    pub reference: String,
    /// Fractions and multiples of the reference's mean time.
    pub factors: Vec<f64>,
}

impl Default for ReportOptions {
    fn default() -> Self {
        Self {
            reference: "orla".into(),
            factors: vec![0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0],
        }
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The best cost run `r` had reported by `t` seconds (its final, validated cost once it
/// had stopped).
fn cost_at(r: &RunResult, t: f64) -> Option<f64> {
    if !r.success {
        return None;
    }
    if t >= r.total_s {
        return r.cost;
    }
    r.trace
        .iter()
        .take_while(|(at, _)| *at <= t)
        .last()
        .map(|p| p.1)
}

/// For anytime views: one run per (algorithm, robot, instance, seed), the one with the
/// largest budget.
fn longest_runs(results: &[RunResult]) -> Vec<&RunResult> {
    let mut m: BTreeMap<(String, String, String, u64), &RunResult> = BTreeMap::new();
    for r in results {
        let k = (
            r.algorithm.clone(),
            super::robot_label(r.robot, r.reach),
            r.instance.clone(),
            r.seed,
        );
        if m.get(&k).is_none_or(|o| o.budget_s < r.budget_s) {
            m.insert(k, r);
        }
    }
    m.into_values().collect()
}

/// Writes `summary.md` (every table, with the plots linked) and the SVG plots into `dir`;
/// returns the files written.
pub fn report(
    results: &[RunResult],
    dir: &Path,
    opts: &ReportOptions,
) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    let mut files = Vec::new();
    let write = |name: &str, text: String, files: &mut Vec<PathBuf>| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
        files.push(p);
        Ok::<(), String>(())
    };
    let mut md = String::from("# Benchmark report\n\n## Against n\n\n");
    let (table, plots) = against_n(results)?;
    md.push_str(&table);
    for (name, svg) in plots {
        md.push_str(&format!("\n![{name}]({name}.svg)\n"));
        write(&format!("{name}.svg"), svg, &mut files)?;
    }
    if let Some((table, plots)) = relative(results, opts)? {
        md.push_str(&format!(
            "\n## Cost relative to {} at fractions and multiples of its mean time\n\n",
            opts.reference
        ));
        md.push_str(&table);
        write("relative.md", table, &mut files)?;
        for (name, svg) in plots {
            md.push_str(&format!("\n![{name}]({name}.svg)\n"));
            write(&format!("{name}.svg"), svg, &mut files)?;
        }
    }
    if let Some(table) = stands(results) {
        md.push_str("\n## Reach against closest-edge (the same instances)\n\n");
        md.push_str(&table);
        write("stands.md", table, &mut files)?;
    }
    if let Some(table) = memory(results) {
        md.push_str("\n## Peak memory per run (each run a process of its own)\n\n");
        md.push_str(&table);
        write("memory.md", table, &mut files)?;
    }
    let curves = anytime(results)?;
    if !curves.is_empty() {
        md.push_str("\n## Anytime curves\n");
    }
    for (name, svg) in curves {
        md.push_str(&format!("\n![{name}]({name}.svg)\n"));
        write(&format!("{name}.svg"), svg, &mut files)?;
    }
    write("summary.md", md, &mut files)?;
    // The summary first: it is what a reader opens.
    files.rotate_right(1);
    Ok(files)
}

/// The Fig. 5 table and plots.
type Plots = Vec<(String, String)>;

fn against_n(results: &[RunResult]) -> Result<(String, Plots), String> {
    // (algorithm, robot, n, budget) -> runs
    let mut groups: BTreeMap<(String, String, usize, u64), Vec<&RunResult>> = BTreeMap::new();
    let budgets: BTreeSet<u64> = results.iter().map(|r| r.budget_s.to_bits()).collect();
    for r in results {
        groups
            .entry((
                r.algorithm.clone(),
                super::robot_label(r.robot, r.reach),
                r.n,
                r.budget_s.to_bits(),
            ))
            .or_default()
            .push(r);
    }
    let mut md = String::from(
        "| algorithm | robot | n | budget s | runs | success | mean cost | mean cost / LB | mean cost / LB transit | mean cost / LB cycles | mean actions | mean buffer moves | mean time to first s | mean time to best s | max time to best s | mean states |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    // metric -> (algorithm, group) -> points
    let mut series: BTreeMap<&str, BTreeMap<(String, String), Vec<Point>>> = BTreeMap::new();
    for ((alg, robot, n, budget), rs) in &groups {
        let budget = f64::from_bits(*budget);
        let ok: Vec<&&RunResult> = rs.iter().filter(|r| r.success).collect();
        let col = |f: &dyn Fn(&RunResult) -> Option<f64>| {
            ok.iter().filter_map(|r| f(r)).collect::<Vec<f64>>()
        };
        let succ = ok.len() as f64 / rs.len() as f64;
        let cost = mean(&col(&|r| r.cost));
        let ratio = mean(&col(&|r| r.cost.map(|c| c / r.lower_bound)));
        let ratio_t = mean(&col(&|r| {
            r.cost.zip(r.lower_bound_transit).map(|(c, lb)| c / lb)
        }));
        let ratio_c = mean(&col(&|r| {
            r.cost.zip(r.lower_bound_cycles).map(|(c, lb)| c / lb)
        }));
        let acts = mean(&col(&|r| r.actions.map(|a| a as f64)));
        let bufs = mean(&col(&|r| r.buffer_moves.map(|a| a as f64)));
        let first = mean(&col(&|r| r.time_to_first_s));
        let best_t = col(&|r| r.time_best_s);
        let time = mean(&best_t);
        let max_t = best_t.iter().copied().fold(f64::NAN, f64::max);
        let states = mean(&col(&|r| r.states_stored.map(|s| s as f64)));
        md.push_str(&format!(
            "| {alg} | {robot} | {n} | {budget} | {} | {:.0}% | {cost:.1} | {ratio:.3} | {ratio_t:.3} | {ratio_c:.3} | {acts:.1} | {bufs:.1} | {first:.5} | {time:.4} | {max_t:.4} | {states:.0} |\n",
            rs.len(),
            100.0 * succ
        ));
        let group = if budgets.len() > 1 {
            format!("{robot}, {budget} s")
        } else {
            robot.clone()
        };
        let x = *n as f64;
        for (metric, p) in [
            ("success", Some(Point::exact(x, succ))),
            ("cost", Point::over(x, &col(&|r| r.cost))),
            (
                "cost_over_lb",
                Point::over(x, &col(&|r| r.cost.map(|c| c / r.lower_bound))),
            ),
            (
                "actions",
                Point::over(x, &col(&|r| r.actions.map(|a| a as f64))),
            ),
            ("time", Point::over(x, &best_t)),
        ] {
            if let Some(p) = p.filter(|p| p.y.is_finite()) {
                series
                    .entry(metric)
                    .or_default()
                    .entry((alg.clone(), group.clone()))
                    .or_default()
                    .push(p);
            }
        }
    }
    let y_label = |metric: &str| match metric {
        "success" => "fraction of runs solved",
        "cost" => "mean plan cost",
        "cost_over_lb" => "mean cost / lower bound",
        "actions" => "mean actions",
        _ => "mean time to the best plan (s)",
    };
    let plots = series
        .into_iter()
        .map(|(metric, s)| {
            let axes = Axes {
                title: format!(
                    "{} against n (bands: min-max over instances)",
                    y_label(metric)
                ),
                x_label: "objects n".into(),
                y_label: y_label(metric).into(),
                log_x: false,
                log_y: metric == "time",
                zero_y: metric != "cost_over_lb" && metric != "time",
                reference: (metric == "cost_over_lb").then_some(1.0),
            };
            Ok((metric.to_string(), plot(&axes, s)?))
        })
        .collect::<Result<_, String>>()?;
    Ok((md, plots))
}

/// Lines from (algorithm, group) -> points, drawn.
fn plot(axes: &Axes, lines: BTreeMap<(String, String), Vec<Point>>) -> Result<String, String> {
    let lines: Vec<Line> = lines
        .into_iter()
        .map(|((algorithm, group), points)| Line {
            algorithm,
            group,
            points,
        })
        .collect();
    line_plot(axes, &lines)
}

/// The Fig. 6 table and one plot per robot.
fn relative(
    results: &[RunResult],
    opts: &ReportOptions,
) -> Result<Option<(String, Plots)>, String> {
    let runs = longest_runs(results);
    let mut md = String::from(
        "| robot | n | reference mean time s | algorithm | factor | budget s | solved | mean cost / reference |\n|---|---|---|---|---|---|---|---|\n",
    );
    // robot -> (algorithm, n) -> points
    let mut plots: BTreeMap<String, BTreeMap<(String, String), Vec<Point>>> = BTreeMap::new();
    let keys: BTreeSet<(String, usize)> = runs
        .iter()
        .map(|r| (super::robot_label(r.robot, r.reach), r.n))
        .collect();
    let mut any = false;
    for (robot, n) in keys {
        let here: Vec<&&RunResult> = runs
            .iter()
            .filter(|r| super::robot_label(r.robot, r.reach) == robot && r.n == n)
            .collect();
        // Reference cost per instance (mean over its seeds) and mean time.
        let mut ref_cost: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
        let mut ref_time = Vec::new();
        for r in here
            .iter()
            .filter(|r| r.algorithm == opts.reference && r.success)
        {
            ref_cost
                .entry(&r.instance)
                .or_default()
                .push(r.cost.expect("solved"));
            ref_time.push(r.time_best_s.unwrap_or(r.total_s));
        }
        if ref_cost.is_empty() {
            continue;
        }
        let t_ref = mean(&ref_time);
        let algs: BTreeSet<&str> = here
            .iter()
            .map(|r| r.algorithm.as_str())
            .filter(|a| *a != opts.reference)
            .collect();
        for alg in algs {
            let mine: Vec<&&&RunResult> = here
                .iter()
                .filter(|r| r.algorithm == alg && ref_cost.contains_key(r.instance.as_str()))
                .collect();
            for &f in &opts.factors {
                let t = f * t_ref;
                let evaluable: Vec<&&&RunResult> =
                    mine.iter().copied().filter(|r| t <= r.budget_s).collect();
                if evaluable.is_empty() {
                    continue;
                }
                let ratios: Vec<f64> = evaluable
                    .iter()
                    .filter_map(|r| cost_at(r, t).map(|c| c / mean(&ref_cost[r.instance.as_str()])))
                    .collect();
                let m = mean(&ratios);
                any = true;
                md.push_str(&format!(
                    "| {robot} | {n} | {t_ref:.5} | {alg} | {f} | {t:.5} | {}/{} | {} |\n",
                    ratios.len(),
                    evaluable.len(),
                    if m.is_finite() {
                        format!("{m:.3}")
                    } else {
                        "-".into()
                    }
                ));
                // A point only where every evaluable instance has a plan, so the mean is
                // over the same instances along the line.
                if ratios.len() == evaluable.len() {
                    if let Some(p) = Point::over(f, &ratios) {
                        plots
                            .entry(robot.clone())
                            .or_default()
                            .entry((alg.to_string(), format!("n = {n}")))
                            .or_default()
                            .push(p);
                    }
                }
            }
        }
    }
    if !any {
        return Ok(None);
    }
    let plots = plots
        .into_iter()
        .map(|(robot, s)| {
            let axes = Axes {
                title: format!(
                    "{robot}: cost / {} cost at a multiple of its mean time",
                    opts.reference
                ),
                x_label: format!("budget / {} mean time", opts.reference),
                y_label: format!("mean cost / {} cost", opts.reference),
                log_x: true,
                log_y: false,
                zero_y: false,
                reference: Some(1.0),
            };
            Ok((format!("relative-{robot}"), plot(&axes, s)?))
        })
        .collect::<Result<_, String>>()?;
    Ok(Some((md, plots)))
}

/// Best cost against time per robot and n.
fn anytime(results: &[RunResult]) -> Result<Plots, String> {
    let runs = longest_runs(results);
    let keys: BTreeSet<(String, usize)> = runs
        .iter()
        .map(|r| (super::robot_label(r.robot, r.reach), r.n))
        .collect();
    let mut out = Vec::new();
    for (robot, n) in keys {
        let here: Vec<&&RunResult> = runs
            .iter()
            .filter(|r| super::robot_label(r.robot, r.reach) == robot && r.n == n)
            .collect();
        let all_algs: BTreeSet<&str> = here.iter().map(|r| r.algorithm.as_str()).collect();
        // Algorithms with a plan on every instance of the group get a curve; the others
        // (ORLA* beyond its reach) are named in the title instead of skewing the means.
        let (algs, left_out): (BTreeSet<&str>, BTreeSet<&str>) = all_algs.iter().partition(|a| {
            here.iter()
                .filter(|r| r.algorithm == **a)
                .all(|r| r.success)
        });
        let insts: Vec<&str> = here
            .iter()
            .map(|r| r.instance.as_str())
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        if algs.is_empty() || insts.is_empty() {
            continue;
        }
        // The best final cost any algorithm found on each instance.
        let mut best: BTreeMap<&str, f64> = BTreeMap::new();
        for r in here.iter().filter(|r| r.success) {
            let c = r.cost.expect("solved");
            let b = best.entry(&r.instance).or_insert(c);
            *b = b.min(c);
        }
        let chosen: Vec<&&&RunResult> = here
            .iter()
            .filter(|r| algs.contains(r.algorithm.as_str()))
            .collect();
        let t_min = chosen
            .iter()
            .filter_map(|r| r.trace.first().map(|p| p.0))
            .fold(f64::INFINITY, f64::min)
            .max(1e-6);
        let t_max = chosen
            .iter()
            .map(|r| r.total_s)
            .fold(0.0, f64::max)
            .max(t_min * 10.0);
        let steps = 48;
        let mut series: BTreeMap<(String, String), Vec<Point>> = BTreeMap::new();
        for alg in &algs {
            let mine: Vec<&&&&RunResult> = chosen.iter().filter(|r| r.algorithm == *alg).collect();
            for s in 0..=steps {
                let t = t_min * (t_max / t_min).powf(s as f64 / steps as f64);
                let ratios: Option<Vec<f64>> = mine
                    .iter()
                    .map(|r| cost_at(r, t).map(|c| c / best[r.instance.as_str()]))
                    .collect();
                if let Some(p) = ratios.and_then(|v| Point::over(t, &v)) {
                    series
                        .entry((alg.to_string(), String::new()))
                        .or_default()
                        .push(p);
                }
            }
        }
        let axes = Axes {
            title: format!(
                "{robot}, n = {n}: best cost / best known, {} instances{}",
                insts.len(),
                if left_out.is_empty() {
                    String::new()
                } else {
                    format!(
                        " (no curve, unsolved somewhere: {})",
                        left_out.into_iter().collect::<Vec<_>>().join(", ")
                    )
                }
            ),
            x_label: "time (s)".into(),
            y_label: "mean best cost / best known".into(),
            log_x: true,
            log_y: false,
            zero_y: false,
            reference: Some(1.0),
        };
        out.push((format!("anytime-{robot}-n{n}"), plot(&axes, series)?));
    }
    Ok(out)
}

/// The reach-against-closest-edge table; `None` when no run has a reach.
/// Peak resident memory per (algorithm, robot, n, budget): mean and largest over the runs
/// that measured it (`planner bench` without `--in-process`); `None` when none did.
fn memory(results: &[RunResult]) -> Option<String> {
    let mut rows: BTreeMap<(String, String, usize, u64), Vec<f64>> = BTreeMap::new();
    for r in results {
        if let Some(k) = r.peak_rss_kib {
            rows.entry((
                r.algorithm.clone(),
                super::robot_label(r.robot, r.reach),
                r.n,
                r.budget_s.to_bits(),
            ))
            .or_default()
            .push(k as f64 / 1024.0);
        }
    }
    if rows.is_empty() {
        return None;
    }
    let mut t = String::from(
        "| algorithm | robot | n | budget (s) | runs | mean peak RSS (MiB) | largest (MiB) |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for ((alg, robot, n, budget), v) in &rows {
        let largest = v.iter().copied().fold(0.0, f64::max);
        t.push_str(&format!(
            "| {alg} | {robot} | {n} | {} | {} | {:.1} | {largest:.1} |\n",
            f64::from_bits(*budget),
            v.len(),
            mean(v)
        ));
    }
    Some(t)
}

fn stands(results: &[RunResult]) -> Option<String> {
    let edge: BTreeMap<(&str, &str, u64, u64), &RunResult> = results
        .iter()
        .filter(|r| r.success && r.reach.is_none() && r.walk.is_some())
        .map(|r| {
            (
                (
                    r.instance.as_str(),
                    r.algorithm.as_str(),
                    r.budget_s.to_bits(),
                    r.seed,
                ),
                r,
            )
        })
        .collect();
    // (algorithm, reach, n, budget) -> (walk ratios, cost ratios, reach times, edge times,
    // reach runs, cheaper-or-equal count)
    type Row = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, usize, usize);
    let mut rows: BTreeMap<(String, String, usize, u64), Row> = BTreeMap::new();
    let mut any = false;
    for r in results.iter().filter(|r| r.reach.is_some()) {
        any = true;
        let key = (
            r.algorithm.clone(),
            super::robot_label(r.robot, r.reach),
            r.n,
            r.budget_s.to_bits(),
        );
        let row = rows.entry(key).or_default();
        row.4 += 1;
        let Some(e) = edge.get(&(
            r.instance.as_str(),
            r.algorithm.as_str(),
            r.budget_s.to_bits(),
            r.seed,
        )) else {
            continue;
        };
        let (Some(rc), Some(ec), Some(rw), Some(ew)) = (r.cost, e.cost, r.walk, e.walk) else {
            continue;
        };
        if ew > 0.0 {
            row.0.push(rw / ew);
        }
        row.1.push(rc / ec);
        row.2.push(r.time_best_s.unwrap_or(r.total_s));
        row.3.push(e.time_best_s.unwrap_or(e.total_s));
        if rc < ec {
            row.5 += 1;
        }
    }
    if !any {
        return None;
    }
    let mut t = String::from(
        "| algorithm | robot | n | budget (s) | pairs solved / reach runs | base walk, reach / closest-edge (mean, min-max) | plan cost, reach / closest-edge (mean, max) | cheaper with reach | time to best, reach / closest-edge (s, mean) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for ((alg, robot, n, b), (walk, cost, tr, te, runs, cheaper)) in rows {
        if cost.is_empty() {
            t.push_str(&format!(
                "| {alg} | {robot} | {n} | {} | 0 / {runs} | - | - | - | - |\n",
                f64::from_bits(b)
            ));
            continue;
        }
        let (wlo, whi) = span(&walk);
        let (_, chi) = span(&cost);
        t.push_str(&format!(
            "| {alg} | {robot} | {n} | {} | {} / {runs} | {:.3} ({wlo:.3}-{whi:.3}) | {:.3} ({chi:.3}) | {cheaper} of {} | {:.3} / {:.3} |\n",
            f64::from_bits(b),
            cost.len(),
            mean(&walk),
            mean(&cost),
            cost.len(),
            mean(&tr),
            mean(&te),
        ));
    }
    t.push_str(&in_state_against_afterwards(results));
    Some(t)
}

/// The least and the greatest of `v`.
fn span(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

/// STRAP searching with the stand in its state against the same STRAP searching
/// closest-edge with the stands chosen afterwards (label `<algorithm>-nostand`), reach runs
/// of the same instance, budget and seed, both solved; empty when there is no such twin.
fn in_state_against_afterwards(results: &[RunResult]) -> String {
    let key = |r: &RunResult, alg: String| (r.instance.clone(), alg, r.budget_s.to_bits(), r.seed);
    let after: BTreeMap<_, &RunResult> = results
        .iter()
        .filter(|r| r.success && r.reach.is_some() && r.algorithm.ends_with("-nostand"))
        .map(|r| {
            (
                key(r, r.algorithm.trim_end_matches("-nostand").to_string()),
                r,
            )
        })
        .collect();
    // (algorithm, robot, n, budget) -> (cost ratios, walk ratios, cheaper count)
    type Row = (Vec<f64>, Vec<f64>, usize);
    let mut rows: BTreeMap<(String, String, usize, u64), Row> = BTreeMap::new();
    for r in results.iter().filter(|r| r.success && r.reach.is_some()) {
        let Some(a) = after.get(&key(r, r.algorithm.clone())) else {
            continue;
        };
        let (Some(rc), Some(ac)) = (r.cost, a.cost) else {
            continue;
        };
        let row = rows
            .entry((
                r.algorithm.clone(),
                super::robot_label(r.robot, r.reach),
                r.n,
                r.budget_s.to_bits(),
            ))
            .or_default();
        row.0.push(rc / ac);
        if let (Some(rw), Some(aw)) = (r.walk, a.walk)
            && aw > 0.0
        {
            row.1.push(rw / aw);
        }
        if rc < ac {
            row.2 += 1;
        }
    }
    if rows.is_empty() {
        return String::new();
    }
    let mut t = String::from(
        "\n**The stand in the search's state against stands chosen afterwards** (`-nostand`: the same planner searching closest-edge), reach runs of the same instance, budget and seed:\n\n| algorithm | robot | n | budget (s) | pairs | plan cost, in state / afterwards (mean, min-max) | base walk, in state / afterwards (mean) | cheaper in state |\n|---|---|---|---|---|---|---|---|\n",
    );
    for ((alg, robot, n, b), (cost, walk, cheaper)) in rows {
        let (lo, hi) = span(&cost);
        t.push_str(&format!(
            "| {alg} | {robot} | {n} | {} | {} | {:.3} ({lo:.3}-{hi:.3}) | {:.3} | {cheaper} of {} |\n",
            f64::from_bits(b),
            cost.len(),
            mean(&cost),
            mean(&walk),
            cost.len(),
        ));
    }
    t
}
