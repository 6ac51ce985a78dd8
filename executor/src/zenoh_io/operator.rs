//! The operator command servers: `executor/command`, where operators command, and
//! `executor/view`, which only answers `status` (so that a router's access control can let
//! viewers read without letting them command: `config/secure/`). Each decodes every query,
//! asks the machine's [`Gate`] whether to accept it, and answers at once with the verdict
//! and the machine's status. A repeated command id gets its first answer again and is not
//! executed twice (the last [`ReplyCache::CAPACITY`] answers are kept). Queries beyond
//! [`RateLimit::operator`] are refused, saying so, before they are decoded; each key has its
//! own limit, so a flood of status reads cannot crowd out an abort.

use crate::machine::commands::Gate;
use crate::wirelog::{Dir, WireLog};
use protocol::keys::Keys;
use protocol::limits::RateLimit;
use protocol::operator::{OpCommand, OperatorCommand, OperatorReply};
use protocol::{ReplyCache, VERSION, decode, encode};
use std::sync::Arc;
use zenoh::bytes::Encoding;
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
    Ok(std::thread::spawn(move || {
        let mut answered = ReplyCache::default();
        let mut limit = RateLimit::operator();
        while let Ok(query) = q.recv() {
            let bytes = query
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            log.record(Dir::In, &key, &bytes);
            let refusal = |reason: String| {
                encode(&OperatorReply {
                    v: VERSION,
                    command_id: String::new(),
                    accepted: false,
                    reason: Some(reason),
                    status: gate.status(),
                })
            };
            let reply = if !limit.take(std::time::Instant::now()) {
                // Refused before decoding: a flood costs this loop as little as it can.
                refusal(limit.refusal())
            } else {
                match decode::<OperatorCommand>("operator command", &bytes) {
                    Err(e) => refusal(e.to_string()),
                    Ok(c) => match answered.get(&c.command_id) {
                        Some(prev) => {
                            eprintln!(
                                "executor: duplicate command id {}; answering again",
                                c.command_id
                            );
                            prev.to_vec()
                        }
                        None => {
                            let verdict = match (door, &c.command) {
                                (Door::View, OpCommand::Status) | (Door::Command, _) => {
                                    gate.offer(&c.command)
                                }
                                (Door::View, other) => Err(format!(
                                    "`{key}` is read-only (status): send `{}` on \
                                     `executor/command`",
                                    other.name()
                                )),
                            };
                            let r = encode(&OperatorReply {
                                v: VERSION,
                                command_id: c.command_id.clone(),
                                accepted: verdict.is_ok(),
                                reason: verdict.err(),
                                status: gate.status(),
                            });
                            answered.put(c.command_id, r.clone());
                            r
                        }
                    },
                }
            };
            log.record(Dir::Out, &key, &reply);
            if let Err(e) = query
                .reply(query.key_expr().clone(), reply)
                .encoding(Encoding::APPLICATION_JSON)
                .wait()
            {
                eprintln!("executor: cannot answer an operator command: {e}");
            }
        }
    }))
}
