#!/usr/bin/env bash
# Instruction budget of the core's step, independent of timing: counts the instructions of a
# fixed workload (BQ-FALCON, delayed reward, 300 trials, seed 1) with valgrind's callgrind and
# compares instructions per sense-act-learn step with the committed budget in .ci/budget.txt.
# The count repeats exactly for the same binary and input; the budget leaves some headroom for
# compiler versions.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v valgrind >/dev/null 2>&1; then
  (apt-get update -qq && apt-get install -y -qq valgrind) >/dev/null
fi
cargo build --release -q -p host-sim
out=$(mktemp -d)
valgrind --tool=callgrind --callgrind-out-file="$out/cg" \
  target/release/host-sim run --agent bq --reward delayed --trials 300 --runs 1 --seed 1 \
  --quiet --json "$out/run.json" >/dev/null 2>"$out/log"
total=$(grep -E '^summary:' "$out/cg" | awk '{print $2}')
steps=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['steps'])" "$out/run.json")
per_step=$(( total / steps ))
budget=$(grep -E '^insns_per_step' .ci/budget.txt | awk '{print $2}')
echo "budget: $per_step instructions per step (workload total $total over $steps steps; budget $budget)"
rm -rf "$out"
if [ "$per_step" -gt "$budget" ]; then
  echo "budget: FAILED: $per_step > $budget instructions per step" >&2
  exit 1
fi
