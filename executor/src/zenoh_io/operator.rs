//! The operator command server: decodes each query on `executor/command`, asks the
//! machine's [`Gate`] whether to accept it, and answers at once with the verdict and the
//! machine's status. A repeated command id gets its first answer again and is not executed
//! twice (the last [`ReplyCache::CAPACITY`] answers are kept). Commands beyond
//! [`RateLimit::operator`] are refused, saying so, before they are decoded.

use crate::machine::commands::Gate;
use crate::wirelog::{Dir, WireLog};
use protocol::keys::Keys;
use protocol::limits::RateLimit;
use protocol::operator::{OperatorCommand, OperatorReply};
use protocol::{ReplyCache, VERSION, decode, encode};
use std::sync::Arc;
use zenoh::bytes::Encoding;
use zenoh::{Session, Wait};

/// Serves `executor/command` until the session closes: answers every query at once with
/// accepted/rejected and the status; forwards accepted commands. A repeated command id gets
/// its first answer again and is not executed twice.
pub fn serve_operator(
    session: &Session,
    keys: &Keys,
    log: Arc<WireLog>,
    gate: Gate,
) -> Result<std::thread::JoinHandle<()>, String> {
    let q = session
        .declare_queryable(keys.operator_command())
        .wait()
        .map_err(|e| e.to_string())?;
    let key = keys.operator_command();
    Ok(std::thread::spawn(move || {
        let mut answered = ReplyCache::default();
        let mut limit = RateLimit::operator();
        while let Ok(query) = q.recv() {
            let bytes = query
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            log.record(Dir::In, &key, &bytes);
            let reply = if !limit.take(std::time::Instant::now()) {
                // Refused before decoding: a flood costs this loop as little as it can.
                encode(&OperatorReply {
                    v: VERSION,
                    command_id: String::new(),
                    accepted: false,
                    reason: Some(limit.refusal()),
                    status: gate.status(),
                })
            } else {
                match decode::<OperatorCommand>("operator command", &bytes) {
                    Err(e) => encode(&OperatorReply {
                        v: VERSION,
                        command_id: String::new(),
                        accepted: false,
                        reason: Some(e.to_string()),
                        status: gate.status(),
                    }),
                    Ok(c) => match answered.get(&c.command_id) {
                        Some(prev) => {
                            eprintln!(
                                "executor: duplicate command id {}; answering again",
                                c.command_id
                            );
                            prev.to_vec()
                        }
                        None => {
                            let verdict = gate.offer(&c.command);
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
