//! The operator command servers: `executor/command`, where operators command, and
//! `executor/view`, which only answers `status` (so that a router's access control can let
//! viewers read without letting them command: `config/secure/`). Each is a
//! [`QueryServer`]: queries too large or beyond [`RateLimit::operator`] are refused, saying
//! so, before they are logged or parsed (each key has its own limit, so a flood of status
//! reads cannot crowd out an abort); a repeated command id gets its first answer again and
//! is not executed twice. A fresh command is offered to the machine's [`Gate`], and the
//! answer carries the verdict and the machine's status.

use crate::machine::commands::Gate;
use crate::wirelog::WireLog;
use protocol::keys::Keys;
use protocol::limits::RateLimit;
use protocol::operator::{OpCommand, OperatorCommand, OperatorReply};
use protocol::query::QueryServer;
use protocol::{VERSION, encode};
use std::sync::Arc;
use zenoh::{Session, Wait};

/// Which commands a key takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Door {
    /// `executor/command`: every command.
    Command,
    /// `executor/view`: `status` only.
    View,
}

/// Serves `executor/command` and `executor/view` until the session closes (module docs).
pub fn serve_operator(
    session: &Session,
    keys: &Keys,
    log: Arc<WireLog>,
    gate: Gate,
) -> Result<Vec<std::thread::JoinHandle<()>>, String> {
    [
        (keys.operator_command(), Door::Command),
        (keys.status_view(), Door::View),
    ]
    .into_iter()
    .map(|(key, door)| serve(session, key, door, log.clone(), gate.clone()))
    .collect()
}

fn serve(
    session: &Session,
    key: String,
    door: Door,
    log: Arc<WireLog>,
    gate: Gate,
) -> Result<std::thread::JoinHandle<()>, String> {
    let q = session
        .declare_queryable(&key)
        .wait()
        .map_err(|e| e.to_string())?;
    let server = QueryServer::new(key.clone(), "operator command")
        .with_limit(RateLimit::operator())
        .with_tap(log);
    Ok(std::thread::spawn(move || {
        let refuse = |_: &str, reason: String| {
            encode(&OperatorReply {
                v: VERSION,
                command_id: String::new(),
                accepted: false,
                reason: Some(reason),
                status: gate.status(),
            })
        };
        server.serve(&q, &refuse, |c: OperatorCommand| {
            let verdict = match (door, &c.command) {
                (Door::View, OpCommand::Status) | (Door::Command, _) => gate.offer(&c.command),
                (Door::View, other) => Err(format!(
                    "`{key}` is read-only (status): send `{}` on `executor/command`",
                    other.name()
                )),
            };
            encode(&OperatorReply {
                v: VERSION,
                command_id: c.command_id.clone(),
                accepted: verdict.is_ok(),
                reason: verdict.err(),
                status: gate.status(),
            })
        });
    }))
}
