#!/bin/bash
# The environment `source env.sh` gives on the development machine (.venv, the built workspace, `kite`
# on PATH), then the command (e.g. kite run kite_control controller, or kite up --profile sim).
set -e
source /ws/env.sh
exec "$@"
