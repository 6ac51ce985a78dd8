//! Every decoder of every message, fed random bytes, mutated fixture bytes and arbitrary JSON
//! values: a `CodecError` naming the message, never a panic; and fed a fixture with any of
//! its numbers made non-finite or any of its keys repeated, the refusal itself, by its
//! reason (`protocol::codec::strict`). proptest, with its seed from the
//! failure-persistence file off, so a failure prints the case to reproduce.

mod common;
use common::{decode_as, dir, stems};
use proptest::prelude::*;
use protocol::codec::MAX_MESSAGE_BYTES;
use protocol::{CodecError, VERSION};

fn names() -> Vec<String> {
    stems(VERSION)
}

fn fixture(name: &str) -> Vec<u8> {
    std::fs::read(dir(VERSION).join(format!("{name}.json"))).unwrap()
}

/// Decodes `bytes` as every message type; any outcome but a panic is fine.
fn every_decoder(bytes: &[u8]) {
    for n in names() {
        let _ = decode_as(&n, bytes);
    }
}

#[derive(Clone, Debug)]
enum Op {
    Flip(usize, u8),
    Cut(usize),
    Insert(usize, u8),
    Dup(usize),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Op::Flip(i, b)),
        any::<usize>().prop_map(Op::Cut),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Op::Insert(i, b)),
        any::<usize>().prop_map(Op::Dup),
    ]
}

fn mutate(mut b: Vec<u8>, ops: &[Op]) -> Vec<u8> {
    for o in ops {
        let at = |i: usize, n: usize| if n == 0 { 0 } else { i % n };
        match *o {
            Op::Flip(i, x) if !b.is_empty() => {
                let k = at(i, b.len());
                b[k] ^= x.max(1);
            }
            Op::Cut(i) => b.truncate(at(i, b.len() + 1)),
            Op::Insert(i, x) => b.insert(at(i, b.len() + 1), x),
            Op::Dup(i) => {
                let k = at(i, b.len() + 1);
                let chunk: Vec<u8> = b[k..(k + 16).min(b.len())].to_vec();
                b.splice(k..k, chunk);
            }
            _ => {}
        }
    }
    b
}

fn json_value() -> impl Strategy<Value = serde_json::Value> {
    use serde_json::Value;
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(Value::from),
        any::<f64>()
            .prop_map(|f| serde_json::Number::from_f64(f).map_or(Value::Null, Value::Number)),
        "[a-z_]{0,8}".prop_map(Value::String),
    ];
    leaf.prop_recursive(4, 32, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{1,10}", inner, 0..6)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic_a_decoder(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        every_decoder(&bytes);
    }

    #[test]
    fn mutated_fixtures_never_panic_a_decoder(
        which in any::<prop::sample::Index>(),
        ops in prop::collection::vec(op(), 1..6),
    ) {
        let ns = names();
        let n = which.get(&ns);
        every_decoder(&mutate(fixture(n), &ops));
    }

    #[test]
    fn arbitrary_json_never_panics_a_decoder(v in json_value(), with_version in any::<bool>()) {
        let v = match v {
            serde_json::Value::Object(mut m) if with_version => {
                m.insert("v".into(), VERSION.into());
                serde_json::Value::Object(m)
            }
            v => v,
        };
        every_decoder(&serde_json::to_vec(&v).unwrap());
    }
}

/// The byte ranges of the number values in a fixture's text (after `: `, `[` or `, `).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = (b[i].is_ascii_digit() || b[i] == b'-')
            && i > 0
            && matches!(b[..i].trim_ascii_end().last(), Some(b':' | b'[' | b','));
        if starts {
            let end = (i..b.len())
                .find(|&j| !matches!(b[j], b'0'..=b'9' | b'.' | b'e' | b'E' | b'+' | b'-'))
                .unwrap_or(b.len());
            out.push((i, end));
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

/// `v` as JSON text with the `nth` key met (depth first) written twice.
fn with_key_twice(v: &serde_json::Value, nth: &mut usize, out: &mut String) {
    use serde_json::Value;
    match v {
        Value::Object(m) => {
            out.push('{');
            let mut first = true;
            for (k, x) in m {
                let twice = *nth == 0;
                *nth = nth.wrapping_sub(1);
                for _ in 0..if twice { 2 } else { 1 } {
                    if !first {
                        out.push(',');
                    }
                    first = false;
                    out.push_str(&serde_json::to_string(k).unwrap());
                    out.push(':');
                    with_key_twice(x, nth, out);
                }
            }
            out.push('}');
        }
        Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                with_key_twice(x, nth, out);
            }
            out.push(']');
        }
        x => out.push_str(&x.to_string()),
    }
}

fn keys(v: &serde_json::Value) -> usize {
    match v {
        serde_json::Value::Object(m) => m.len() + m.values().map(keys).sum::<usize>(),
        serde_json::Value::Array(a) => a.iter().map(keys).sum(),
        _ => 0,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    /// Any number of any fixture made `NaN`, `Infinity`, `-Infinity` or too large for an
    /// f64: refused as a non-finite number by every decoder (the version field included:
    /// a non-finite version is no version).
    #[test]
    fn a_non_finite_number_anywhere_is_refused_as_such(
        which in any::<prop::sample::Index>(),
        at in any::<prop::sample::Index>(),
        token in prop::sample::select(vec!["NaN", "Infinity", "-Infinity", "1e999", "-2e400"]),
    ) {
        let ns = names();
        let n = which.get(&ns);
        let text = String::from_utf8(fixture(n)).unwrap();
        let spots = numbers(&text);
        prop_assume!(!spots.is_empty());
        let (a, b) = *at.get(&spots);
        let bad = format!("{}{token}{}", &text[..a], &text[b..]);
        let e = decode_as(n, bad.as_bytes()).expect_err("decoded").to_string();
        prop_assert!(e.contains("non-finite number"), "{n} with {token} at {a}: {e}");
    }

    /// Any key of any fixture written twice: refused, naming the key.
    #[test]
    fn a_repeated_key_anywhere_is_refused_by_name(
        which in any::<prop::sample::Index>(),
        at in any::<prop::sample::Index>(),
    ) {
        let ns = names();
        let n = which.get(&ns);
        let v: serde_json::Value = serde_json::from_slice(&fixture(n)).unwrap();
        let mut nth = at.index(keys(&v));
        let mut text = String::new();
        with_key_twice(&v, &mut nth, &mut text);
        let e = decode_as(n, text.as_bytes()).expect_err("decoded").to_string();
        prop_assert!(e.contains("duplicate key `"), "{n}: {e}");
    }
}

#[test]
fn oversize_and_deeply_nested_payloads_are_refused_by_name() {
    let big = vec![b' '; MAX_MESSAGE_BYTES + 1];
    let e = decode_as("status", &big).unwrap_err();
    assert!(matches!(e, CodecError::TooLarge { .. }), "{e}");
    assert!(e.to_string().contains("over the 1048576-byte limit"), "{e}");
    let deep = vec![b'['; 100_000];
    let e = decode_as("status", &deep).unwrap_err();
    assert!(matches!(e, CodecError::Malformed { .. }), "{e}");
}
