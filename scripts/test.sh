#!/usr/bin/env bash
# ruff, then every test (unit and integration); ends with pytest's summary line.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
source env.sh
echo "[test] ruff"
ruff check src tests
echo "[test] pytest"
exec python -m pytest -p no:cacheprovider "$@" tests
