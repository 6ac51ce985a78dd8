"""The Python message types are generated from the Rust types' JSON Schema
(``protocol/schema/messages.json``) by ``scripts/gen-python-messages.py``: the checked-in
``messages.py`` is what the generator makes of the checked-in schema, and the generator's rules
(tagged enums, open enumerations, optional and nullable fields, open objects) hold on small
schemas written here. ``protocol/tests/fixtures.rs`` checks the schema against the Rust types;
``test_fixtures.py`` checks the generated types against the fixtures."""

import importlib.util
import json
import types
from pathlib import Path
from typing import Literal, get_args, get_type_hints

import pytest
from rearrange_bridges import messages
from rearrange_bridges import protocol as P

ROOT = Path(__file__).resolve().parents[2]


def load_generator():
    path = ROOT / "scripts" / "gen-python-messages.py"
    spec = importlib.util.spec_from_file_location("gen", path)
    assert spec is not None and spec.loader is not None
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    return gen


GEN = load_generator()


def test_messages_py_is_what_the_generator_makes_of_the_schema():
    schema = (ROOT / "protocol" / "schema" / "messages.json").read_text()
    have = (ROOT / "bridges" / "rearrange_bridges" / "messages.py").read_text()
    assert have == GEN.generate(schema), (
        "messages.py is not current: run python3 scripts/gen-python-messages.py")


def test_every_kind_the_schema_lists_is_checked():
    doc = json.loads((ROOT / "protocol" / "schema" / "messages.json").read_text())
    assert set(P.KINDS) == set(doc["kinds"])
    assert messages.VERSION == doc["version"] == P.VERSION
    assert P.HEARTBEAT_PERIOD_S == doc["constants"]["HEARTBEAT_PERIOD_S"]


def module_of(doc: dict) -> types.ModuleType:
    m = types.ModuleType("generated")
    exec(GEN.generate(json.dumps(doc)), m.__dict__)
    return m


SMALL = {
    "version": 7,
    "constants": {"PERIOD_S": 0.5},
    "kinds": {"thing": {"$ref": "#/$defs/Thing"}},
    "$defs": {
        "Thing": {
            "type": "object", "additionalProperties": False,
            "properties": {
                "v": {"type": "integer"},
                "say": {"$ref": "#/$defs/Say"},
                "why": {"$ref": "#/$defs/Why"},
                "maybe": {"type": ["string", "null"]},
                "extra": {"$ref": "#/$defs/Loose"},
                "at": {"type": "array", "items": {"type": "number"}},
            },
            "required": ["v", "say", "why", "extra"],
        },
        "Say": {"oneOf": [
            {"type": "object", "additionalProperties": False,
             "properties": {"kind": {"const": "hello", "type": "string"}},
             "required": ["kind"]},
            {"type": "object", "additionalProperties": False,
             "properties": {"kind": {"const": "move_to", "type": "string"},
                            "to": {"anyOf": [{"$ref": "#/$defs/Loose"}, {"type": "null"}]}},
             "required": ["kind", "to"]},
        ]},
        "Why": {"anyOf": [{"enum": ["a", "b"]}, {"type": "string"}]},
        "Loose": {"type": "object", "properties": {"n": {"type": "number"}}, "required": ["n"]},
    },
}


def test_the_generator_rules_on_a_small_schema():
    m = module_of(SMALL)
    assert m.VERSION == 7 and m.PERIOD_S == 0.5
    assert m.KINDS == {"thing": m.Thing}
    # A tagged enum: one TypedDict per variant, <Variant><Enum>, and their union.
    assert set(get_args(m.Say)) == {m.HelloSay, m.MoveToSay}
    assert get_type_hints(m.MoveToSay)["to"] == m.Loose | None
    # An open enumeration: the known names as a Literal, the field any string.
    assert m.Why == Literal["a", "b"]
    hints = get_type_hints(m.Thing)
    assert hints["why"] is str
    # Not required -> NotRequired; admits null -> `| None`.
    assert m.Thing.__required_keys__ == {"v", "say", "why", "extra"}
    assert hints["maybe"] == str | None
    assert hints["at"] == list[float]
    # An object that does not refuse other fields is open.
    assert m.OPEN == {m.Loose}


def test_the_generated_types_check_messages_as_the_rust_decoder_does():
    # The fixtures are the independent check (test_fixtures.py); here the rules that differ
    # from a plain reading: an unknown failure reason is kept, an optional field may be
    # absent or null, a field the type does not declare is refused (except in open types).
    goal = json.loads((ROOT / "protocol" / "fixtures" / "v2" / "action_result_failed.json")
                      .read_text())
    goal["outcome"]["reason"] = "gripper_on_fire"
    assert P.check("action_result", goal)["outcome"]["reason"] == "gripper_on_fire"
    goal["outcome"]["reason"] = 3
    with pytest.raises(P.ProtocolError, match="reason"):
        P.check("action_result", goal)
    status = json.loads((ROOT / "protocol" / "fixtures" / "v2" / "robot_status.json").read_text())
    del status["holding"]
    P.check("robot_status", status)
    status["surprise"] = 1
    with pytest.raises(P.ProtocolError, match="unknown field.*surprise"):
        P.check("robot_status", status)


@pytest.mark.parametrize("bad, where", [
    ({"Thing": {"type": "object", "properties": {"x": {"type": "object", "properties": {}}}}},
     "Thing.x"),
    ({"Thing": {"type": "object", "properties": {"x": {"$ref": "#/$defs/Nowhere"}}}},
     "Nowhere"),
    ({"Thing": {"type": "object", "properties": {"x": {"anyOf": [{"type": "string"},
                                                               {"type": "integer"}]}}}},
     "Thing.x"),
])
def test_the_generator_refuses_a_shape_it_does_not_know_naming_where(bad, where):
    doc = {"version": 1, "kinds": {"thing": {"$ref": "#/$defs/Thing"}}, "$defs": bad}
    with pytest.raises(GEN.SchemaError, match=where):
        GEN.generate(json.dumps(doc))
