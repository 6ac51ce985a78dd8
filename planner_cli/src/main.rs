//! `planner`: solve, validate, render, generate and import rearrangement instances.
//!
//! Exit codes: 0 success; 1 a plan failed validation; 2 invalid input or usage;
//! 3 no plan within the budget (or the planner proved none exists in its search space).

use clap::{Parser, Subcommand};
use planner::algorithms::{self, Ablation, AlgorithmOptions};
use planner::instances::{self, GenSpec};
use planner::scene::Table;
use planner::{Budget, Outcome, Plan, Point, Problem, RobotModel};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser, Debug)]
#[command(
    name = "planner",
    version,
    about = "Tabletop rearrangement planning (STRAP, TRLB and baselines)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Plan a rearrangement; writes the plan JSON.
    Solve {
        instance: PathBuf,
        #[arg(long, default_value = "trlb")]
        algorithm: String,
        /// Wall-clock budget in seconds.
        #[arg(long, default_value_t = 10.0)]
        timeout: f64,
        /// Iteration cap (planner-defined: expansions, attempts, iterations).
        #[arg(long)]
        iterations: Option<u64>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// STRAP: no goal attempting (pure A*, the paper's Fig. 7 ablation).
        #[arg(long)]
        no_goal_attempting: bool,
        /// STRAP: return the search's plan without Alg. 1 refinement.
        #[arg(long)]
        no_refinement: bool,
        /// STRAP: leave the robot pose out of the state (ORLA*-like states).
        #[arg(long)]
        no_robot_in_state: bool,
        /// STRAP, a robot with a reach: search closest-edge and choose the stands for the
        /// plan's order afterwards, instead of searching with the base's stand in the state.
        #[arg(long)]
        no_stand_in_state: bool,
        /// STRAP: buffer samples per blocked object and expansion (default: number of objects).
        #[arg(long)]
        buffer_samples: Option<usize>,
        /// STRAP as the paper has it: uniform buffer samples only, goal attempts serving
        /// buffers first fit, no local search over the order.
        #[arg(long)]
        paper: bool,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Check a plan against an instance: exit 0 when valid, 1 with the first violation.
    Validate { instance: PathBuf, plan: PathBuf },
    /// Draw an instance (and optionally a plan) as SVG.
    Render {
        instance: PathBuf,
        plan: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Generate a seeded random instance.
    Generate {
        #[arg(long)]
        objects: usize,
        #[arg(long)]
        density: f64,
        #[arg(long)]
        robot: RobotModel,
        #[arg(long, default_value_t = 1000.0)]
        width: f64,
        #[arg(long, default_value_t = 1000.0)]
        height: f64,
        /// Robot start as `X,Y` (default: middle of the y = 0 edge).
        #[arg(long, value_parser = parse_point)]
        robot_start: Option<Point>,
        #[arg(long, default_value_t = 1.0)]
        manipulation_cost: f64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// A mobile robot's reach (planner units): every start and goal is drawn where some
        /// stand on the perimeter reaches, and plans name their stands.
        #[arg(long)]
        reach: Option<f64>,
        /// With `--reach`: what each walk to another stand costs beside the walk (planner
        /// units; `robot.stop_cost`).
        #[arg(long, requires = "reach")]
        stop_cost: Option<f64>,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Run a benchmark config (JSON); appends one JSON line per run, skipping runs already in
    /// the results file (so an interrupted benchmark resumes).
    Bench {
        config: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Every run in this process: faster to start, but no run's own peak memory
        /// (`peak_rss_kib`), and a run that exhausts memory takes the others with it. By
        /// default each run is a process of its own (`planner bench-run`).
        #[arg(long)]
        in_process: bool,
    },
    /// One benchmark run, for `planner bench`: the job (config and run) as JSON on stdin,
    /// the result line with this process's peak memory on stdout.
    #[command(hide = true)]
    BenchRun,
    /// Summarise a results file: summary.md and SVG plots in DIR (the paper's Fig. 5-8,
    /// cost over the lower bound, anytime curves).
    Report {
        results: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// The algorithm whose mean time sets the relative budgets (Fig. 6).
        #[arg(long, default_value = "orla")]
        reference: String,
        /// Fractions and multiples of the reference's mean time (comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "0.1,0.25,0.5,1,2,4,8")]
        factors: Vec<f64>,
    },
    /// Serve plan requests over Zenoh (see docs/PROTOCOL.md) until interrupted.
    Serve {
        /// Robot id: keys are `rearrange/<robot-id>/planner/...`. Repeat it to serve a fleet
        /// (several robots on one router) from one process.
        #[arg(long, default_values_t = vec!["fetch".to_string()])]
        robot_id: Vec<String>,
        /// Router endpoint(s) to connect to as a client (the executor listens on this one by
        /// default). With --listen and no --connect the service runs as a peer.
        #[arg(long)]
        connect: Vec<String>,
        #[arg(long)]
        listen: Vec<String>,
        /// A standard zenoh JSON5 config file (TLS, authentication, ...) under the endpoints.
        #[arg(long)]
        zenoh_config: Option<String>,
        /// Requests planned at once, each on its own thread (default: one per core).
        #[arg(long)]
        workers: Option<usize>,
        /// This service's name: executors pinned to it ask `planner/service/<name>/request`,
        /// and its load is published on `planner/load/<name>` (default: host name and pid).
        #[arg(long)]
        name: Option<String>,
    },
    /// Build an instance from two published TRLB arrangement files.
    ImportTrlb {
        start: PathBuf,
        goal: PathBuf,
        #[arg(long)]
        robot: RobotModel,
        #[arg(short, long)]
        output: PathBuf,
    },
}

fn parse_point(s: &str) -> Result<Point, String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y, got `{s}`"))?;
    let p = Point::new(
        x.trim()
            .parse()
            .map_err(|e| format!("bad x in `{s}`: {e}"))?,
        y.trim()
            .parse()
            .map_err(|e| format!("bad y in `{s}`: {e}"))?,
    );
    if p.is_finite() {
        Ok(p)
    } else {
        Err(format!("robot start `{s}` is not finite"))
    }
}

/// A failure with its exit code and one-line message.
#[derive(Debug)]
struct Failure {
    code: u8,
    message: String,
}

fn invalid(message: impl std::fmt::Display) -> Failure {
    Failure {
        code: 2,
        message: message.to_string(),
    }
}

fn read(path: &Path) -> Result<String, Failure> {
    std::fs::read_to_string(path).map_err(|e| invalid(format!("{}: {e}", path.display())))
}

fn write(path: &Path, text: &str) -> Result<(), Failure> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| invalid(format!("{}: {e}", dir.display())))?;
    }
    std::fs::write(path, text).map_err(|e| invalid(format!("{}: {e}", path.display())))
}

fn load_problem(path: &Path) -> Result<Problem, Failure> {
    Problem::from_json(&read(path)?).map_err(|e| invalid(format!("{}: {e}", path.display())))
}

fn load_plan(path: &Path) -> Result<Plan, Failure> {
    Plan::from_json(&read(path)?).map_err(|e| invalid(format!("{}: {e}", path.display())))
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.cmd {
        Cmd::Solve {
            instance,
            algorithm,
            timeout,
            iterations,
            seed,
            no_goal_attempting,
            no_refinement,
            no_robot_in_state,
            no_stand_in_state,
            buffer_samples,
            paper,
            output,
        } => {
            if !(timeout.is_finite() && timeout > 0.0) {
                return Err(invalid(format!(
                    "--timeout must be a positive number of seconds, got {timeout}"
                )));
            }
            let problem = load_problem(&instance)?;
            let planner = algorithms::by_name(
                &algorithm,
                &AlgorithmOptions {
                    seed,
                    ablation: Ablation {
                        no_goal_attempting,
                        no_refinement,
                        no_robot_in_state,
                        no_stand_in_state,
                        buffer_samples,
                        paper,
                    },
                },
            )
            .map_err(invalid)?;
            let mut budget = Budget::timeout(Duration::from_secs_f64(timeout));
            budget.max_iterations = iterations;
            // A robot with a reach: the plan's stands (none otherwise).
            match algorithms::solve_with_stands(planner.as_ref(), &problem, &budget, &mut |_| {}) {
                Outcome::Solved(plan) => {
                    write(&output, &plan.to_json())?;
                    eprintln!(
                        "{}: {} actions, cost {:.3} (seed {seed})",
                        plan.algorithm,
                        plan.actions.len(),
                        plan.cost
                    );
                    Ok(())
                }
                Outcome::TimedOut { stopped_by } => Err(Failure {
                    code: 3,
                    message: format!(
                        "no plan found: {stopped_by} ({timeout} s budget, seed {seed})"
                    ),
                }),
                Outcome::Infeasible { reason } => Err(Failure {
                    code: 3,
                    message: format!("no plan found: {reason}"),
                }),
            }
        }
        Cmd::Validate { instance, plan } => {
            let problem = load_problem(&instance)?;
            let plan = load_plan(&plan)?;
            match planner::validate::validate(&problem, &plan) {
                Ok(cost) => {
                    println!("valid: {} actions, cost {cost:.6}", plan.actions.len());
                    Ok(())
                }
                Err(v) => Err(Failure {
                    code: 1,
                    message: format!("invalid plan: {v}"),
                }),
            }
        }
        Cmd::Render {
            instance,
            plan,
            output,
        } => {
            let problem = load_problem(&instance)?;
            let plan = plan.as_deref().map(load_plan).transpose()?;
            write(&output, &planner::render::svg(&problem, plan.as_ref()))
        }
        Cmd::Generate {
            objects,
            density,
            robot,
            width,
            height,
            robot_start,
            manipulation_cost,
            seed,
            reach,
            stop_cost,
            output,
        } => {
            let spec = GenSpec {
                objects,
                density,
                table: Table { width, height },
                robot,
                robot_start,
                manipulation_cost,
                seed,
                reach,
                stop_cost,
            };
            let p = instances::generate(&spec).map_err(invalid)?;
            write(&output, &p.to_json())
        }
        Cmd::Bench {
            config,
            output,
            threads,
            in_process,
        } => {
            let cfg =
                planner_cli::bench::BenchConfig::from_json(&read(&config)?).map_err(invalid)?;
            let threads = threads
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let n = if in_process {
                planner_cli::bench::run(&cfg, &output, threads)
            } else {
                let exe = std::env::current_exe()
                    .map_err(|e| invalid(format!("the planner binary's path: {e}")))?;
                planner_cli::bench::run_isolated(&cfg, &output, threads, &exe)
            }
            .map_err(invalid)?;
            eprintln!("planner: {n} runs done, results in {}", output.display());
            Ok(())
        }
        Cmd::BenchRun => {
            let mut text = String::new();
            std::io::Read::read_to_string(&mut std::io::stdin(), &mut text)
                .map_err(|e| invalid(format!("stdin: {e}")))?;
            let job: planner_cli::bench::ChildRun =
                serde_json::from_str(&text).map_err(|e| invalid(format!("bench-run job: {e}")))?;
            let res = planner_cli::bench::execute_child(&job);
            println!(
                "{}",
                serde_json::to_string(&res).map_err(|e| invalid(e.to_string()))?
            );
            Ok(())
        }
        Cmd::Report {
            results,
            output,
            reference,
            factors,
        } => {
            let rs = planner_cli::bench::read_results(&results).map_err(invalid)?;
            if rs.is_empty() {
                return Err(invalid(format!("{} holds no results", results.display())));
            }
            if let Some(f) = factors.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
                return Err(invalid(format!("--factors: {f} is not a positive number")));
            }
            let opts = planner_cli::bench::ReportOptions { reference, factors };
            for f in planner_cli::bench::report(&rs, &output, &opts).map_err(invalid)? {
                eprintln!("planner: wrote {}", f.display());
            }
            Ok(())
        }
        Cmd::Serve {
            robot_id,
            connect,
            listen,
            zenoh_config,
            workers,
            name,
        } => {
            let name = name.unwrap_or_else(planner_service::default_name);
            let name =
                planner_service::Name::new(&name).map_err(|e| invalid(format!("--name: {e}")))?;
            planner_service::serve_many(
                &robot_id,
                &connect,
                &listen,
                zenoh_config.as_deref(),
                workers.unwrap_or_else(planner_service::default_workers),
                &name,
            )
            .map_err(invalid)
        }
        Cmd::ImportTrlb {
            start,
            goal,
            robot,
            output,
        } => {
            let p = instances::load_trlb_pair(&start, &goal, robot).map_err(invalid)?;
            write(&output, &p.to_json())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("planner: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}
