"""Shared set-up for the simulator's tests: they need sim/.venv (sim/setup.sh)."""
import os
import sys

import pytest

SIM = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REPO = os.path.dirname(SIM)
sys.path.insert(0, SIM)

try:
    import iceoryx2  # noqa: F401
    import mujoco  # noqa: F401
    import numpy  # noqa: F401
except ImportError as e:
    raise pytest.UsageError(
        f"{e}: the simulator's Python environment is missing. Run sim/setup.sh, then "
        f"sim/.venv/bin/python -m pytest sim/tests -q") from e
