"""A Python client through the Zenoh bridge: a controller, `rtik-bridge serve` beside
it and `rtik-bridge mirror` making a second local instance of it (TCP peers on this
host). The package connects to the mirror as to any instance, and its goal converges
on the controller behind the bridge. Timeouts are hang guards only."""
import math
import os
import signal
import socket
import subprocess
import time

import pytest

import rtik
from conftest import BIN, HANG_GUARD_S

BRIDGE = os.path.join(BIN, "rtik-bridge")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Bridge:
    def __init__(self, *args):
        if not os.access(BRIDGE, os.X_OK):
            pytest.fail(f"{BRIDGE} is missing: build it first with `cargo build --release -p rtik-bridge`")
        self.proc = subprocess.Popen([BRIDGE, *args, "--insecure"],
                                     stderr=subprocess.PIPE, text=True)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode, self.proc.stderr.read()


def test_a_python_client_on_a_mirror_drives_the_controller_behind_the_bridge(controller):
    ctl = controller()
    with ctl.connect() as near:  # the controller serves
        pass
    port = free_port()
    far = f"{ctl.instance}-far"
    serve = Bridge("serve", "--instance", ctl.instance, "--listen", f"tcp/127.0.0.1:{port}")
    mirror = Bridge("mirror", "--prefix", f"rtik/{ctl.instance}", "--instance", far,
                    "--connect", f"tcp/127.0.0.1:{port}")
    try:
        end = time.monotonic() + HANG_GUARD_S
        while True:
            assert mirror.proc.poll() is None, mirror.stop()
            try:
                c = rtik.connect(far, timeout=1.0)
                break
            except rtik.NoController:
                assert time.monotonic() < end, "the mirror never served"
        with c:
            assert c.model.name == near.model.name and c.model.joint_count == 8
            goal = [21.0, 19.0, 20.0]
            seq = c.goal(goal)
            cmd = c.wait_converged(seq, timeout=HANG_GUARD_S)
            assert math.dist(cmd.tip, goal) <= 1e-6
            # The controller's own Status names this client, as sent through the bridge.
            with rtik.connect(ctl.instance, observe=True) as watch:
                st = next(s for s in watch.status(timeout=HANG_GUARD_S)
                          if s.target_sequence == seq)
                assert st.target_client_id == c.client_id
    finally:
        code, said = mirror.stop()
        assert code == 0, said
        assert "0 refused, 0 model(s) of another hash refused; 1 target(s) out" in said, said
        code, said = serve.stop()
        assert code == 0, said
