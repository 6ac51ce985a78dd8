//! The benchmark harness behind `planner bench` and `planner report`.
//!
//! A [`BenchConfig`] (JSON, unknown keys refused) names algorithms, robot models, an
//! instance source (the published TRLB pairs or generated instances), budgets and seeds. It
//! expands into [`RunSpec`]s with stable ids; [`run`] executes the missing ones on worker
//! threads (or, [`run_isolated`], each in a process of its own, so that its peak memory is
//! its own and a run that exhausts memory fails alone), validates every plan with the project's validator (an invalid plan is recorded
//! as a failure, never a success) and appends one JSON line per run to the results file, so
//! an interrupted benchmark resumes where it stopped. [`report`] turns results into the
//! paper's tables and plots (see its module).

use planner::algorithms::{self, Ablation, AlgorithmOptions};
use planner::budget::{Budget, Outcome};
use planner::instances::{self, GenSpec};
use planner::problem::{Problem, RobotModel};
use planner::scene::Table;
use planner::validate::validate;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

pub mod plot;
mod report;
pub use report::{ReportOptions, report};
use std::sync::Mutex;
use std::time::{Duration, Instant};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchConfig {
    pub name: String,
    pub algorithms: Vec<AlgorithmSpec>,
    pub robots: Vec<RobotModel>,
    pub instances: InstanceSource,
    /// Wall-clock budgets per run (s).
    pub budgets_s: Vec<f64>,
    /// Planner seeds per instance.
    pub seeds: Vec<u64>,
    /// A mobile robot's reach (#32, planner units): each instance is also run for the
    /// mobile robot with this reach (robot label `mobile-reach<r>`), beside the closest-edge
    /// runs, on the same instance. Generated instances are then drawn where some stand
    /// reaches (the same instances for both); a published pair with a point no stand
    /// reaches fails its reach runs with the loader's reason.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reach: Option<f64>,
    /// Start every run cold: no [`warm_up`] before it in its process (as every run was made
    /// before the warm-up existed).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub cold_start: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlgorithmSpec {
    pub name: String,
    #[serde(default)]
    pub no_goal_attempting: bool,
    #[serde(default)]
    pub no_refinement: bool,
    #[serde(default)]
    pub no_robot_in_state: bool,
    /// STRAP under the reach model: plan closest-edge, stands chosen afterwards.
    #[serde(default)]
    pub no_stand_in_state: bool,
    /// STRAP as the paper has it (no anchored buffers, no travel-served buffers, no local
    /// search over the order).
    #[serde(default)]
    pub paper: bool,
    /// Label in results and reports (default: the name plus its flags).
    #[serde(default)]
    pub label: Option<String>,
}

impl AlgorithmSpec {
    pub fn label(&self) -> String {
        self.label.clone().unwrap_or_else(|| {
            let mut s = self.name.clone();
            for (on, f) in [
                (self.no_goal_attempting, "-noga"),
                (self.no_refinement, "-noref"),
                (self.no_robot_in_state, "-norobot"),
                (self.no_stand_in_state, "-nostand"),
                (self.paper, "-paper"),
            ] {
                if on {
                    s.push_str(f);
                }
            }
            s
        })
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InstanceSource {
    /// The published files: pairs (2t, 2t+1) for t in `pairs`, per n.
    Trlb {
        dir: PathBuf,
        ns: Vec<usize>,
        pairs: Vec<usize>,
    },
    /// Generated on a 1000 x 1000 table (or `table`), at `density` (or with disks of
    /// `radius`, the density then following n).
    Generated {
        ns: Vec<usize>,
        #[serde(default)]
        density: Option<f64>,
        seeds: Vec<u64>,
        /// `[width, height]` (planner units).
        #[serde(default)]
        table: Option<[f64; 2]>,
        #[serde(default)]
        radius: Option<f64>,
    },
}

/// One run to do.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    pub id: String,
    pub instance: String,
    pub n: usize,
    pub algorithm: AlgorithmSpec,
    pub robot: RobotModel,
    /// The robot's reach ([`BenchConfig::reach`]); `None`: closest-edge.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reach: Option<f64>,
    pub budget_s: f64,
    pub seed: u64,
}

/// A robot as results and reports name it: the model, and its reach if it has one.
pub fn robot_label(robot: RobotModel, reach: Option<f64>) -> String {
    match reach {
        None => robot.to_string(),
        Some(r) => format!("{robot}-reach{r}"),
    }
}

/// One line of the results file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunResult {
    pub id: String,
    pub instance: String,
    pub n: usize,
    pub algorithm: String,
    pub options: AlgorithmSpec,
    pub robot: RobotModel,
    /// The robot's reach; absent for closest-edge runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reach: Option<f64>,
    pub budget_s: f64,
    pub seed: u64,
    pub success: bool,
    pub error: Option<String>,
    pub cost: Option<f64>,
    /// A mobile robot's walk along the perimeter: the cost less the manipulations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub walk: Option<f64>,
    pub actions: Option<usize>,
    pub buffer_moves: Option<u64>,
    /// Eq. A.2 with the approach (`CostModel::heuristic`) at the start: the bound of the
    /// first round, kept for comparison with its results.
    pub lower_bound: f64,
    /// `Problem::transit_bound_from` the start (Eq. A.2 plus the stationary transit term);
    /// absent in results recorded before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower_bound_transit: Option<f64>,
    /// `Problem::lower_bound` (the transit bound plus the cycle term), the bound the
    /// planners search with; absent in results recorded before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower_bound_cycles: Option<f64>,
    pub time_to_first_s: Option<f64>,
    pub time_best_s: Option<f64>,
    pub total_s: f64,
    pub states_stored: Option<u64>,
    /// The run's peak resident memory (KiB, the kernel's `VmHWM`), when it ran in a process
    /// of its own ([`run_isolated`]); absent in-process, where the figure would be every
    /// run's together.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_rss_kib: Option<u64>,
    /// (elapsed s, cost) of every improvement.
    pub trace: Vec<(f64, f64)>,
}

/// What [`run_isolated`] hands its child process (`planner bench-run`) on stdin.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChildRun {
    pub config: BenchConfig,
    pub run: RunSpec,
}

/// The child's side of [`run_isolated`]: warms the run's planner up ([`warm_up`]; not with
/// `cold_start`), runs `job` and returns its result with this process's peak resident
/// memory.
pub fn execute_child(job: &ChildRun) -> RunResult {
    if !job.config.cold_start {
        warm_up(&job.run);
    }
    let mut res = execute(&job.config, &job.run);
    res.peak_rss_kib = peak_rss_kib();
    res
}

/// The warm-up problem: a generated instance this small, on the default table.
const WARM_UP_OBJECTS: usize = 5;
const WARM_UP_SEED: u64 = 0x0057_A2B0;
/// The warm-up's budget at most (less when the run's own budget is less).
const WARM_UP_S: f64 = 0.02;

/// Solves a small fixed problem (not the run's: `WARM_UP_OBJECTS` objects, this robot and
/// reach, the run's planner and seed) before the timed run, its result dropped. A process
/// of its own per run keeps each run's peak memory its own, but makes every run start cold:
/// its first steps page in and cache the planner's code. At Fig. 6's n = 5 (runs of half a
/// millisecond) that was half of what STRAP's first plan took (mobile, the `fig6-n5` and
/// `fig6-n5-cold` configs, 120 runs each: 18.5 us cold, 9.9 us after the warm-up; ORLA*'s
/// plan 530 and 509 us), a cost of a fresh process that a planner serving requests does
/// not pay and that neither algorithm's search is. The planners keep nothing from one
/// solve to the next, so the warm-up cannot tell the run anything about its problem (a
/// test holds warm and cold runs to the same plans); it adds under 100 KiB to the peak.
pub fn warm_up(r: &RunSpec) {
    // A run whose options are refused says so itself, in its result.
    let Ok(planner) = options(&r.algorithm, r.seed) else {
        return;
    };
    let problem = instances::generate(&GenSpec {
        objects: WARM_UP_OBJECTS,
        density: 0.2,
        table: Table {
            width: 1000.0,
            height: 1000.0,
        },
        robot: r.robot,
        robot_start: None,
        manipulation_cost: 1.0,
        seed: WARM_UP_SEED,
        reach: r.reach,
        stop_cost: None,
    });
    if let Ok(p) = problem {
        let budget = Budget::timeout(Duration::from_secs_f64(r.budget_s.min(WARM_UP_S)));
        let _ = algorithms::solve_with_stands(planner.as_ref(), &p, &budget, &mut |_| {});
    }
}

/// This process's peak resident set (`VmHWM` of `/proc/self/status`, KiB); `None` where
/// the kernel does not say.
pub fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// Runs `r` in a child process (`exe bench-run`, the job on its stdin, the result on its
/// stdout); a child that fails or says nothing readable is the run's error.
fn execute_in_child(exe: &Path, cfg: &BenchConfig, r: &RunSpec) -> RunResult {
    use std::process::{Command, Stdio};
    let job = ChildRun {
        config: cfg.clone(),
        run: r.clone(),
    };
    let fail = |why: String| {
        let mut res = blank(r);
        res.error = Some(why);
        res
    };
    let child = Command::new(exe)
        .arg("bench-run")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => return fail(format!("the run's process ({}): {e}", exe.display())),
    };
    if let Some(mut stdin) = child.stdin.take() {
        let text = serde_json::to_string(&job).expect("jobs serialise");
        // A child that died before reading shows in its status below.
        let _ = stdin.write_all(text.as_bytes());
    }
    let out = match child.wait_with_output() {
        Ok(o) => o,
        Err(e) => return fail(format!("the run's process: {e}")),
    };
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return fail(format!(
            "the run's process ended with {}: {}",
            out.status,
            err.trim().lines().last().unwrap_or("")
        ));
    }
    match serde_json::from_slice::<RunResult>(&out.stdout) {
        Ok(res) if res.id == r.id => res,
        Ok(res) => fail(format!("the run's process answered for run {}", res.id)),
        Err(e) => fail(format!("the run's process printed no result: {e}")),
    }
}

impl BenchConfig {
    pub fn from_json(text: &str) -> Result<Self, String> {
        let c: Self = serde_json::from_str(text).map_err(|e| format!("bench config: {e}"))?;
        if c.algorithms.is_empty()
            || c.robots.is_empty()
            || c.budgets_s.is_empty()
            || c.seeds.is_empty()
        {
            return Err(
                "bench config: algorithms, robots, budgets_s and seeds must be non-empty".into(),
            );
        }
        if let InstanceSource::Generated {
            density, radius, ..
        } = &c.instances
            && density.is_some() == radius.is_some()
        {
            return Err("bench config: generated instances take a density or a radius".into());
        }
        if let Some(r) = c.reach.filter(|r| !(r.is_finite() && *r > 0.0)) {
            return Err(format!("bench config: reach {r} is not a positive number"));
        }
        if c.reach.is_some() && !c.robots.contains(&RobotModel::Mobile) {
            return Err("bench config: reach is for the mobile robot, and robots has none".into());
        }
        if let Some(b) = c.budgets_s.iter().find(|b| !(b.is_finite() && **b > 0.0)) {
            return Err(format!(
                "bench config: budget {b} s is not a positive number"
            ));
        }
        for a in &c.algorithms {
            options(a, 0).map_err(|e| format!("bench config: algorithm {}: {e}", a.name))?;
        }
        Ok(c)
    }

    /// Every run, in a fixed order; ids are stable across invocations (for resuming).
    pub fn runs(&self) -> Vec<RunSpec> {
        let mut insts = Vec::new();
        match &self.instances {
            InstanceSource::Trlb { ns, pairs, .. } => {
                for &n in ns {
                    for &t in pairs {
                        insts.push((format!("trlb-n{n}-p{t}"), n));
                    }
                }
            }
            InstanceSource::Generated {
                ns,
                density,
                seeds,
                table,
                radius,
            } => {
                // The ids of the 1000 x 1000 table at one density are as they always were.
                let what = match (table, radius, density) {
                    (None, None, Some(d)) => format!("d{d}"),
                    _ => format!(
                        "{}{}{}",
                        table.map_or(String::new(), |[w, h]| format!("t{w}x{h}-")),
                        radius.map_or(String::new(), |r| format!("r{r}")),
                        density.map_or(String::new(), |d| format!("d{d}"))
                    ),
                };
                for &n in ns {
                    for &s in seeds {
                        insts.push((format!("gen-n{n}-{what}-s{s}"), n));
                    }
                }
            }
        }
        let mut robots: Vec<(RobotModel, Option<f64>)> =
            self.robots.iter().map(|r| (*r, None)).collect();
        if let Some(r) = self.reach {
            robots.push((RobotModel::Mobile, Some(r)));
        }
        let mut out = Vec::new();
        for (inst, n) in &insts {
            for &(robot, reach) in &robots {
                let who = robot_label(robot, reach);
                for a in &self.algorithms {
                    for &budget_s in &self.budgets_s {
                        for &seed in &self.seeds {
                            out.push(RunSpec {
                                id: format!("{inst}/{who}/{}/{budget_s}s/seed{seed}", a.label()),
                                instance: inst.clone(),
                                n: *n,
                                algorithm: a.clone(),
                                robot,
                                reach,
                                budget_s,
                                seed,
                            });
                        }
                    }
                }
            }
        }
        out
    }

    fn problem(&self, r: &RunSpec) -> Result<Problem, String> {
        let p = self.arrangement(r)?;
        if p.reach() == r.reach {
            return Ok(p);
        }
        // The same arrangement for the closest-edge and the reach runs; the reach is the
        // run's (a generated instance carries the config's).
        let mut inst = p.to_instance();
        inst.robot.reach = r.reach;
        Problem::new(inst).map_err(|e| e.to_string())
    }

    /// The run's instance as its source gives it.
    fn arrangement(&self, r: &RunSpec) -> Result<Problem, String> {
        match &self.instances {
            InstanceSource::Trlb { dir, .. } => {
                let t: usize = id_suffix(&r.instance, "-p")?;
                let d = dir.join(format!("n={}", r.n));
                instances::load_trlb_pair(
                    &d.join(format!("{}_{}_0.2.json", 2 * t, r.n)),
                    &d.join(format!("{}_{}_0.2.json", 2 * t + 1, r.n)),
                    r.robot,
                )
                .map_err(|e| e.to_string())
            }
            InstanceSource::Generated {
                density,
                table,
                radius,
                ..
            } => {
                let seed: u64 = id_suffix(&r.instance, "-s")?;
                let [width, height] = table.unwrap_or([1000.0, 1000.0]);
                let table = Table { width, height };
                let density = match (radius, density) {
                    (Some(rad), _) => {
                        r.n as f64 * std::f64::consts::PI * rad * rad / (width * height)
                    }
                    (None, Some(d)) => *d,
                    (None, None) => return Err("instances: density or radius".into()),
                };
                instances::generate(&GenSpec {
                    objects: r.n,
                    density,
                    table,
                    robot: r.robot,
                    robot_start: None,
                    manipulation_cost: 1.0,
                    seed,
                    // Drawn where the config's reach reaches, for every run of the instance;
                    // the reach itself is the run's.
                    reach: self.reach,
                    // The model: a stop costs its walk alone.
                    stop_cost: None,
                })
                .map_err(|e| e.to_string())
            }
        }
    }
}

/// The number after the last `sep` of an instance id (`trlb-n10-p3` -> 3 for `-p`).
fn id_suffix<T: std::str::FromStr>(instance: &str, sep: &str) -> Result<T, String> {
    instance
        .rsplit(sep)
        .next()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| format!("bad instance id `{instance}`"))
}

fn options(a: &AlgorithmSpec, seed: u64) -> Result<Box<dyn planner::Planner>, String> {
    algorithms::by_name(
        &a.name,
        &AlgorithmOptions {
            seed,
            ablation: Ablation {
                no_goal_attempting: a.no_goal_attempting,
                no_refinement: a.no_refinement,
                no_robot_in_state: a.no_robot_in_state,
                no_stand_in_state: a.no_stand_in_state,
                buffer_samples: None,
                paper: a.paper,
            },
        },
    )
    .map_err(|e| e.to_string())
}

/// A run's result before it ran: no success, no figures.
fn blank(r: &RunSpec) -> RunResult {
    RunResult {
        id: r.id.clone(),
        instance: r.instance.clone(),
        n: r.n,
        algorithm: r.algorithm.label(),
        options: r.algorithm.clone(),
        robot: r.robot,
        reach: r.reach,
        budget_s: r.budget_s,
        seed: r.seed,
        success: false,
        error: None,
        cost: None,
        walk: None,
        actions: None,
        buffer_moves: None,
        lower_bound: 0.0,
        lower_bound_transit: None,
        lower_bound_cycles: None,
        time_to_first_s: None,
        time_best_s: None,
        total_s: 0.0,
        states_stored: None,
        peak_rss_kib: None,
        trace: vec![],
    }
}

/// Executes one run.
pub fn execute(cfg: &BenchConfig, r: &RunSpec) -> RunResult {
    let t0 = Instant::now();
    let mut res = blank(r);
    let problem = match cfg.problem(r) {
        Ok(p) => p,
        Err(e) => {
            res.error = Some(e);
            return res;
        }
    };
    if problem.reach().is_some() {
        // The closest-edge bounds do not hold for a robot that works from where it stands:
        // the reach model's (`Problem::lower_bound` dispatches).
        res.lower_bound = problem.lower_bound();
    } else {
        res.lower_bound =
            problem
                .cost_model()
                .heuristic(problem.robot().start, problem.start(), problem.goal());
        res.lower_bound_transit =
            Some(problem.transit_bound_from(problem.robot().start, problem.start()));
        res.lower_bound_cycles = Some(problem.lower_bound());
    }
    let planner = match options(&r.algorithm, r.seed) {
        Ok(p) => p,
        Err(e) => {
            res.error = Some(e);
            return res;
        }
    };
    let mut trace = Vec::new();
    // With a reach: the plans' stands, and the trace in the reach model's cost.
    let out = algorithms::solve_with_stands(
        planner.as_ref(),
        &problem,
        &Budget::timeout(Duration::from_secs_f64(r.budget_s)),
        &mut |imp| trace.push((imp.elapsed.as_secs_f64(), imp.cost)),
    );
    res.total_s = t0.elapsed().as_secs_f64();
    res.trace = trace;
    match out {
        Outcome::Solved(plan) => match validate(&problem, &plan) {
            Ok(cost) => {
                let f = |k: &str| plan.stats.get(k).and_then(|v| v.as_f64());
                res.success = true;
                res.cost = Some(cost);
                if r.robot == RobotModel::Mobile {
                    res.walk = Some(cost - problem.manipulation_cost() * plan.actions.len() as f64);
                }
                res.actions = Some(plan.actions.len());
                res.buffer_moves = plan.stats.get("buffer_moves").and_then(|v| v.as_u64());
                res.time_to_first_s = f("time_to_first_s").or(res.trace.first().map(|t| t.0));
                res.time_best_s = f("time_best_s").or(res.trace.last().map(|t| t.0));
                res.states_stored = plan.stats.get("states_stored").and_then(|v| v.as_u64());
            }
            Err(v) => res.error = Some(format!("invalid plan: {v}")),
        },
        Outcome::TimedOut { stopped_by } => res.error = Some(format!("no plan: {stopped_by}")),
        Outcome::Infeasible { reason } => res.error = Some(format!("infeasible: {reason}")),
    }
    res
}

/// Reads a results file (missing file = no results).
pub fn read_results(path: &Path) -> Result<Vec<RunResult>, String> {
    let Ok(f) = std::fs::File::open(path) else {
        return Ok(vec![]);
    };
    std::io::BufReader::new(f)
        .lines()
        .enumerate()
        .filter(|(_, l)| l.as_ref().map_or(true, |l| !l.trim().is_empty()))
        .map(|(i, l)| {
            let l = l.map_err(|e| e.to_string())?;
            serde_json::from_str(&l).map_err(|e| format!("{} line {}: {e}", path.display(), i + 1))
        })
        .collect()
}

/// Runs every run of `cfg` not yet in `results`, on `threads` workers in this process,
/// appending as they finish; returns how many were run.
pub fn run(cfg: &BenchConfig, results: &Path, threads: usize) -> Result<usize, String> {
    run_with(cfg, results, threads, &|r| execute(cfg, r))
}

/// As [`run`], each run in a process of its own (`exe`, the `planner` binary, as `exe
/// bench-run`): its result carries its peak memory ([`RunResult::peak_rss_kib`]).
pub fn run_isolated(
    cfg: &BenchConfig,
    results: &Path,
    threads: usize,
    exe: &Path,
) -> Result<usize, String> {
    run_with(cfg, results, threads, &|r| execute_in_child(exe, cfg, r))
}

fn run_with(
    cfg: &BenchConfig,
    results: &Path,
    threads: usize,
    exec: &(dyn Fn(&RunSpec) -> RunResult + Sync),
) -> Result<usize, String> {
    // A wrong instance folder would otherwise fail every run one by one.
    if let InstanceSource::Trlb { dir, .. } = &cfg.instances {
        if !dir.is_dir() {
            return Err(format!(
                "bench config {}: instances.dir `{}` is not a folder (relative paths are taken \
                 from the current directory; the committed configs expect the repository root)",
                cfg.name,
                dir.display()
            ));
        }
    }
    let done: HashSet<String> = read_results(results)?.into_iter().map(|r| r.id).collect();
    let todo: Vec<RunSpec> = cfg
        .runs()
        .into_iter()
        .filter(|r| !done.contains(&r.id))
        .collect();
    let total = todo.len();
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(results)
        .map_err(|e| format!("{}: {e}", results.display()))?;
    let out = Mutex::new(file);
    let next = Mutex::new(todo.into_iter());
    let count = Mutex::new(0usize);
    let t0 = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads.max(1) {
            s.spawn(|| {
                loop {
                    let Some(r) = next.lock().unwrap_or_else(|p| p.into_inner()).next() else {
                        break;
                    };
                    let res = exec(&r);
                    let line = serde_json::to_string(&res).expect("results serialise");
                    let mut f = out.lock().unwrap_or_else(|p| p.into_inner());
                    let _ = writeln!(f, "{line}");
                    let _ = f.flush();
                    drop(f);
                    let mut c = count.lock().unwrap_or_else(|p| p.into_inner());
                    *c += 1;
                    let el = t0.elapsed().as_secs_f64();
                    let eta = el / *c as f64 * (total - *c) as f64;
                    eprint!(
                        "\r[{:>5}/{total}] {:>5.0}% eta {eta:>6.0} s  {:<60}",
                        *c,
                        100.0 * *c as f64 / total as f64,
                        r.id
                    );
                }
            });
        }
    });
    if total > 0 {
        eprintln!();
    }
    Ok(total)
}
