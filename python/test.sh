#!/usr/bin/env bash
# Run the Python package's tests: python/test.sh [pytest options]. Needs python/.venv
# (python/setup.sh) and target/release/rtik-controller (cargo build --release).
# Exits with pytest's code.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ ! -x "$here/.venv/bin/python" ]; then
    echo "python/test.sh: $here/.venv is missing: run python/setup.sh first" >&2
    exit 2
fi
cd "$here/.." && exec "$here/.venv/bin/python" -m pytest python/tests -q "$@"
