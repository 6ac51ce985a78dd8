//! `operator`: sends commands to the executor and follows its status and events live.
//!
//! ```text
//! operator [--robot-id fetch] [--connect tcp/127.0.0.1:7447] submit TASK.json [--follow]
//! operator ... pause | resume | replan | abort | stop | status | follow
//! ```
//!
//! A task file is `{"task_id": ..., "goals": [{"name": ..., "position": [x, y]}]}` in the
//! world frame (`map`); the operator stamps it with the message header. `follow` prints
//! every event, and the bridge's progress on the goal in flight as it changes phase.
//!
//! While following, the executor is watched: its liveliness token (every instance) and its
//! heartbeats. When it has been gone (no token, or no heartbeat for a second) for
//! `--lost-after` seconds, `follow` says so and exits 3; an executor that comes back sooner
//! (restarted, resuming its task) is followed on.
//!
//! `status` reads through the executor's read-only key (`executor/view`), so viewers whose
//! access control allows only reading can use it, and `follow`; every other command goes to
//! `executor/command`. A command the router's access control denies is dropped without an
//! answer: the operator says, after its timeout, that access may be denied.
//!
//! Exit codes: 0 accepted (with `--follow` / `follow`: the task succeeded); 1 refused, or the
//! task ended failed or aborted; 2 usage error or no executor reachable; 3 the executor was
//! lost while following.

use clap::{Parser, Subcommand};
use executor::zenoh_io::heartbeat::LastBeat;
use executor::zenoh_io::presence::Presence;
use protocol::keys::Keys;
use protocol::operator::ObjectGoal;
use protocol::operator::{Event, OpCommand, OperatorCommand, State, Task};
use protocol::pubsub::subscribe;
use protocol::query::{QueryError, answering};
use protocol::session::{DEFAULT_ENDPOINT, ZenohConfig};
use protocol::{Header, VERSION};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// How long a command waits for the executor's answer (it answers at once).
const ANSWER_WITHIN: Duration = Duration::from_secs(5);

#[derive(Parser, Debug)]
#[command(
    name = "operator",
    version,
    about = "Operate the rearrangement executor"
)]
struct Cli {
    #[arg(long, default_value = "fetch")]
    robot_id: String,
    /// Router endpoint(s) (default tcp/127.0.0.1:7447, or the zenoh config file's).
    #[arg(long)]
    connect: Vec<String>,
    /// A standard zenoh JSON5 config file (TLS, authentication, ...) under --connect.
    #[arg(long)]
    zenoh_config: Option<String>,
    /// Seconds to wait for the executor to be reachable.
    #[arg(long, default_value_t = 10.0)]
    wait: f64,
    /// While following: seconds the executor may be gone (a restart) before giving up.
    #[arg(long, default_value_t = 10.0)]
    lost_after: f64,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Submit a task (JSON: {"task_id": ..., "goals": [{"name": ..., "position": [x, y]}]}).
    Submit {
        task: PathBuf,
        /// Follow status and events until the task ends.
        #[arg(long)]
        follow: bool,
    },
    Pause,
    Resume,
    Replan,
    Abort,
    /// Hold still where the robot is, holding what it holds, until resume or abort. Not an
    /// emergency stop: use the robot's run-stop for that.
    Stop,
    Status {
        /// Also the task's metrics as text: time per step kind, recoveries by rule, base
        /// walk, plan cost against the cost of what was carried out.
        #[arg(long)]
        metrics: bool,
    },
    /// Follow status and events until the current task ends.
    Follow,
}

/// A task as an operator writes it: the goals, in the world frame.
#[derive(serde::Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    task_id: String,
    goals: Vec<ObjectGoal>,
}

fn fail(code: u8, msg: impl std::fmt::Display) -> (u8, String) {
    (code, msg.to_string())
}

fn run(cli: Cli) -> Result<(), (u8, String)> {
    let keys = Keys::new(&cli.robot_id).map_err(|e| fail(2, e))?;
    let named = ZenohConfig {
        connect: (!cli.connect.is_empty()).then(|| cli.connect.clone()),
        config_file: cli.zenoh_config.clone(),
        ..ZenohConfig::default()
    };
    let defaults = ZenohConfig::client(&[DEFAULT_ENDPOINT.to_string()]);
    let session = protocol::session::layered(&defaults, &named)
        .and_then(protocol::session::open_config)
        .map_err(|e| fail(2, e))?;
    // Readiness by liveliness, not by sleeping.
    let deadline = Instant::now() + Duration::from_secs_f64(cli.wait);
    loop {
        let replies = session
            .liveliness()
            .get(keys.executor_alive())
            .timeout(Duration::from_millis(500))
            .wait()
            .map_err(|e| fail(2, e))?;
        if replies
            .recv_timeout(Duration::from_millis(700))
            .ok()
            .flatten()
            .is_some()
        {
            break;
        }
        if Instant::now() >= deadline {
            return Err(fail(
                2,
                format!("no executor for robot `{}` is reachable", cli.robot_id),
            ));
        }
    }
    let metrics = matches!(cli.cmd, Cmd::Status { metrics: true });
    let (command, follow) = match cli.cmd {
        Cmd::Submit { task, follow } => {
            let text = std::fs::read_to_string(&task)
                .map_err(|e| fail(2, format!("{}: {e}", task.display())))?;
            let file: TaskFile = serde_json::from_str(&text)
                .map_err(|e| fail(2, format!("{}: {e}", task.display())))?;
            // Said here, before sending, in the words the executor's decoder would use.
            if let Some(why) = protocol::codec::strict::id_problem("task_id", &file.task_id) {
                return Err(fail(2, format!("{}: {why}", task.display())));
            }
            let task = Task {
                task_id: file.task_id,
                header: Header::map(),
                goals: file.goals,
            };
            (Some(OpCommand::Submit { task }), follow)
        }
        Cmd::Pause => (Some(OpCommand::Pause), false),
        Cmd::Resume => (Some(OpCommand::Resume), false),
        Cmd::Replan => (Some(OpCommand::Replan), false),
        Cmd::Abort => (Some(OpCommand::Abort), false),
        Cmd::Stop => (Some(OpCommand::Stop), false),
        Cmd::Status { .. } => (Some(OpCommand::Status), false),
        Cmd::Follow => (None, true),
    };
    // Subscribe before sending so no event of the task is missed.
    let status_sub = subscribe(&session, &keys.typed().status()).map_err(|e| fail(2, e))?;
    let event_sub = subscribe(&session, &keys.typed().events()).map_err(|e| fail(2, e))?;
    let mut task_id = None;
    if let Some(command) = command {
        let cmd = OperatorCommand {
            v: VERSION,
            command_id: format!("op-{}-{}", std::process::id(), now_ms()),
            command,
        };
        // `status` reads through the read-only key, which viewers may query too.
        let typed = keys.typed();
        let door = match cmd.command {
            OpCommand::Status => typed.status_view(),
            _ => typed.operator_command(),
        };
        let key = door.key().to_string();
        let asked =
            protocol::query::call(&session, &door, "operator reply", &cmd, ANSWER_WITHIN, None)
                .and_then(|r| answering(r, "operator reply", &cmd.command_id));
        let r = match asked {
            Ok(Some(r)) => r,
            // No sample (an error reply, such as zenoh's own timeout, is not an answer).
            Ok(None) | Err(QueryError::Failed(_)) => {
                return Err(fail(
                    2,
                    format!(
                        "the executor did not answer `{key}` within {} s although it is \
                         alive: access may be denied (a router's access control drops a \
                         query its identity may not send, without an answer), or the \
                         executor is overloaded",
                        ANSWER_WITHIN.as_secs()
                    ),
                ));
            }
            Err(e @ (QueryError::Incompatible(_) | QueryError::Malformed(_))) => {
                return Err(fail(2, e));
            }
        };
        println!("{}", serde_json::to_string(&r).unwrap_or_default());
        if metrics {
            print!("{}", executor::readable::metrics_text(&r.status));
        }
        if !r.accepted {
            return Err(fail(
                1,
                format!("refused: {}", r.reason.unwrap_or_default()),
            ));
        }
        if let OpCommand::Submit { task } = &cmd.command {
            task_id = Some(task.task_id.clone());
        }
    }
    if !follow {
        return Ok(());
    }
    let (presence, _alive) =
        Presence::follow(&session, &keys.typed().executor_alive()).map_err(|e| fail(2, e))?;
    let (beat, _beats) =
        LastBeat::follow(&session, &keys.typed().executor_heartbeat()).map_err(|e| fail(2, e))?;
    let lost_after = Duration::from_secs_f64(cli.lost_after.max(0.0));
    let mut gone_since: Option<Instant> = None;
    let mut shown_phase: Option<(u64, String)> = None;
    loop {
        let gone = if !presence.is_up() {
            Some("its liveliness token is gone")
        } else if beat.stopped(Duration::from_secs(1)) {
            Some("its heartbeats stopped")
        } else {
            None
        };
        match (gone, gone_since) {
            (Some(why), None) => {
                eprintln!("operator: the executor is not there: {why}; waiting for it");
                gone_since = Some(Instant::now());
            }
            (Some(why), Some(t)) if t.elapsed() >= lost_after => {
                return Err(fail(
                    3,
                    format!(
                        "lost the executor: {why} for {:.1} s (crashed, hung, or the network \
                         is cut); the task may still be in its journal",
                        t.elapsed().as_secs_f64()
                    ),
                ));
            }
            (None, Some(_)) => {
                eprintln!("operator: the executor is back");
                gone_since = None;
            }
            _ => {}
        }
        while let Some(got) = event_sub.try_next() {
            if let Ok(e) = got.message {
                let obj = e.object.as_deref().unwrap_or("-");
                println!(
                    "event {:8.2}s {:<14} {:<10} {obj:<8} {}",
                    e.t,
                    e.step,
                    phase(&e),
                    e.detail
                );
            }
        }
        if let Some(got) = status_sub.next_within(Duration::from_millis(50))
            && let Ok(st) = got.message
        {
            let mine = task_id.is_none() || st.task_id == task_id;
            if let Some(p) = st.progress.as_ref().filter(|_| mine) {
                let key = (p.goal_id, p.phase.clone());
                if shown_phase.as_ref() != Some(&key) {
                    println!(
                        "progress goal {} {:<8} {:<12} {:3.0}%",
                        p.goal_id,
                        p.kind,
                        p.phase,
                        100.0 * p.fraction
                    );
                    shown_phase = Some(key);
                }
            }
            if mine && st.state.is_terminal() {
                // Print the remaining events first.
                std::thread::sleep(Duration::from_millis(100));
                while let Some(got) = event_sub.try_next() {
                    if let Ok(e) = got.message {
                        println!(
                            "event {:8.2}s {:<14} {:<10} {}",
                            e.t,
                            e.step,
                            phase(&e),
                            e.detail
                        );
                    }
                }
                println!("{}", serde_json::to_string(&st).unwrap_or_default());
                return if st.state == State::Succeeded {
                    Ok(())
                } else {
                    Err(fail(
                        1,
                        format!("task ended {:?}: {}", st.state, st.message),
                    ))
                };
            }
        }
    }
}

fn phase(e: &Event) -> String {
    match &e.phase {
        protocol::operator::EventPhase::Started => "started".into(),
        protocol::operator::EventPhase::Succeeded => "ok".into(),
        protocol::operator::EventPhase::Failed { reason } => format!("FAILED({reason})"),
    }
}

fn now_ms() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, msg)) => {
            eprintln!("operator: {msg}");
            ExitCode::from(code)
        }
    }
}
