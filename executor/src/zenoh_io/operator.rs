//! The operator command servers: `executor/command`, where operators command, and
//! `executor/view`, which only answers `status` (so that a router's access control can let
//! viewers read without letting them command: `config/secure/`). Each is a
//! [`QueryServer`]: queries too large or beyond the key's limit ([`RateLimit::operator`] for
//! commands, the looser [`RateLimit::status_reads`] for status) are refused, saying so,
//! before they are logged or parsed (each key has its own limit, so a flood of status reads
//! cannot crowd out an abort), and queries are handed over without ever blocking
//! zenoh's receiving thread ([`Incoming`]); a repeated command id gets its first answer again and
//! is not executed twice. A fresh command is offered to the machine's [`Gate`], and the
//! answer carries the verdict and the machine's status.

use crate::machine::commands::Gate;
use crate::wirelog::WireLog;
use protocol::keys::Keys;
use protocol::limits::RateLimit;
use protocol::operator::{OpCommand, OperatorCommand, OperatorReply};
use protocol::query::{Incoming, QueryServer};
use protocol::{VERSION, encode};
use std::sync::Arc;
use zenoh::Session;

/// Queries waiting for the command thread, per key: past it a query is dropped at once,
/// unanswered, rather than blocking zenoh's receiving thread (`protocol::query::Incoming`).
/// zenoh's own FIFO held as many (and then blocked): a burst up to this size is still
/// answered, each past the rate limit with a refusal that says so.
const QUEUE: usize = 256;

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
    let full_key = key.clone();
    let q = Incoming::declare(
        session,
        std::slice::from_ref(&key),
        false,
        QUEUE,
        move |q, n| {
            // Dropped unanswered (the asker's query ends), said at 1, 10, 100... drops so a
            // flood cannot flood stderr too.
            if 10u64.pow(n.ilog10()) == n {
                eprintln!("{full_key}: {n} queries dropped, the queue of {QUEUE} was full");
            }
            drop(q);
        },
    )?;
    let limit = match door {
        Door::Command => RateLimit::operator(),
        Door::View => RateLimit::status_reads(),
    };
    let server = QueryServer::new(key.clone(), "operator command")
        .with_limit(limit)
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
        server.serve(q, &refuse, |c: OperatorCommand| {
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
