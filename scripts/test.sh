#!/usr/bin/env bash
# Set everything up, then run the whole test suite (real LIGGGHTS runs included);
# --fast runs only the tests that do not start LIGGGHTS.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh --browser
if [ "${1:-}" = "--fast" ]; then
    # the developer's loop: everything that does not run LIGGGHTS and is not marked slow
    # (within three minutes)
    shift
    exec ./.venv/bin/python -m pytest -q -m "not liggghts and not slow" "$@"
fi
exec ./.venv/bin/python -m pytest -q "$@"
