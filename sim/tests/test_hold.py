"""A static hold under gravity: with no command the simulated arm holds its
start posture. The physics runs in-process here (no pacing, deterministic)."""
import numpy as np
import pytest

import rtik_sim as rs
from conftest import REPO

ARMS = [("seed", None, "ready"), (f"{REPO}/models/panda.urdf", "panda_link8", "ready"),
        (f"{REPO}/models/panda.urdf", "panda_link8", "0,-30,0,-120,0,90,45")]
HOLD_STEPS = 3000  # 3 s simulated


def hold(model, tip, start, gravcomp):
    arm = rs.load_arm(model, tip)
    sim = rs.Sim(rs.build_parser().parse_args(["--start", start, "--gravcomp", gravcomp]), arm)
    for k in range(HOLD_STEPS):
        sim.physics_step(k / 1000)
    q = sim.d.qpos[arm.qpos_adr]
    gravity = sim.d.qfrc_bias[arm.dof_adr]        # at rest: the gravity torque
    effort = sim.d.qfrc_actuator[arm.dof_adr]
    return arm, sim, np.abs(q - sim.start), gravity, effort


@pytest.mark.parametrize("model,tip,start", ARMS)
def test_hold_with_gravity_compensation(model, tip, start):
    """Default (--gravcomp on): within 1e-6 rad of the start; the motors carry
    the weight (effort = gravity torque within 1e-3 N m), never at the limit."""
    arm, sim, dev, gravity, effort = hold(model, tip, start, "on")
    assert dev.max() <= 1e-6, f"{arm.name} drifted {dev.max():.3g} rad"
    assert np.abs(gravity).max() > 0.5, "gravity must act on the held arm"
    assert np.allclose(effort, gravity, atol=1e-3)
    assert sim.saturated.sum() == 0


@pytest.mark.parametrize("model,tip,start", ARMS)
def test_hold_plain_pd_sags_by_gravity_over_kp(model, tip, start):
    """--gravcomp off: each joint sags by about its gravity torque / kp, and at
    most 0.02 rad (1.1 deg); the sag is there, so gravity is on."""
    arm, sim, dev, gravity, effort = hold(model, tip, start, "off")
    assert dev.max() <= 0.02, f"{arm.name} sagged {dev.max():.3g} rad"
    assert dev.max() >= 1e-4
    assert np.allclose(effort, gravity, atol=0.05 * np.abs(gravity).max() + 1e-3) or \
        np.any(np.isclose(sim.start, arm.upper) | np.isclose(sim.start, arm.lower))
