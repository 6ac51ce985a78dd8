"""A status-read flood from another process than the one measuring (attackers are other
machines; zenoh's runtime is shared by the sessions of one process, so a flood from the
measuring process would delay its own queries): ``--sessions`` sessions of one profile file
ask ``--key`` as fast as they can, not waiting for answers; with several ``--connect``
endpoints the sessions take them in turn (the router's TLS and QUIC ports: a flood on
each link). Each line on stdin is a flood:
its number of seconds; on stdout ``{"under_way": n}`` says every session has sent
``UNDER_WAY`` queries of it, and ``{"flooded": n}`` that it ended, with the number sent.
At the end of stdin the numbers per session are printed (``{"sent": [...]}``). Driven by
``flood_attack.py``."""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time

import zenoh
from rearrange_bridges import protocol as P

#: Queries each session has sent before a flood counts as under way.
UNDER_WAY = 50


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True, action="append")
    ap.add_argument("--zenoh-config", required=True)
    ap.add_argument("--key", required=True)
    ap.add_argument("--sessions", type=int, default=4)
    a = ap.parse_args()
    sessions = [zenoh.open(P.zenoh_config(connect=[a.connect[i % len(a.connect)]],
                                          file=a.zenoh_config))
                for i in range(a.sessions)]
    flooding, done = threading.Event(), threading.Event()
    sent = [0] * len(sessions)

    def flood(i: int, s: zenoh.Session) -> None:
        while not done.is_set():
            if not flooding.wait(0.05):
                continue
            sent[i] += 1
            s.get(a.key, timeout=0.5, payload=P.encode({
                "v": P.VERSION, "command_id": f"flood-{i}-{sent[i]}",
                "command": {"kind": "status"}}))

    threads = [threading.Thread(target=flood, args=(i, s), daemon=True)
               for i, s in enumerate(sessions)]
    for t in threads:
        t.start()
    print(json.dumps({"flooding": len(sessions)}), flush=True)
    for line in sys.stdin:
        before = list(sent)
        end = time.monotonic() + float(line)
        flooding.set()
        # Under way once every session has sent UNDER_WAY queries of this flood (or the
        # flood is over first).
        while time.monotonic() < end and any(
                n - b < UNDER_WAY for n, b in zip(sent, before, strict=True)):
            time.sleep(0.001)
        print(json.dumps({"under_way": sum(sent) - sum(before)}), flush=True)
        time.sleep(max(0.0, end - time.monotonic()))  # the flood's own length
        flooding.clear()
        print(json.dumps({"flooded": sum(sent) - sum(before)}), flush=True)
    done.set()
    for t in threads:
        t.join(timeout=5)
    print(json.dumps({"sent": sent}), flush=True)
    for s in sessions:
        s.close()


if __name__ == "__main__":
    main()
