//! The messages' JSON Schema, exported from the Rust types themselves (`schemars`, feature
//! `schema`), as the receiver's contract: what `protocol::decode` accepts. It is the one
//! protocol definition both languages use: `bridges/rearrange_bridges/messages.py` (the
//! Python message types, which the bridges' checker validates every message against) is
//! generated from it by `scripts/gen-python-messages.py`.
//!
//! [`document`] is written to `protocol/schema/messages.json` by
//! `cargo run -p protocol --example write_fixtures`; `protocol/tests/fixtures.rs` fails when
//! the file and the types differ, and `bridges/tests/test_messages.py` fails when
//! `messages.py` is not what the generator makes of the file.
//!
//! The document: `constants` holds the protocol's named values a peer needs (the heartbeat
//! period, the frames, the cancel bound, the size limit); `kinds` maps each message kind (the snake_case type name, as the codec and
//! the Python `decode` name them) to its type, one per type a key in [`crate::keys`]
//! carries; `$defs` holds every type they use.

use schemars::generate::SchemaSettings;
use serde_json::{Map, Value, json};

/// A message type's kind: its name in snake_case (`ActionGoal` -> `action_goal`).
pub fn kind_of(type_name: &str) -> String {
    crate::keys::in_words(type_name, '_')
}

/// The schema document (module docs).
pub fn document() -> Value {
    let mut g = SchemaSettings::draft2020_12()
        .for_deserialize()
        .into_generator();
    let mut kinds = Map::new();
    for (name, schema) in crate::keys::message_schemas(&mut g) {
        kinds
            .entry(kind_of(&name))
            .or_insert_with(|| schema.to_value());
    }
    let defs = g.take_definitions(true);
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "rearrange protocol messages",
        "version": crate::VERSION,
        "constants": {
            "HEARTBEAT_PERIOD_S": crate::HEARTBEAT_PERIOD_S,
            "MAP_FRAME": crate::MAP_FRAME,
            "TABLE_FRAME": crate::TABLE_FRAME,
            "CANCEL_RESULT_WITHIN_S": crate::CANCEL_RESULT_WITHIN_S,
            "MAX_MESSAGE_BYTES": crate::codec::MAX_MESSAGE_BYTES,
            "MAX_LINK_MESSAGE_BYTES": crate::codec::MAX_LINK_MESSAGE_BYTES,
        },
        "kinds": kinds,
        "$defs": defs,
    })
}

/// The document as written to `protocol/schema/messages.json`.
pub fn document_text() -> String {
    let mut s = serde_json::to_string_pretty(&document()).unwrap_or_default();
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_are_the_snake_case_type_names() {
        assert_eq!(kind_of("ActionGoal"), "action_goal");
        assert_eq!(kind_of("Status"), "status");
        assert_eq!(kind_of("PlanCancelAck"), "plan_cancel_ack");
    }

    #[test]
    fn every_message_kind_is_a_reference_into_defs() {
        let d = document();
        let kinds = d["kinds"].as_object().unwrap();
        assert_eq!(kinds.len(), 23, "{:?}", kinds.keys().collect::<Vec<_>>());
        for (kind, s) in kinds {
            let r = s["$ref"].as_str().unwrap_or_else(|| panic!("{kind}: {s}"));
            let name = r.trim_start_matches("#/$defs/");
            assert!(d["$defs"].get(name).is_some(), "{kind} -> {r}");
        }
    }
}
