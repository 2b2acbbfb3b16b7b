#!/usr/bin/env bash
# Create sim/.venv and install sim/requirements.txt into it. Idempotent: when the
# venv exists and was made from the same requirements (their hash is kept in
# sim/.venv/.rtik-requirements.sha256), it does nothing.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
req="$here/requirements.txt"
stamp="$venv/.rtik-requirements.sha256"
python="${PYTHON:-python3}"

fail() { echo "sim/setup.sh: $*" >&2; exit 1; }

command -v "$python" >/dev/null 2>&1 || fail "no '$python' on PATH: install Python 3.10 or newer (or set PYTHON=/path/to/python3)"
"$python" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else 1)' \
    || fail "$("$python" --version 2>&1) is too old: Python 3.10 or newer is needed"
[ -f "$req" ] || fail "missing $req"
want="$(sha256sum "$req" | cut -d' ' -f1)"

if [ -x "$venv/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    echo "sim/setup.sh: $venv is up to date with requirements.txt; nothing to do"
    exit 0
fi

if [ ! -x "$venv/bin/python" ]; then
    echo "sim/setup.sh: creating $venv with $("$python" --version 2>&1)"
    "$python" -m venv "$venv" || fail "python3 -m venv failed (Debian/Ubuntu: apt-get install python3-venv)"
else
    echo "sim/setup.sh: $venv exists but its requirements changed; reinstalling"
fi
rm -f "$stamp"
echo "sim/setup.sh: installing $(grep -cv '^\s*\(#\|$\)' "$req") pinned packages from requirements.txt"
"$venv/bin/python" -m pip install --disable-pip-version-check -q -r "$req" \
    || fail "pip install failed (is PyPI reachable? see the messages above)"
"$venv/bin/python" -c 'import mujoco, iceoryx2, numpy; print("sim/setup.sh: mujoco", mujoco.__version__, "numpy", numpy.__version__, "iceoryx2 imported")' \
    || fail "the installed packages do not import"
echo "$want" > "$stamp"
echo "sim/setup.sh: done; run the simulator with sim/.venv/bin/python sim/rtik_sim.py --help"
