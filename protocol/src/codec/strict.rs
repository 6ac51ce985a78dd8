//! The strict JSON parse under [`super::decode`]: what `serde_json::Value` would take
//! silently, or what another language's parser would take, refused with one reason each.
//!
//! - **A key twice in one object**: `Value` keeps the last one and Python's `json` does too,
//!   so two parsers of one payload could act on different values (``duplicate key `k` ``).
//! - **Non-finite numbers**: JSON has none, but Python's `json` reads `NaN`, `Infinity` and
//!   `-Infinity`, and `1e999` overflows to infinity there (`deadline_s: Infinity` would
//!   remove a goal's deadline). serde_json refuses all four; the reason is made the same
//!   ([`NON_FINITE`]).
//! - **Ids**: every string field whose name ends in `_id` (`task_id`, `command_id`,
//!   `request_id`, `frame_id`) holds 1 to [`MAX_ID_CHARS`] printable ASCII characters and
//!   no space, so an id printed on a terminal or into a log line cannot carry a newline or
//!   an escape sequence. `request_id` may also be empty: the refusal of a request too
//!   broken to read its id carries none.
//!
//! The reasons carry no position and no copy of the offending text.

use serde::de::{DeserializeSeed, Error as _, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};
use std::fmt;

/// The longest id accepted (characters).
pub const MAX_ID_CHARS: usize = 128;

/// The reason for a non-finite number.
pub const NON_FINITE: &str = "non-finite number";

/// Parses `bytes` as one JSON value, strictly (module docs); the error is the reason.
pub fn parse(bytes: &[u8]) -> Result<Value, String> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let v = Strict
        .deserialize(&mut de)
        .and_then(|v| de.end().map(|()| v))
        .map_err(|e| reason(&e, bytes))?;
    check_ids(&v)?;
    Ok(v)
}

/// Whether `id` is a short printable identifier (module docs).
pub fn is_identifier(id: &str) -> bool {
    (1..=MAX_ID_CHARS).contains(&id.len()) && id.bytes().all(|b| b.is_ascii_graphic())
}

/// Why the id `id` in field `field` is refused, if it is (module docs): the one wording,
/// for the decoders and for a tool that checks an id before it sends it.
pub fn id_problem(field: &str, id: &str) -> Option<String> {
    let empty_request = field == "request_id" && id.is_empty();
    (!(is_identifier(id) || empty_request)).then(|| {
        format!(
            "`{field}` is not a short printable identifier (1 to {MAX_ID_CHARS} printable \
             ASCII characters, no spaces)"
        )
    })
}

fn check_ids(v: &Value) -> Result<(), String> {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if let (true, Value::String(id)) = (k.ends_with("_id"), x)
                    && let Some(why) = id_problem(k, id)
                {
                    return Err(why);
                }
                check_ids(x)?;
            }
            Ok(())
        }
        Value::Array(a) => a.iter().try_for_each(check_ids),
        _ => Ok(()),
    }
}

/// serde_json's error as a reason: a non-finite number named as such, the rest without
/// their position (the message alone).
fn reason(e: &serde_json::Error, bytes: &[u8]) -> String {
    let text = e.to_string();
    let msg = match text.rfind(" at line ") {
        Some(i) => &text[..i],
        None => &text,
    };
    if msg == "number out of range" || non_finite_at(bytes, e.line(), e.column()) {
        return NON_FINITE.into();
    }
    msg.to_string()
}

/// Whether a `NaN`, `Infinity` or `-Infinity` literal is where serde_json stopped (line and
/// column 1-based; the column is at or just past the token's first character).
fn non_finite_at(bytes: &[u8], line: usize, column: usize) -> bool {
    let Some(start) = bytes
        .split(|&b| b == b'\n')
        .take(line.saturating_sub(1))
        .map(|l| l.len() + 1)
        .try_fold(0usize, |a, n| a.checked_add(n))
    else {
        return false;
    };
    let col = start + column.saturating_sub(1);
    [col.saturating_sub(1), col].iter().any(|&i| {
        let rest = bytes.get(i..).unwrap_or_default();
        [&b"NaN"[..], b"Infinity", b"-Infinity"]
            .iter()
            .any(|t| rest.starts_with(t))
    })
}

/// A `Value` that refuses a key twice in one object.
struct Strict;

impl<'de> DeserializeSeed<'de> for Strict {
    type Value = Value;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Strict {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, b: bool) -> Result<Value, E> {
        Ok(Value::Bool(b))
    }
    fn visit_i64<E>(self, n: i64) -> Result<Value, E> {
        Ok(n.into())
    }
    fn visit_u64<E>(self, n: u64) -> Result<Value, E> {
        Ok(n.into())
    }
    fn visit_f64<E: serde::de::Error>(self, x: f64) -> Result<Value, E> {
        serde_json::Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| E::custom(NON_FINITE))
    }
    fn visit_str<E>(self, s: &str) -> Result<Value, E> {
        Ok(Value::String(s.to_owned()))
    }
    fn visit_string<E>(self, s: String) -> Result<Value, E> {
        Ok(Value::String(s))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut out = Vec::new();
        while let Some(x) = seq.next_element_seed(Strict)? {
            out.push(x);
        }
        Ok(Value::Array(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut out = Map::new();
        while let Some(k) = map.next_key::<String>()? {
            if out.contains_key(&k) {
                return Err(A::Error::custom(format_args!("duplicate key `{k}`")));
            }
            let v = map.next_value_seed(Strict)?;
            out.insert(k, v);
        }
        Ok(Value::Object(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_json_parsers_disagree_on_is_refused_with_one_reason() {
        for (text, why) in [
            (r#"{"a": NaN}"#, NON_FINITE),
            (r#"{"a": Infinity}"#, NON_FINITE),
            (r#"{"a": -Infinity}"#, NON_FINITE),
            ("{\n  \"a\": 1,\n  \"b\": [1e999]\n}", NON_FINITE),
            ("{\n  \"a\": 1,\n  \"b\": [NaN]\n}", NON_FINITE),
            (r#"{"a": -1e999}"#, NON_FINITE),
            (r#"{"a": 1, "b": {"c": 1, "c": 2}}"#, "duplicate key `c`"),
            (
                r#"{"task_id": "a\nb"}"#,
                "`task_id` is not a short printable identifier",
            ),
            (r#"[{"command_id": "\u001b[2J"}]"#, "`command_id` is not"),
            (r#"{"task_id": "two words"}"#, "`task_id` is not"),
            (r#"{"task_id": ""}"#, "`task_id` is not"),
            (r#"{"task_id": "é"}"#, "`task_id` is not"),
        ] {
            let e = parse(text.as_bytes()).unwrap_err();
            assert!(e.starts_with(why), "{text}: {e}");
            assert!(!e.contains("line"), "no position: {e}");
        }
        let long = format!(r#"{{"task_id": "{}"}}"#, "x".repeat(MAX_ID_CHARS + 1));
        assert!(parse(long.as_bytes()).is_err());
        for ok in [
            r#"{"a": 1.5e300, "b": "NaN", "c": [-0.0]}"#,
            r#"{"request_id": "", "task_id": "task-1/plan-2", "goal_id": 7}"#,
        ] {
            assert!(parse(ok.as_bytes()).is_ok(), "{ok}");
        }
        let max = format!(r#"{{"task_id": "{}"}}"#, "x".repeat(MAX_ID_CHARS));
        assert!(parse(max.as_bytes()).is_ok());
        // Not JSON at all: serde_json's message, without its position.
        assert_eq!(parse(b"{nope").unwrap_err(), "key must be a string");
    }
}
