#!/usr/bin/env bash
# The whole Rust suite under load (issue #17): two busy loops at normal priority on the two
# cores, then `cargo test --release --workspace` RUNS times in a row (default 3), stopping at
# the first failure. Build first (README's build step and `cargo test --no-run`), so the runs
# time the tests, not the build. Logs in target/loaded-N.log, one line per run on stdout.
set -u
cd "$(dirname "$0")/.."
runs="${1:-3}"
yes > /dev/null & y1=$!
yes > /dev/null & y2=$!
trap 'kill $y1 $y2 2>/dev/null' EXIT
for i in $(seq 1 "$runs"); do
  s=$(date +%s)
  cargo test --release --workspace > "target/loaded-$i.log" 2>&1
  rc=$?
  echo "run $i: exit $rc, $(( $(date +%s) - s )) s (target/loaded-$i.log)"
  [ "$rc" -eq 0 ] || exit "$rc"
done
