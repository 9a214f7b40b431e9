#!/usr/bin/env bash
# CI check of the study's qualitative laws on quick (1024-disc) samples: prepares
# and B-1 from examples/paper/quick, shears A-1 and B-1 briefly (tests/study), and asserts
#   frictionless Z* near 4; A looser than B at mu = 1; B dilates while A contracts.
#   run_subset.sh GDEM_RUN REPO_ROOT OUT_DIR
set -euo pipefail
bin=$1 root=$2 out=$3
quick="$root/examples/paper/quick"
rm -rf "$out" && mkdir -p "$out"
run() { "$bin" "$1" --out "$out/$2" 2> "$out/$2.log" || { echo "$2 failed:"; tail -5 "$out/$2.log"; exit 1; }; }
# two runs side by side, either's failure failing the check once both have ended (a bare
# `wait` returns 0 whatever its jobs did: each job is waited for by its own pid)
pair() {
  run "$1" "$2" & local first=$!
  run "$3" "$4" & local second=$!
  local failed=0
  wait "$first" || failed=1
  wait "$second" || failed=1
  [ "$failed" = 0 ] || exit 1
}
run "$quick/prep-A-0.json" prep-A-0
pair "$quick/prep-A-1.json" prep-A-1 "$quick/prep-B-1.json" prep-B-1
pair "$root/tests/study/shear-short-A-1.json" shear-short-A-1 \
  "$root/tests/study/shear-short-B-1.json" shear-short-B-1
exec python3 "$root/tests/study/check_laws.py" "$out"
