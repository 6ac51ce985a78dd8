//! Simulated planning clients for the planner-load benchmark
//! (`tests/e2e/bench_planner_load.py`, `scripts/bench-planner-load.sh`): `--clients` threads,
//! each with the executor's own planner adapter (`ZenohPlanner`, which chooses a service by
//! load as an executor does; `--service NAME` pins one), each sending `--rounds` requests one
//! after the other. Waits (bounded) until it has heard `--services` services' loads, then
//! prints one JSON line per request: `{"client", "round", "latency_s", "service", "error"}`.
//!
//! ```text
//! plan_clients --connect EP --robot-id R --problem FILE --clients 16 --rounds 4
//!     --budget 0.5 --services 2
//! ```

use clap::Parser;
use executor::capabilities::{PlanRequest, PlanService};
use executor::config::Config;
use executor::wirelog::WireLog;
use executor::zenoh_io::planner::ZenohPlanner;
use protocol::{Header, VERSION};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Parser, Debug)]
struct Args {
    #[arg(long)]
    connect: String,
    #[arg(long)]
    robot_id: String,
    /// An instance in the planner's format.
    #[arg(long)]
    problem: std::path::PathBuf,
    #[arg(long, default_value_t = 1)]
    clients: usize,
    #[arg(long, default_value_t = 4)]
    rounds: usize,
    #[arg(long, default_value_t = 0.5)]
    budget: f64,
    /// How many services' loads to hear before the first request.
    #[arg(long, default_value_t = 1)]
    services: usize,
    /// Pin every client to this service.
    #[arg(long)]
    service: Option<String>,
}

fn main() -> Result<(), String> {
    let args = Args::parse();
    let text = std::fs::read_to_string(&args.problem).map_err(|e| e.to_string())?;
    let problem: planner::Instance = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let mut cfg = Config {
        robot_id: args.robot_id.clone(),
        ..Config::default()
    };
    cfg.planner.service = args.service.clone();
    let session = executor::zenoh_io::open(&protocol::session::ZenohConfig::client(
        std::slice::from_ref(&args.connect),
    ))?;
    let log = Arc::new(WireLog::disabled());
    let mut planners = Vec::new();
    for _ in 0..args.clients {
        planners.push(ZenohPlanner::new(&session, &cfg, log.clone())?);
    }
    if args.service.is_none() {
        let deadline = Instant::now() + Duration::from_secs(10);
        while planners
            .iter()
            .any(|p| p.services_heard(Instant::now()) < args.services)
        {
            if Instant::now() > deadline {
                return Err(format!(
                    "{} services' loads not heard in 10 s",
                    args.services
                ));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let out = std::sync::Mutex::new(std::io::stdout());
    std::thread::scope(|s| {
        for (c, mut planner) in planners.into_iter().enumerate() {
            let (problem, out, args) = (&problem, &out, &args);
            s.spawn(move || {
                for r in 0..args.rounds {
                    let req = PlanRequest {
                        v: VERSION,
                        request_id: format!("c{c}-r{r}"),
                        header: Header::table(),
                        problem: problem.clone(),
                        algorithm: "strap".into(),
                        timeout_s: args.budget,
                        iterations: None,
                        seed: (c * 1000 + r) as u64,
                        warm_start: None,
                    };
                    let t0 = Instant::now();
                    let got = planner.plan(&req);
                    let latency = t0.elapsed().as_secs_f64();
                    let (service, error) = match &got {
                        Ok(plan) => (plan.stats.get("service").cloned(), None),
                        Err(e) => (None, Some(e.to_string())),
                    };
                    let line = serde_json::json!({
                        "client": c, "round": r, "latency_s": latency,
                        "service": service, "error": error,
                    });
                    use std::io::Write;
                    let mut o = out.lock().unwrap_or_else(|p| p.into_inner());
                    let _ = writeln!(o, "{line}");
                }
            });
        }
    });
    Ok(())
}
