#!/usr/bin/env python3
"""Generates the Python message types (``bridges/rearrange_bridges/messages.py``) from the
messages' JSON Schema (``protocol/schema/messages.json``), which the Rust types export
(``protocol::schema``; written by ``cargo run -p protocol --example write_fixtures``).

    python3 scripts/gen-python-messages.py           # rewrite messages.py
    python3 scripts/gen-python-messages.py --check   # exit 1 if it is not current

Each schema definition becomes what the bridges' checker (``protocol.py``) validates against
and what mypy checks the bridges with:

- an object with properties: a ``TypedDict`` (a property not in ``required`` is
  ``NotRequired``; one that admits null is ``T | None``); an object that does not refuse
  other properties (no ``additionalProperties: false``) is listed in ``OPEN``;
- a ``oneOf`` of objects that each fix one property to a constant (a serde tagged enum): one
  ``TypedDict`` per variant, named ``<Variant><Enum>`` (``NavigateCommand``), and the enum as
  their union;
- strings limited to constants (``enum``, ``const`` or a ``oneOf`` of them): a ``Literal``;
- an open enumeration (``anyOf`` of an ``enum`` and any string: a receiver keeps a name it does
  not know): a ``Literal`` of the known names for senders, while fields of that type accept any
  string;
- an array: a ``list`` alias;
- an integer with a ``format`` (``uint32``, ``uint64``...): ``Annotated[int, "<format>"]``,
  which the checker bounds to the Rust type's range.

Any other shape is refused with its path, so the generator never guesses. Standard library
only: it runs on any ``python3``.
"""

from __future__ import annotations

import json
import re
import sys
import textwrap
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
SCHEMA = ROOT / "protocol" / "schema" / "messages.json"
OUTPUT = ROOT / "bridges" / "rearrange_bridges" / "messages.py"

HEADER = '''\
"""The protocol's message types. GENERATED from ``protocol/schema/messages.json`` (the JSON
Schema the Rust types export, ``protocol::schema``) by ``scripts/gen-python-messages.py``: do
not edit. ``bridges/tests/test_messages.py`` fails when this file is not what the generator
makes of the schema, and ``protocol/tests/fixtures.rs`` when the schema is not the Rust types.

Each TypedDict is both the static type mypy checks the bridges against and the runtime schema
``protocol.check`` validates every incoming message with."""

from typing import Annotated, Any, Literal, NotRequired, TypedDict

'''


#: The integer formats schemars writes for Rust's integer types, which the checker bounds
#: (`protocol.INT_RANGES`); `uint` is a `usize`, 64 bits on every target of this project.
INT_FORMATS = ("uint", "uint8", "uint16", "uint32", "uint64", "int8", "int16", "int32", "int64")


class SchemaError(ValueError):
    """A schema shape this generator does not translate: names where it is."""


def camel(name: str) -> str:
    return "".join(p[:1].upper() + p[1:] for p in name.split("_"))


def plain(text: str) -> str:
    """Rust doc text without rustdoc's link brackets (``[`Failure::Timeout`]``)."""
    return re.sub(r"\[(`[^`]+`)\]", r"\1", text)


def comment(text: str, indent: str, prefix: str = "#: ") -> list[str]:
    """A description as comment lines within the line length."""
    out = []
    for para in plain(text).split("\n\n"):
        width = 100 - len(indent) - len(prefix)
        out += [f"{indent}{prefix}{line}" for line in textwrap.wrap(" ".join(para.split()), width)]
    return out


def docstring(text: str, indent: str) -> list[str]:
    lines = []
    paras = [" ".join(p.split()) for p in plain(text).split("\n\n")]
    for i, para in enumerate(paras):
        if i:
            lines.append("")
        lines += textwrap.wrap(para, 100 - len(indent) - 3) or [""]
    lines[0] = '"""' + lines[0]
    lines[-1] += '"""'
    if len(indent) + len(lines[-1]) > 100:
        lines.append('"""')
        lines[-2] = lines[-2][:-3]
    return [f"{indent}{x}" if x else "" for x in lines]


def fill(tokens: list[str]) -> list[str]:
    """Tokens joined by spaces on lines indented by four, within the line length."""
    lines: list[str] = []
    line = ""
    for tok in tokens:
        if line and len(line) + 1 + len(tok) > 96:
            lines.append("    " + line)
            line = ""
        line = f"{line} {tok}" if line else tok
    return lines + ["    " + line]


def literal(name: str, values: list[str]) -> list[str]:
    """`name = Literal[...]`, wrapped within the line length."""
    items = [json.dumps(v) for v in values]
    one = f"{name} = Literal[{', '.join(items)}]"
    if len(one) <= 100:
        return [one]
    return [f"{name} = Literal["] + fill([f"{x}," for x in items]) + ["]"]


def union(name: str, names: list[str]) -> list[str]:
    """`name = A | B | ...`, wrapped within the line length."""
    one = f"{name} = " + " | ".join(names)
    if len(one) <= 100:
        return [one]
    return [f"{name} = ("] + fill(names[:1] + [f"| {x}" for x in names[1:]]) + [")"]


def ref_name(ref: str, where: str) -> str:
    if not ref.startswith("#/$defs/"):
        raise SchemaError(f"{where}: reference {ref!r} is not into $defs")
    return ref.removeprefix("#/$defs/")


def constants(s: dict[str, Any], where: str) -> list[str] | None:
    """The string constants a schema is limited to, or None if it is not such a schema."""
    if "const" in s:
        return [s["const"]]
    if "enum" in s:
        return list(s["enum"])
    if "oneOf" in s and all("const" in a or "enum" in a for a in s["oneOf"]):
        return [c for i, a in enumerate(s["oneOf"]) for c in (constants(a, f"{where}[{i}]") or [])]
    return None


def is_open_enum(s: dict[str, Any]) -> bool:
    alts = s.get("anyOf")
    return (isinstance(alts, list) and len(alts) == 2 and "enum" in alts[0]
            and alts[1] == {"type": "string"})


def tagged_variants(s: dict[str, Any]) -> list[tuple[str, str]] | None:
    """For a serde tagged enum, each variant's (tag field, tag value); else None."""
    alts = s.get("oneOf")
    if not isinstance(alts, list) or not all(a.get("type") == "object" for a in alts):
        return None
    out = []
    for a in alts:
        tags = [(k, p["const"]) for k, p in a.get("properties", {}).items() if "const" in p]
        if len(tags) != 1:
            return None
        out.append(tags[0])
    return out


class Generator:
    def __init__(self, doc: dict[str, Any]):
        self.defs: dict[str, Any] = doc["$defs"]
        self.kinds: dict[str, Any] = doc["kinds"]
        self.version = doc["version"]
        self.constants: dict[str, Any] = doc.get("constants", {})
        self.done: set[str] = set()
        self.visiting: set[str] = set()
        self.blocks: list[list[str]] = []
        self.open: list[str] = []

    def type_of(self, s: dict[str, Any], where: str) -> str:
        """The Python type of a property's schema, emitting the definitions it refers to."""
        if "$ref" in s:
            name = ref_name(s["$ref"], where)
            self.emit(name)
            return "str" if is_open_enum(self.defs[name]) else name
        if "anyOf" in s:
            alts = s["anyOf"]
            if len(alts) == 2 and alts[1] == {"type": "null"}:
                return f"{self.type_of(alts[0], where)} | None"
            raise SchemaError(f"{where}: anyOf other than `T or null`")
        cs = constants(s, where)
        if cs is not None:
            return "Literal[" + ", ".join(json.dumps(c) for c in cs) + "]"
        t = s.get("type")
        if isinstance(t, list):
            if len(t) == 2 and t[1] == "null":
                return f"{self.type_of({**s, 'type': t[0]}, where)} | None"
            raise SchemaError(f"{where}: type {t} is not `T or null`")
        if t == "string":
            return "str"
        if t == "number":
            return "float"
        if t == "integer":
            # The Rust type's range, for the checker (`protocol.check`); mypy sees an int.
            fmt = s.get("format")
            if fmt is None:
                return "int"
            if fmt not in INT_FORMATS:
                raise SchemaError(f"{where}: integer format {fmt!r} has no range here")
            return f'Annotated[int, "{fmt}"]'
        if t == "boolean":
            return "bool"
        if t == "array":
            return f"list[{self.type_of(s['items'], where + '[]')}]"
        if t == "object" and "properties" not in s:
            extra = s.get("additionalProperties", True)
            if extra is True:
                return "dict[str, Any]"
            if isinstance(extra, dict):
                return f"dict[str, {self.type_of(extra, where + '.*')}]"
        raise SchemaError(f"{where}: no Python type for {json.dumps(s)[:120]}")

    def typed_dict(self, name: str, s: dict[str, Any], where: str) -> list[str]:
        if s.get("type") != "object" or "properties" not in s:
            raise SchemaError(f"{where}: expected an object with properties")
        fields = []
        required = set(s.get("required", []))
        # Required fields come in declaration order (the schema keeps it in `required`), the
        # optional ones after them by name (schema properties are sorted).
        order = [k for k in s.get("required", []) if k in s["properties"]]
        order += sorted(k for k in s["properties"] if k not in required)
        for k in order:
            p = s["properties"][k]
            t = self.type_of(p, f"{where}.{k}")
            if k not in required:
                t = f"NotRequired[{t}]"
            fields += comment(p["description"], "    ") if "description" in p else []
            fields.append(f"    {k}: {t}")
        if s.get("additionalProperties") is not False:
            self.open.append(name)
        lines = [f"class {name}(TypedDict):"]
        if "description" in s:
            lines += docstring(s["description"], "    ") + [""]
        return lines + (fields or ["    pass"])

    def emit(self, name: str) -> None:
        """Emits definition `name` after every definition it refers to."""
        if name in self.done:
            return
        if name in self.visiting:
            raise SchemaError(f"$defs/{name}: refers to itself (no Python alias can)")
        if name not in self.defs:
            raise SchemaError(f"$defs/{name}: not defined")
        self.visiting.add(name)
        s, where = self.defs[name], f"$defs/{name}"
        doc = comment(s["description"], "") if "description" in s else []
        variants = tagged_variants(s)
        if is_open_enum(s):
            block = doc + ["#: (open: a field of this type accepts any string)"]
            block += literal(name, s["anyOf"][0]["enum"])
        elif variants is not None:
            names = []
            for i, (field, tag) in enumerate(variants):
                vname = camel(tag) + name
                self.blocks.append(self.typed_dict(vname, s["oneOf"][i], f"{where}[{field}={tag}]"))
                names.append(vname)
            block = doc + union(name, names)
        elif (cs := constants(s, where)) is not None:
            block = doc + literal(name, cs)
        elif s.get("type") == "array":
            block = doc + [f"{name} = {self.type_of(s, where)}"]
        else:
            block = self.typed_dict(name, s, where)
        self.blocks.append(block)
        self.visiting.discard(name)
        self.done.add(name)

    def module(self) -> str:
        kinds = {}
        for kind, s in self.kinds.items():
            name = ref_name(s.get("$ref", ""), f"kinds/{kind}")
            self.emit(name)
            kinds[kind] = name
        for name in self.defs:  # those no message uses still documented
            self.emit(name)
        out = HEADER + "#: The protocol major version (docs/PROTOCOL.md, \"Version policy\").\n"
        out += f"VERSION = {int(self.version)}\n"
        out += "\n#: The protocol's named values, as the crate defines them.\n"
        for k, v in self.constants.items():
            if not (k.isupper() and k.isidentifier()) or not isinstance(v, int | float | str):
                raise SchemaError(f"constants/{k}: not an upper-case name with a number or text")
            out += f"{k} = {json.dumps(v)}\n"
        for b in self.blocks:
            out += "\n\n" + "\n".join(b) + "\n"
        out += "\n\n#: Message kind -> its type.\nKINDS: dict[str, Any] = {\n"
        out += "".join(f"    {json.dumps(k)}: {v},\n" for k, v in kinds.items()) + "}\n"
        out += "\n#: TypedDicts whose extra fields are allowed (their Rust type allows them).\n"
        out += "OPEN: set[Any] = {" + ", ".join(self.open) + "}\n"
        return out


def generate(schema_text: str) -> str:
    """The module `messages.py` must hold for this schema document."""
    return Generator(json.loads(schema_text)).module()


def main(argv: list[str]) -> int:
    want = generate(SCHEMA.read_text())
    if argv[1:] == ["--check"]:
        if OUTPUT.read_text() != want:
            print(f"{OUTPUT} is not current: run python3 {Path(__file__).name}", file=sys.stderr)
            return 1
        return 0
    if argv[1:]:
        print(__doc__, file=sys.stderr)
        return 2
    OUTPUT.write_text(want)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
