#!/usr/bin/env bash
# The main job: build, generate a seeded 20-object mobile instance, plan it, validate the
# plan and draw it. Writes out/instance.json, out/plan.json and out/plan.svg.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p planner
P=target/release/planner
mkdir -p out
$P generate --objects 20 --density 0.3 --robot mobile --seed 1 -o out/instance.json
$P solve out/instance.json --algorithm "${ALGORITHM:-strap}" --seed 1 --timeout 2 -o out/plan.json
$P validate out/instance.json out/plan.json
$P render out/instance.json out/plan.json -o out/plan.svg
echo "wrote out/instance.json, out/plan.json, out/plan.svg"
