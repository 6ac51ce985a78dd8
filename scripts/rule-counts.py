"""Sums the rule counts an end-to-end run wrote with REARRANGE_COUNTS set:

    REARRANGE_COUNTS=/tmp/counts.jsonl bash scripts/test.sh   (or just the e2e pytest)
    python3 scripts/rule-counts.py /tmp/counts.jsonl
"""

import json
import sys
from collections import Counter

total: Counter[str] = Counter()
tasks = 0
for line in open(sys.argv[1]):
    tasks += 1
    total.update(json.loads(line)["counts"])
print(f"{tasks} tasks")
for rule, n in sorted(total.items()):
    print(f"  {rule}: {n}")
