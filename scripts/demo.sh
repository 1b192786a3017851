#!/usr/bin/env bash
# Set everything up, then run the default case end to end.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
exec ./.venv/bin/srmgen demo "$@"
