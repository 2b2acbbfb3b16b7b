"""Shared set-up for the Python package's tests: they run in python/.venv (made by
python/setup.sh, which installs the package with `pip install ./python`) against the
real controller, target/release/rtik-controller (or RTIK_BIN_DIR), each test on an
instance of its own. Every timeout here is a hang guard, never a bound on speed."""
import itertools
import os
import signal
import subprocess
import time

import pytest

TESTS = os.path.dirname(os.path.abspath(__file__))
PYTHON_DIR = os.path.dirname(TESTS)
REPO = os.path.dirname(PYTHON_DIR)
BIN = os.environ.get("RTIK_BIN_DIR", os.path.join(REPO, "target", "release"))
CONTROLLER = os.path.join(BIN, "rtik-controller")
HANG_GUARD_S = 60.0

try:
    import iceoryx2  # noqa: F401
    import rtik  # noqa: F401
except ImportError as e:
    raise pytest.UsageError(
        f"{e}: the package's Python environment is missing. Run python/setup.sh, then "
        f"python/test.sh") from e

_instances = itertools.count(1)


class Controller:
    """A real rtik-controller on its own instance, stopped with SIGINT at the end."""

    def __init__(self, *args):
        if not os.access(CONTROLLER, os.X_OK):
            pytest.fail(f"{CONTROLLER} is missing: build it first with `cargo build --release` "
                        f"(or set RTIK_BIN_DIR to the directory holding rtik-controller)")
        self.instance = f"pytest{os.getpid()}-{next(_instances)}"
        self.args = [CONTROLLER, "run", "--instance", self.instance, "--cpu", "1", *args]
        self.proc = subprocess.Popen(self.args, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.output = ""

    def connect(self, **kw):
        """Connects once the controller serves (it may take a moment to start)."""
        end = time.monotonic() + HANG_GUARD_S
        while True:
            if self.proc.poll() is not None:
                pytest.fail(f"the controller exited ({self.proc.returncode}) before serving:\n"
                            f"{self.stop()}")
            try:
                return rtik.connect(self.instance, **kw)
            except rtik.NoController:
                if time.monotonic() > end:
                    raise

    def pause(self):
        """SIGSTOP, returning once every thread of the controller is stopped (the
        signal is delivered asynchronously: a tick may run after kill(2) returns)."""
        self.proc.send_signal(signal.SIGSTOP)
        tasks = f"/proc/{self.proc.pid}/task"
        end = time.monotonic() + HANG_GUARD_S
        while True:
            states = []
            for t in os.listdir(tasks):
                try:
                    with open(f"{tasks}/{t}/stat") as f:
                        states.append(f.read().rsplit(")", 1)[1].split()[0])
                except FileNotFoundError:
                    continue
            if states and all(s in ("T", "t") for s in states):
                return
            if time.monotonic() > end:
                pytest.fail(f"the controller's threads did not stop after SIGSTOP: {states}")
            time.sleep(0.001)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdout and not self.proc.stdout.closed:
            self.output += self.proc.stdout.read()
            self.proc.stdout.close()
        return self.output


@pytest.fixture
def controller():
    """Starts controllers (`controller(*extra_args)`) and stops them after the test."""
    started = []

    def start(*args):
        c = Controller(*args)
        started.append(c)
        return c

    yield start
    for c in started:
        c.stop()
