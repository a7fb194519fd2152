#!/usr/bin/env bash
# `make test` from fresh clones, N times in a row (docs/reliability.md, "make test from fresh clones"):
#   scripts/fresh_clone_tests.sh [N] [OUT_DIR]      (defaults: 5, /tmp/kite-fresh-clones)
# Each run clones this repository's HEAD into OUT_DIR/clone (removed first), runs `make test` there and
# appends one line to OUT_DIR/summary.txt (commit, exit code, wall time, pytest's last line); the full
# output is OUT_DIR/runK.log. Stop it with Ctrl-C: the trap kills the whole run, pytest and nodes too.
set -uo pipefail
N="${1:-5}"
OUT="$(mkdir -p "${2:-/tmp/kite-fresh-clones}" && cd "${2:-/tmp/kite-fresh-clones}" && pwd)"
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
descendants() { local c; for c in $(pgrep -P "$1"); do descendants "$c"; echo "$c"; done; }
trap 'kill -9 $(descendants $$) 2>/dev/null; exit 130' INT TERM
for i in $(seq 1 "$N"); do
  rm -rf "$OUT/clone"
  git clone -q "$REPO" "$OUT/clone"
  c=$(git -C "$OUT/clone" rev-parse --short HEAD)
  s=$(date +%s)
  echo "run $i commit $c start $(date -u +%H:%M:%S)" >> "$OUT/summary.txt"
  (cd "$OUT/clone" && make test) > "$OUT/run$i.log" 2>&1
  rc=$?
  e=$(date +%s)
  echo "run $i commit $c rc $rc $(( (e - s) / 60 )) min $(( (e - s) % 60 )) s end $(date -u +%H:%M:%S)" \
       "$(grep -E '[0-9]+ passed' "$OUT/run$i.log" | tail -1)" >> "$OUT/summary.txt"
done
