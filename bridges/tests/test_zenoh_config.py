"""The one precedence of the zenoh settings (``protocol::session::ZenohConfig``), on the
Python side: the defaults, then every field of the zenoh JSON5 file, then the endpoints
named by the process. The same cases as the Rust test ``session::tests``."""

import json

import pytest
from rearrange_bridges import protocol as P

FILE = """{
  // zenoh's own JSON5, comments and all
  scouting: { gossip: { enabled: true } },
  connect: { endpoints: ["tcp/127.0.0.1:7500"] },
  transport: { unicast: { max_links: 2 } },
}"""


def get(c, key: str):
    return json.loads(c.get_json(key))


def test_defaults_then_file_then_named(tmp_path):
    c = P.zenoh_config()
    assert get(c, "mode") == "client"
    assert get(c, "connect/endpoints") == [P.DEFAULT_ENDPOINT]
    assert get(c, "scouting/multicast/enabled") is False
    f = tmp_path / "z.json5"
    f.write_text(FILE)
    c = P.zenoh_config(file=str(f))
    assert get(c, "scouting/gossip/enabled") is True, "the file sets it"
    assert get(c, "scouting/multicast/enabled") is False, "the default stays"
    assert get(c, "connect/endpoints") == ["tcp/127.0.0.1:7500"], "the file's endpoint"
    assert get(c, "transport/unicast/max_links") == 2
    c = P.zenoh_config(connect=["tcp/127.0.0.1:7600"], file=str(f))
    assert get(c, "connect/endpoints") == ["tcp/127.0.0.1:7600"], "the named endpoint wins"
    assert get(c, "transport/unicast/max_links") == 2, "the rest of the file stays"


@pytest.mark.parametrize("text, says", [
    ("{ nope", "not a zenoh JSON5 file"),
    ("[1, 2]", "a zenoh config is a JSON5 object"),
    ("{ no_such_key: 1 }", "no_such_key"),
])
def test_a_bad_file_is_refused_by_name(tmp_path, text, says):
    f = tmp_path / "z.json5"
    f.write_text(text)
    with pytest.raises(ValueError, match=says) as e:
        P.zenoh_config(file=str(f))
    assert "z.json5" in str(e.value)
    with pytest.raises(ValueError, match="absent.json5"):
        P.zenoh_config(file=str(tmp_path / "absent.json5"))


def test_links_refuse_messages_over_the_project_limit(tmp_path):
    """As ``session::tests::links_refuse_messages_over_the_project_limit``: the codec's 1 MiB
    plus 64 KiB of framing (zenoh's own default is 1 GiB); a file may still set another."""
    assert P.MAX_LINK_MESSAGE_BYTES == (1 << 20) + (64 << 10)
    assert get(P.zenoh_config(), "transport/link/rx/max_message_size") == (1 << 20) + (64 << 10)
    f = tmp_path / "z.json5"
    f.write_text("{ transport: { link: { rx: { max_message_size: 4096 } } } }")
    assert get(P.zenoh_config(file=str(f)), "transport/link/rx/max_message_size") == 4096
