//! `executor`: runs rearrangement tasks on the robot over Zenoh (see docs/PROTOCOL.md).
//!
//! `executor [--config executor.toml] [--echo]`: opens the session (by default a router on
//! tcp/127.0.0.1:7447 that the planner service, the robot bridge and the operator connect
//! to), declares its liveliness token, serves operator commands and runs one task at a time.
//!
//! SIGTERM or Ctrl-C: the goal in flight is cancelled (the bridge stops the robot) and the
//! process exits within [`EXIT_WITHIN`], whatever state the Zenoh session is in.

use clap::Parser;
use executor::config::Config;
use executor::journal::Journal;
use executor::machine::Executor;
use executor::machine::commands::{Gate, accept_task};
use executor::wirelog::WireLog;
use executor::world::World;
use executor::zenoh_io::{
    self, operator::serve_operator, planner::ZenohPlanner, reporter::ZenohReporter,
    robot::ZenohRobot,
};
use protocol::keys::Keys;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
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
    /// A standard zenoh JSON5 config file under the `[zenoh]` table (its `config_file`).
    #[arg(long)]
    zenoh_config: Option<String>,
}

fn run(cli: Cli) -> Result<(), String> {
    let mut cfg = match &cli.config {
        Some(p) => Config::from_file(p).map_err(|e| e.to_string())?,
        None => Config::default(),
    };
    if let Some(f) = &cli.zenoh_config {
        cfg.zenoh.config_file = Some(f.clone());
    }
    let keys = Keys::new(&cfg.robot_id).map_err(|e| e.to_string())?;
    let mut log = if cfg.log.is_empty() {
        WireLog::disabled()
    } else {
        WireLog::open(&PathBuf::from(&cfg.log), cfg.log_max_bytes, cfg.log_keep)
            .map_err(|e| format!("log {}: {e}", cfg.log))?
    };
    if !cfg.recording.is_empty() {
        let recorder =
            executor::recording::Recorder::new(&PathBuf::from(&cfg.recording), cfg.scene())
                .map_err(|e| format!("recording {}: {e}", cfg.recording))?;
        log = log.with_sink(Box::new(recorder));
    }
    if !cfg.live.listen.is_empty() {
        // Under the secure profile (mutual TLS on its links) the view stays on loopback.
        let secure = protocol::session::zenoh_config(&cfg.zenoh)?
            .get_json("transport/link/tls/enable_mtls")
            .is_ok_and(|v| v == "true");
        let addr = executor::live::check_listen(&cfg.live.listen, cfg.live.allow_remote, secure)
            .map_err(|e| e.to_string())?;
        let live = executor::live::Live::start(addr, cfg.scene())
            .map_err(|e| format!("live view on {addr}: {e}"))?;
        eprintln!(
            "executor: live view (Foxglove WebSocket) on ws://{}",
            live.addr()
        );
        log = log.with_sink(Box::new(live));
    }
    let log = Arc::new(log);
    let journal = match cfg.journal_path() {
        Some(p) => Some(Journal::open(&p, cfg.journal_max_bytes)?),
        None => None,
    };
    let session = zenoh_io::open(&cfg.zenoh)?;
    let (gate, ctl_rx, task_rx) = Gate::new(World::new(cfg.clone()));
    let robot = ZenohRobot::new(&session, &cfg, log.clone())?;
    on_signal_cancel_and_exit(robot.cancel_handle())?;
    let planner = ZenohPlanner::new(&session, &cfg, log.clone())?;
    let reporter = ZenohReporter::new(&session, &keys, log.clone(), cli.echo)?;
    let _server = serve_operator(&session, &keys, log.clone(), gate.clone())?;
    // Our heartbeat runs on its own thread, so it stops only when the process does.
    let _heartbeat =
        zenoh_io::heartbeat::Beat::start(&session, &keys.typed().executor_heartbeat(), "executor")?;
    let _token = protocol::session::declare_alive(&session, &keys.typed().executor_alive())?;
    let listening = protocol::session::locators(&session);
    eprintln!(
        "executor: ready as {} listening on {listening:?}",
        keys.robot_id()
    );
    let mut ex =
        Executor::new(cfg, robot, planner, ctl_rx, Box::new(reporter)).with_gate(gate.clone());
    let mut unfinished = None;
    if let Some(o) = journal {
        for w in &o.warnings {
            eprintln!("executor: {w}");
        }
        unfinished = o.unfinished;
        ex = ex.with_journal(o.journal);
    }
    let report = |task: &str, s: &protocol::operator::Status| {
        eprintln!(
            "executor: task {task} {:?}: {} (replans {}, faults recovered {})",
            s.state, s.message, s.replans, s.faults_recovered
        );
    };
    let mut done = 0u64;
    // A task a dead executor left running is finished first, without being resubmitted; the
    // journal is outside input, so the task is checked like a submitted one.
    if let Some(r) = unfinished {
        match accept_task(ex.world(), r.task.clone()) {
            Ok(task) => {
                eprintln!(
                    "executor: resuming task {} from the journal",
                    r.task.task_id
                );
                gate.set_busy();
                let s = ex.resume(&task, &r);
                report(&r.task.task_id, &s);
                done += 1;
            }
            Err(e) => eprintln!(
                "executor: not resuming journaled task {}: {e}",
                r.task.task_id
            ),
        }
    }
    while cli.tasks.is_none_or(|n| done < n) {
        let Ok(task) = task_rx.recv() else { break };
        let s = ex.run_accepted(&task);
        report(&task.task().task_id, &s);
        done += 1;
    }
    session.close().wait().map_err(|e| e.to_string())
}

/// The process exits this long after SIGTERM or Ctrl-C at the latest.
const EXIT_WITHIN: std::time::Duration = std::time::Duration::from_millis(1500);

/// On SIGTERM or Ctrl-C: cancel the goal in flight (bounded) and exit. A thread of its own,
/// so a machine blocked in a step, or a session whose router is gone, cannot delay it.
fn on_signal_cancel_and_exit(
    cancel: executor::zenoh_io::robot::CancelHandle,
) -> Result<(), String> {
    std::thread::spawn(move || {
        if let Err(e) = protocol::session::wait_for_termination() {
            // No signal can reach this process as meant: say so, and serve on (a kill ends it).
            eprintln!("executor: cannot wait for SIGTERM: {e}");
            return;
        }
        // The cancel gets most of the time; exit regardless of its answer.
        let t = std::thread::spawn(move || cancel.cancel(EXIT_WITHIN / 2));
        let deadline = std::time::Instant::now() + EXIT_WITHIN;
        while !t.is_finished() && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        match t.is_finished().then(|| t.join().ok().flatten()).flatten() {
            Some(g) => eprintln!("executor: signalled; cancelled goal {g}; exiting"),
            None => eprintln!("executor: signalled; exiting"),
        }
        std::process::exit(0);
    });
    Ok(())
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
