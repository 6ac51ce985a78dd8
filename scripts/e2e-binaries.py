"""Checks that a cargo build's JSON messages name every binary the end-to-end suites run, at
the path they run it from: ``python3 scripts/e2e-binaries.py BUILD.jsonl BIN_DIR``
(scripts/test.sh, after ``cargo test --no-run --message-format=json``). Exits 1 naming what is
missing, so a binary the build did not make (or made elsewhere) is never taken stale from an
earlier build. Standard library only."""

from __future__ import annotations

import json
import sys
from pathlib import Path

#: What tests/e2e/harness.py and tests/ros run from the binary directory.
NEEDED = ("executor", "operator", "planner", "router")


def main() -> None:
    build, bin_dir = Path(sys.argv[1]), Path(sys.argv[2]).resolve()
    made: set[Path] = set()
    for line in build.read_text().splitlines():
        try:
            m = json.loads(line)
        except ValueError:
            continue
        if m.get("reason") == "compiler-artifact" and "bin" in m["target"]["kind"]:
            if m.get("executable"):
                made.add(Path(m["executable"]).resolve())
    missing = [n for n in NEEDED if bin_dir / n not in made]
    if missing:
        sys.exit(f"e2e-binaries: the build made no {', '.join(missing)} in {bin_dir} "
                 f"(it made {sorted(p.name for p in made) or 'no binary'})")
    print(f"e2e-binaries: {', '.join(NEEDED)} built in {bin_dir}")


if __name__ == "__main__":
    main()
