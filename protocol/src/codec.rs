//! The one codec: JSON (sent with zenoh's `APPLICATION_JSON` encoding), with the size and
//! the version checked on every decode. serde_json refuses nesting deeper than 128, so no
//! payload can exhaust the stack.
//!
//! The parse is strict where JSON parsers differ ([`strict`]): a key twice in one object,
//! a number that is not finite (`NaN`, `Infinity`, `1e999`) and an id that is not a short
//! printable identifier are refused, with the reasons the Python decoder gives word for word
//! (`bridges/rearrange_bridges/protocol.py`; both checked against
//! `protocol/fixtures/refusals.json`).

pub mod strict;

use crate::VERSION;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::borrow::Cow;
use thiserror::Error;

/// The largest payload any message may have (bytes): a plan for the largest task allowed
/// (`limits::MAX_OBJECTS`) is a few tens of kilobytes, so this refuses only what no peer
/// of this protocol sends, before any parsing.
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;

/// The largest zenoh message a link accepts (`transport/link/rx/max_message_size`, set by
/// every process's defaults and every shipped profile file): [`MAX_MESSAGE_BYTES`] of
/// payload plus 64 KiB for the key, attachment and framing. zenoh's own default is 1 GiB,
/// so without it one query can make a process reassemble a gigabyte before any check of
/// ours sees a byte.
pub const MAX_LINK_MESSAGE_BYTES: usize = MAX_MESSAGE_BYTES + (64 << 10);

/// Why bytes did not decode into a message.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CodecError {
    #[error("{what} message of {size} bytes is over the {max}-byte limit")]
    TooLarge {
        what: Cow<'static, str>,
        size: usize,
        max: usize,
    },
    #[error("malformed {what} message: {reason}")]
    Malformed {
        what: Cow<'static, str>,
        reason: String,
    },
    #[error("{what} message has protocol version {found}, this build speaks {VERSION}")]
    Version { what: Cow<'static, str>, found: u64 },
}

/// Encodes a message as JSON bytes.
pub fn encode<T: Serialize>(msg: &T) -> Vec<u8> {
    serde_json::to_vec(msg).expect("protocol messages always serialise")
}

/// Decodes a message of kind `what`, refusing other protocol versions first so a version
/// mismatch is reported as such, not as a missing field.
/// `what` names the message in errors (a literal, or a name made at run time).
pub fn decode<T: DeserializeOwned>(
    what: impl Into<Cow<'static, str>>,
    bytes: &[u8],
) -> Result<T, CodecError> {
    let what = what.into();
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(CodecError::TooLarge {
            what,
            size: bytes.len(),
            max: MAX_MESSAGE_BYTES,
        });
    }
    let v = match strict::parse(bytes) {
        Ok(v) => v,
        Err(reason) => return Err(CodecError::Malformed { what, reason }),
    };
    match v.get("v").and_then(serde_json::Value::as_u64) {
        Some(x) if x == VERSION as u64 => {}
        Some(found) => return Err(CodecError::Version { what, found }),
        None => {
            return Err(CodecError::Malformed {
                what,
                reason: "missing protocol version field `v`".into(),
            });
        }
    }
    serde_json::from_value(v).map_err(|e| CodecError::Malformed {
        what,
        reason: e.to_string(),
    })
}
