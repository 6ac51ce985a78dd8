"""A status-read flood from another process than the one measuring (attackers are other
machines; zenoh's runtime is shared by the sessions of one process, so a flood from the
measuring process would delay its own queries): ``--sessions`` sessions of one profile file
ask ``--key`` as fast as they can, not waiting for answers. Each line on stdin is a flood:
its number of seconds; the line ``{"flooded": n}`` on stdout says it ended, with the number
sent. At the end of stdin the numbers per session are printed (``{"sent": [...]}``). Driven
by ``flood_attack.py``."""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time

import zenoh
from rearrange_bridges import protocol as P


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", required=True)
    ap.add_argument("--zenoh-config", required=True)
    ap.add_argument("--key", required=True)
    ap.add_argument("--sessions", type=int, default=4)
    a = ap.parse_args()
    sessions = [zenoh.open(P.zenoh_config(connect=[a.connect], file=a.zenoh_config))
                for _ in range(a.sessions)]
    until = [0.0]
    done = threading.Event()
    sent = [0] * len(sessions)

    def flood(i: int, s: zenoh.Session) -> None:
        while not done.is_set():
            if time.monotonic() >= until[0]:
                time.sleep(0.005)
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
        before = sum(sent)
        until[0] = time.monotonic() + float(line)
        while time.monotonic() < until[0]:
            time.sleep(0.01)
        print(json.dumps({"flooded": sum(sent) - before}), flush=True)
    done.set()
    for t in threads:
        t.join(timeout=5)
    print(json.dumps({"sent": sent}), flush=True)
    for s in sessions:
        s.close()


if __name__ == "__main__":
    main()
