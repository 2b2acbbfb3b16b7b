"""The simulator's communication reflex (rtik_sim.Brake), without processes: from any
state a jerk-limited command can be in, the setpoint comes to rest keeping its
velocity, acceleration and jerk limits, and within its position limits."""
import math

import numpy as np

from rtik_sim import Brake

DT = 1e-3


def brake_from(v0, a0, limits, lower=-1e9, upper=1e9, q0=0.0):
    v_max, a_max, j_max = limits
    b = Brake(np.array([q0]), np.array([v0]), np.array([a0]),
              (np.array([v_max]), np.array([a_max]), np.array([j_max])),
              np.array([lower]), np.array([upper]), DT)
    trace = [(b.q[0], b.qd[0], b.qdd[0])]
    while not b.at_rest():
        b.step()
        trace.append((b.q[0], b.qd[0], b.qdd[0]))
        assert len(trace) < 100_000, "never came to rest"
    return np.array(trace)


def test_from_any_reachable_state_the_brake_keeps_every_limit_and_ends_at_rest():
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(3000):
        v_max, a_max = rng.uniform(0.5, 4.0), rng.uniform(2.0, 30.0)
        j_max = a_max * rng.uniform(5.0, 1000.0)
        v0, a0 = rng.uniform(-v_max, v_max), rng.uniform(-a_max, a_max)
        if a0 * v0 > 0 and abs(v0) + a0 * a0 / (2 * j_max) > v_max:
            continue   # not a state a jerk-limited command within v_max can be in
        t = brake_from(v0, a0, (v_max, a_max, j_max))
        q, v, a = t[:, 0], t[:, 1], t[:, 2]
        assert np.abs(v).max() <= v_max * (1 + 1e-9)
        assert np.abs(a).max() <= a_max * (1 + 1e-9)
        assert (np.abs(np.diff(v)) / DT).max() <= a_max * (1 + 1e-9)
        assert (np.abs(np.diff(a)) / DT).max() <= j_max * (1 + 1e-9)
        assert v[-1] == 0.0 and a[-1] == 0.0
        # Not far from the time-optimal stop.
        ideal = abs(v0) / a_max + a_max / j_max + abs(a0) / j_max
        assert (len(t) - 1) * DT <= 1.5 * ideal + 2 * DT
        checked += 1
    assert checked > 2000


def test_the_brake_stays_within_the_position_limits():
    t = brake_from(3.0, 0.0, (math.pi, 10.0, 500.0), lower=-0.5, upper=0.2, q0=0.19)
    assert t[:, 0].max() <= 0.2 and t[:, 0].min() >= -0.5
