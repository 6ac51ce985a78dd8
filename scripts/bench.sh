#!/usr/bin/env bash
# Runs the committed benchmark configs and writes their reports: the numbers in
# BENCHMARKS.md. Usage: scripts/bench.sh [CONFIG_NAME ...] (default: all but quick, in the
# order below; about 50 minutes on 2 cores). Results append to benchmarks/results/NAME.jsonl,
# so an interrupted run resumes; delete that file to start a config afresh. BENCH_THREADS=1
# runs one run at a time (the default is one per core), as the comparisons of #33 were run.
set -euo pipefail
cd "$(dirname "$0")/.."
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
    names=(fig6 fig7 fig8 orla-scaling fig5 fig6-large trlb-scaling trlb-dense-04 trlb-dense-05
           strap-vs-trlb memory)
fi
cargo build --release -p planner_cli
mkdir -p benchmarks/results benchmarks/report
for name in "${names[@]}"; do
    echo "== $name"
    start=$(date +%s)
    "${CARGO_TARGET_DIR:-target}"/release/planner bench "planner_cli/configs/$name.json" \
        -o "benchmarks/results/$name.jsonl" ${BENCH_THREADS:+--threads "$BENCH_THREADS"}
    # STRAP against TRLB and the memory runs are read relative to TRLB; the rest to ORLA*.
    reference=orla
    case "$name" in strap-vs-trlb | memory) reference=trlb ;; esac
    "${CARGO_TARGET_DIR:-target}"/release/planner report "benchmarks/results/$name.jsonl" -o "benchmarks/report/$name" \
        --reference "$reference"
    echo "== $name: $(( $(date +%s) - start )) s"
done
