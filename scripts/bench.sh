#!/usr/bin/env bash
# Benchmarks: each writes its figures to docs/benchmarks/*.json and prints them; docs/performance.md
# holds the table beside the figures we compare against.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source env.sh
mkdir -p docs/benchmarks
status=0
for b in benchmarks/bench_*.py; do
  [ -e "$b" ] || continue
  echo "[bench] $b"
  python "$b" "$@" || { echo "[bench] FAILED: $b"; status=1; }
done
exit $status
