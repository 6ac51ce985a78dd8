//! `executor`: runs rearrangement tasks on the robot over Zenoh (see docs/PROTOCOL.md).
//!
//! `executor [--config executor.toml] [--echo]`: opens the session (by default a router on
//! tcp/127.0.0.1:7447 that the planner service, the robot bridge and the operator connect
//! to), declares its liveliness token, serves operator commands and runs one task at a time.

use clap::Parser;
use executor::config::Config;
use executor::core::Executor;
use executor::wirelog::WireLog;
use executor::world::World;
use executor::zenoh_io::{self, Shared, ZenohPlanner, ZenohReporter, ZenohRobot};
use protocol::keys::Keys;
use protocol::operator::Status;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::channel;
use std::sync::{Arc, Mutex};
use zenoh::Wait;

#[derive(Parser, Debug)]
#[command(
    name = "executor",
    version,
    about = "Runs rearrangement plans on a Fetch-class robot"
)]
struct Cli {
    /// TOML configuration (unknown keys refused); defaults when absent.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print every event on stderr.
    #[arg(long)]
    echo: bool,
    /// Exit after this many tasks (default: run until killed).
    #[arg(long)]
    tasks: Option<u64>,
}

fn run(cli: Cli) -> Result<(), String> {
    let cfg = match &cli.config {
        Some(p) => Config::from_file(p).map_err(|e| e.to_string())?,
        None => Config::default(),
    };
    let keys = Keys::new(&cfg.robot_id).map_err(|e| e.to_string())?;
    let log = Arc::new(if cfg.log.is_empty() {
        WireLog::disabled()
    } else {
        WireLog::create(&PathBuf::from(&cfg.log)).map_err(|e| format!("log {}: {e}", cfg.log))?
    });
    let session = zenoh_io::open(&cfg.zenoh)?;
    let latest = Arc::new(Mutex::new(Status::idle()));
    let shared = Shared {
        latest: latest.clone(),
        busy: Arc::new(AtomicBool::new(false)),
    };
    let (ctl_tx, ctl_rx) = channel();
    let (task_tx, task_rx) = channel();
    let task_id = Arc::new(Mutex::new(String::new()));
    let robot = ZenohRobot::new(&session, &cfg, log.clone(), task_id.clone())?;
    let planner = ZenohPlanner::new(&session, &cfg, log.clone())?;
    let reporter = ZenohReporter::new(&session, &keys, log.clone(), latest, cli.echo)?;
    let _server = zenoh_io::serve_operator(
        &session,
        &keys,
        log.clone(),
        shared.clone(),
        World::new(cfg.clone()),
        ctl_tx,
        task_tx,
    )?;
    let _token = session
        .liveliness()
        .declare_token(keys.executor_alive())
        .wait()
        .map_err(|e| e.to_string())?;
    eprintln!(
        "executor: ready as {} on {:?}",
        keys.robot_id(),
        cfg.zenoh.listen
    );
    let mut ex = Executor::new(cfg, robot, planner, ctl_rx, Box::new(reporter));
    let mut done = 0u64;
    while let Ok(task) = task_rx.recv() {
        *task_id.lock().unwrap_or_else(|p| p.into_inner()) = task.task_id.clone();
        let s = ex.run_task(&task);
        eprintln!(
            "executor: task {} {:?}: {} (replans {}, faults recovered {})",
            task.task_id, s.state, s.message, s.replans, s.faults_recovered
        );
        shared.busy.store(false, Ordering::SeqCst);
        done += 1;
        if cli.tasks.is_some_and(|n| done >= n) {
            break;
        }
    }
    session.close().wait().map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("executor: {e}");
            ExitCode::from(2)
        }
    }
}
