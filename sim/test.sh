#!/usr/bin/env bash
# Run the simulator's tests: sim/test.sh [pytest options]. Needs sim/.venv
# (sim/setup.sh) and, for the end-to-end test, target/release/rtik-controller
# (cargo build --release).
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ ! -x "$here/.venv/bin/python" ]; then
    echo "sim/test.sh: $here/.venv is missing: run sim/setup.sh first" >&2
    exit 2
fi
cd "$here/.." && exec "$here/.venv/bin/python" -m pytest sim/tests -q "$@"
