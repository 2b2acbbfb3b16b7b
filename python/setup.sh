#!/usr/bin/env bash
# Create python/.venv, install python/requirements.txt into it, then the rtik
# package itself from this directory (pip install ./python). Idempotent: when the
# venv exists and was made from the same requirements and the same package sources
# (their hash is kept in python/.venv/.rtik-setup.sha256), it does nothing; when
# only the package changed, it reinstalls the package.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
req="$here/requirements.txt"
stamp="$venv/.rtik-setup.sha256"
python="${PYTHON:-python3}"

fail() { echo "python/setup.sh: $*" >&2; exit 1; }

command -v "$python" >/dev/null 2>&1 || fail "no '$python' on PATH: install Python 3.10 or newer (or set PYTHON=/path/to/python3)"
"$python" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else 1)' \
    || fail "$("$python" --version 2>&1) is too old: Python 3.10 or newer is needed"
[ -f "$req" ] || fail "missing $req"
req_hash="$(sha256sum "$req" | cut -d' ' -f1)"
# The package's sources: what `pip install ./python` copies.
pkg_hash="$(cd "$here" && cat pyproject.toml README.md rtik/*.py | sha256sum | cut -d' ' -f1)"
want="$req_hash $pkg_hash"
have="$(cat "$stamp" 2>/dev/null || true)"

if [ -x "$venv/bin/python" ] && [ "$have" = "$want" ]; then
    echo "python/setup.sh: $venv is up to date with requirements.txt and the rtik package; nothing to do"
    exit 0
fi

if [ ! -x "$venv/bin/python" ]; then
    echo "python/setup.sh: creating $venv with $("$python" --version 2>&1)"
    "$python" -m venv "$venv" || fail "python3 -m venv failed (Debian/Ubuntu: apt-get install python3-venv)"
fi
rm -f "$stamp"
if [ "${have%% *}" != "$req_hash" ]; then
    echo "python/setup.sh: installing $(grep -cv '^\s*\(#\|$\)' "$req") pinned packages from requirements.txt"
    "$venv/bin/python" -m pip install --disable-pip-version-check -q -r "$req" \
        || fail "pip install -r requirements.txt failed (is PyPI reachable? see the messages above)"
fi
echo "python/setup.sh: installing the rtik package from $here"
"$venv/bin/python" -m pip install --disable-pip-version-check -q --force-reinstall --no-deps "$here" \
    || fail "pip install ./python failed (its build backend, flit_core, comes from PyPI; see the messages above)"
# Import from outside the source tree, so it is the installed copy that answers.
(cd / && "$venv/bin/python" -c 'import rtik, iceoryx2; print("python/setup.sh: rtik", rtik.__version__, "(layout", rtik.LAYOUT_VERSION, ") from", rtik.__file__)') \
    || fail "the installed packages do not import"
echo "$want" > "$stamp"
echo "python/setup.sh: done; run the tests with bash python/test.sh"
