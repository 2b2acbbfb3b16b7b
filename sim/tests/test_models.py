"""The MuJoCo models against rtik's kinematics: the seed MJCF gives
docs/seed-arm.md's FK test vectors, joint names and limits; the Panda loaded from
its URDF keeps the chain's joints, order, limits and FK."""
import math
import os
import tomllib
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

import rtik_sim as rs
from conftest import REPO

# docs/seed-arm.md, "Forward-kinematics test vectors": q (deg) -> tip (length units)
SEED_FK = [
    ([0, 0, 0, 0, 0, 0, 0, 0], (0, 0, 56)),
    ([0, 90, 0, 0, 0, 0, 0, 0], (0, -56, 0)),
    ([90, 90, 0, 0, 0, 0, 0, 0], (56, 0, 0)),
    ([10, 20, 30, 40, 50, 60, 70, 80], (25.595762, -5.070524, 25.739956)),
    ([0, 45, 0, 45, 0, 45, 0, 45], (0, -33.798990, -14)),
    ([-30, 60, 15, -45, 90, 30, -60, 20], (-3.953028, -25.306326, 43.846389)),
    # "ready": docs/seed-arm.md, singular postures
    ([0, 30, 0, 30, 0, 30, 0, 30], (0, -45.248711, 12.124356)),
]
SEED_UNIT_M = 0.01  # models/seed-arm.xml: one seed length unit = 1 cm


def tip_of(m, d, q, qpos_adr, site=None, body=None):
    d.qpos[qpos_adr] = q
    mujoco.mj_kinematics(m, d)
    if site is not None:
        return d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)].copy()
    return d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)].copy()


@pytest.mark.parametrize("q_deg,tip", SEED_FK)
def test_seed_mjcf_fk_matches_rtik_vectors(q_deg, tip):
    arm = rs.load_arm("seed")
    d = mujoco.MjData(arm.model)
    got = tip_of(arm.model, d, np.radians(q_deg), arm.qpos_adr, site="tip") / SEED_UNIT_M
    # the vectors are given to 6 decimals
    assert np.allclose(got, tip, atol=2e-6), f"q {q_deg}: MuJoCo tip {got}, rtik {tip}"


def test_seed_mjcf_joints_limits_ready_match_toml():
    arm = rs.load_arm("seed")
    with open(os.path.join(REPO, "models", "seed-arm.toml"), "rb") as f:
        toml = tomllib.load(f)
    assert arm.joint_names == [j["name"] for j in toml["joints"]]
    for i, j in enumerate(toml["joints"]):
        lo, hi = (math.radians(v) for v in j["limits"])
        assert arm.lower[i] == pytest.approx(lo, abs=1e-12)
        assert arm.upper[i] == pytest.approx(hi, abs=1e-12)
    assert np.allclose(arm.ready, np.radians(toml["ready"]), atol=1e-12)
    # masses and inertias are stated in the file, not defaulted
    assert sum(arm.model.body_mass) == pytest.approx(5.2)
    assert np.all(arm.torque_limit > 0) and np.all(np.isfinite(arm.torque_limit))


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def _axis_angle(axis, a):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * kx + (1 - math.cos(a)) * kx @ kx


def urdf_fk(path, tip, q):
    """The URDF's own FK (rtik's reading: R = Rz(yaw) Ry(pitch) Rx(roll)), independent of MuJoCo."""
    root = ET.parse(path).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain, link = [], tip
    while link in by_child:
        chain.append(by_child[link])
        link = by_child[link].find("parent").get("link")
    chain.reverse()
    R, p, i = np.eye(3), np.zeros(3), 0
    for j in chain:
        o = j.find("origin")
        xyz = [float(v) for v in o.get("xyz", "0 0 0").split()] if o is not None else [0, 0, 0]
        rpy = [float(v) for v in o.get("rpy", "0 0 0").split()] if o is not None else [0, 0, 0]
        p = p + R @ np.array(xyz)
        R = R @ _rpy(*rpy)
        if j.get("type") in rs.MOVABLE:
            axis = [float(v) for v in j.find("axis").get("xyz").split()]
            R = R @ _axis_angle(axis, q[i])
            i += 1
    return p


def test_panda_from_urdf_keeps_chain_limits_and_fk():
    path = os.path.join(REPO, "models", "panda.urdf")
    arm = rs.load_arm(path, "panda_link8")
    assert arm.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    root = ET.parse(path).getroot()
    for i, name in enumerate(arm.joint_names):
        lim = root.find(f"joint[@name='{name}']/limit")
        assert arm.lower[i] == pytest.approx(float(lim.get("lower")))
        assert arm.upper[i] == pytest.approx(float(lim.get("upper")))
        assert arm.torque_limit[i] == pytest.approx(float(lim.get("effort")))
    d = mujoco.MjData(arm.model)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.uniform(arm.lower, arm.upper)
        got = tip_of(arm.model, d, q, arm.qpos_adr, body="panda_link8")
        assert np.allclose(got, urdf_fk(path, "panda_link8", q), atol=1e-9)
    # the hand and fingers beyond the flange keep their mass (fingers fixed)
    assert sum(arm.model.body_mass) == pytest.approx(
        sum(float(m.get("value")) for m in root.iter("mass")))


def test_bad_models_and_options_are_clear():
    with pytest.raises(rs.SimError, match="no such file"):
        rs.load_arm("models/nope.urdf")
    with pytest.raises(rs.SimError, match="several leaf links; give --tip-link"):
        rs.load_arm(os.path.join(REPO, "models", "panda.urdf"))
    with pytest.raises(rs.SimError, match="no such link"):
        rs.load_arm(os.path.join(REPO, "models", "panda.urdf"), "panda_link99")
    with pytest.raises(rs.SimError, match="have no <inertial>"):
        rs.load_arm(os.path.join(REPO, "models", "iiwa14.urdf"), "tool0")
    with pytest.raises(rs.SimError, match="TOML model has no masses"):
        rs.load_arm(os.path.join(REPO, "models", "seed-arm.toml"))
    arm = rs.load_arm("seed")
    with pytest.raises(rs.SimError, match="8 joints"):
        rs.parse_start("0,1", arm)
    with pytest.raises(rs.SimError, match="outside its limits"):
        rs.parse_start("0,130,0,0,0,0,0,0", arm)
    for bad in (["--drop", "1.5"], ["--push-at", "1"], ["--latency-ms", "-1"], ["--instance", "a b"]):
        with pytest.raises((rs.SimError, ValueError)):
            rs.check_args(rs.build_parser().parse_args(bad))
    with pytest.raises(rs.SimError, match="--priority is 0 .* from 1 to 99"):
        rs.check_args(rs.build_parser().parse_args(["--priority", "100"]))
    with pytest.raises(rs.SimError, match="--spin-us must be from 0 to below"):
        rs.check_args(rs.build_parser().parse_args(["--wake", "spin", "--spin-us", "1000"]))


def test_ur5e_from_urdf_loads_and_holds():
    path = os.path.join(REPO, "models", "ur5e.urdf")
    arm = rs.load_arm(path, "tool0")
    assert arm.n == 6 and arm.joint_names[0] == "shoulder_pan_joint"
    sim = rs.Sim(rs.build_parser().parse_args(["--start", "ready"]), arm)
    for k in range(1000):
        sim.physics_step(k / 1000)
    assert np.abs(sim.d.qpos[arm.qpos_adr] - sim.start).max() <= 1e-6


def test_the_python_layout_version_is_the_documented_one():
    import pathlib
    import re

    import rtik_wire as wire

    doc = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "protocol.md").read_text()
    versions = set(re.findall(r"must be (\d+) \(`LAYOUT_VERSION`\)", doc))
    assert versions == {str(wire.LAYOUT_VERSION)}, versions


def test_every_python_payload_matches_the_document_field_by_field():
    """Each ctypes payload has the fields, offsets and size of its table in
    docs/protocol.md (a layout change without the Python side fails here)."""
    import ctypes
    import pathlib
    import re

    import rtik_wire as wire

    doc = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "protocol.md").read_text()
    tables, current = {}, None
    for line in doc.splitlines():
        m = re.match(r"### \w+ \(`(rtik::\w+)`, (\d+) bytes", line)
        if line.startswith("### "):
            current = None
        if m:
            current = m.group(1)
            tables[current] = (int(m.group(2)), [])
        elif current:
            cells = [c.strip() for c in line.split("|")]
            if len(cells) >= 5 and cells[3].isdigit():
                tables[current][1].append((cells[1], int(cells[3])))
    payloads = [wire.JointCommand, wire.JointState, wire.Target, wire.ModelInfo,
                wire.Status, wire.Percentiles]
    for t in payloads:
        name = t.type_name() if hasattr(t, "type_name") else "rtik::" + t.__name__
        size, rows = tables[name]
        assert ctypes.sizeof(t) == size, name
        assert [(f, getattr(t, f).offset) for f, _ in t._fields_] == rows, name
