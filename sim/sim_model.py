"""sim_model: the simulated arm's MuJoCo model for rtik_sim (docs/sim.md, "The
models"): the seed's MJCF as it is, or a URDF turned into MJCF with the chain's
joints, their torque limits, gains and actuators; `load_arm` compiles either into an
`Arm`, what the step loop in rtik_sim.py needs, and `parse_start` reads `--start`.
"""

import math
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import mujoco
import numpy as np

import rtik_wire as wire

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SEED_MJCF = os.path.join(REPO, "models", "seed-arm.xml")
MOVABLE = ("revolute", "continuous", "prismatic")

# Gains for a URDF model (the seed's MJCF states its own, by the same rules):
# kp = KP_PER_NM x the joint's torque limit (full torque at 1/60 rad of error),
# kv = 2 sqrt(kp M_ii) at the ready posture (critical damping there).
KP_PER_NM = 60.0
URDF_ARMATURE = 0.1   # kg m^2, a geared motor's reflected inertia (MuJoCo Menagerie's Panda)
URDF_DAMPING = 1.0    # N m s/rad, gear friction (ditto)
DEFAULT_EFFORT = 50.0  # N m, for a URDF joint without an effort limit


class SimError(Exception):
    """A bad option or model: printed as one line, exit 2."""


# ---------------------------------------------------------------- the model

@dataclass
class Arm:
    """A compiled MuJoCo arm: the controller's joints, in its order."""
    model: "mujoco.MjModel"
    name: str
    joint_names: list
    qpos_adr: list
    dof_adr: list
    lower: "np.ndarray"
    upper: "np.ndarray"
    torque_limit: "np.ndarray"
    kp: "np.ndarray"
    kv: "np.ndarray"
    home: "np.ndarray"
    ready: "np.ndarray"
    pos_act: list = field(default_factory=list)   # position actuator per joint
    vel_act: list = field(default_factory=list)   # velocity actuator per joint
    ff_act: list = field(default_factory=list)    # motor (torque) actuator per joint: the feed-forward
    source: str = ""

    @property
    def n(self):
        return len(self.joint_names)


def _urdf_chain(root, tip_link):
    """The movable joints from the URDF's root to its tip link, base first."""
    joints = root.findall("joint")
    by_child = {j.find("child").get("link"): j for j in joints}
    children = {}
    for j in joints:
        children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
    links = [link.get("name") for link in root.findall("link")]
    roots = [name for name in links if name not in by_child]
    if len(roots) != 1:
        raise SimError(f"the URDF has {len(roots)} root links ({', '.join(roots)}): one is needed")
    if tip_link is None:
        leaves = [name for name in links if name not in children]
        if len(leaves) != 1:
            raise SimError("the URDF has several leaf links; give --tip-link (the controller's): "
                           + ", ".join(leaves))
        tip_link = leaves[0]
    if tip_link not in links:
        raise SimError(f"--tip-link {tip_link}: no such link in the URDF (links: {', '.join(links)})")
    chain = []
    link = tip_link
    while link in by_child:
        j = by_child[link]
        if j.get("type") in MOVABLE:
            chain.append(j)
        link = j.find("parent").get("link")
    chain.reverse()
    if not chain:
        raise SimError(f"no movable joint between {roots[0]} and {tip_link}")
    return chain, tip_link


def _mjcf_from_urdf(path, tip_link):
    """The URDF as MJCF text, with only the chain's joints movable (others
    fixed: a gripper's fingers keep their mass), and the chain's effort limits."""
    try:
        tree = ET.parse(path)
    except (OSError, ET.ParseError) as e:
        raise SimError(f"--model {path}: {e}")
    root = tree.getroot()
    if root.tag != "robot":
        raise SimError(f"--model {path}: not a URDF (<robot> root element)")
    chain, tip_link = _urdf_chain(root, tip_link)
    chain_names = [j.get("name") for j in chain]
    no_mass = [j.find("child").get("link") for j in chain
               if root.find(f"link[@name='{j.find('child').get('link')}']/inertial") is None]
    if no_mass:
        raise SimError(f"--model {path}: link(s) {', '.join(no_mass)} on the chain have no "
                       f"<inertial> (mass and inertia): a physics simulation needs them "
                       f"(models/panda.urdf and models/ur5e.urdf have them)")
    efforts = []
    for j in root.findall("joint"):
        if j.get("type") in MOVABLE and j.get("name") not in chain_names:
            j.set("type", "fixed")
        if j.get("type") == "continuous":
            # rtik gives a continuous joint [-2 pi, 2 pi]; so does the sim
            j.set("type", "revolute")
            lim = j.find("limit") if j.find("limit") is not None else ET.SubElement(j, "limit")
            lim.set("lower", repr(-2 * math.pi))
            lim.set("upper", repr(2 * math.pi))
    for j in chain:
        lim = j.find("limit")
        e = float(lim.get("effort", "0")) if lim is not None else 0.0
        efforts.append(e if e > 0 else DEFAULT_EFFORT)
    for old in root.findall("mujoco"):
        root.remove(old)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", discardvisual="false", fusestatic="false",
                  balanceinertia="true", strippath="true")
    urdf_text = ET.tostring(root, encoding="unicode")
    try:
        m0 = mujoco.MjModel.from_xml_string(urdf_text)
    except ValueError as e:
        raise SimError(f"--model {path}: MuJoCo cannot load it: {e}")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "arm.xml")
        mujoco.mj_saveLastXML(out, m0)
        with open(out) as f:
            mjcf = ET.fromstring(f.read())
    return mjcf, chain_names, efforts, tip_link


def _add_actuation(mjcf, joint_names, efforts):
    """Gravity, the 1 kHz step, armature, gravity compensation through the
    motors, torque limits and a position and a velocity actuator per joint."""
    opt = mjcf.find("option")
    if opt is None:
        opt = ET.SubElement(mjcf, "option")
    opt.set("timestep", "0.001")
    opt.set("integrator", "implicitfast")
    opt.set("gravity", "0 0 -9.81")
    for body in mjcf.iter("body"):
        body.set("gravcomp", "1")
    for geom in mjcf.iter("geom"):
        geom.set("contype", "0")
        geom.set("conaffinity", "0")
    by_name = {j.get("name"): j for j in mjcf.iter("joint")}
    for name, effort in zip(joint_names, efforts):
        j = by_name[name]
        j.set("armature", repr(URDF_ARMATURE))
        j.set("damping", repr(URDF_DAMPING))
        j.set("frictionloss", "0")
        j.set("actuatorgravcomp", "true")
        j.set("actuatorfrcrange", f"{-effort!r} {effort!r}")
    act = mjcf.find("actuator")
    if act is None:
        act = ET.SubElement(mjcf, "actuator")
    for name, effort in zip(joint_names, efforts):
        ET.SubElement(act, "position", name=f"{name}_kp", joint=name, kp=repr(KP_PER_NM * effort))
    for name in joint_names:
        ET.SubElement(act, "velocity", name=f"{name}_kv", joint=name, kv="1")  # set below
    for name in joint_names:
        ET.SubElement(act, "motor", name=f"{name}_ff", joint=name, gear="1")


def _arm_from_model(m, name, joint_names, source, ready=None, set_kv=False):
    """Checks the compiled model and gathers what the loop needs."""
    n = len(joint_names)
    if n > wire.MAX_JOINTS:
        raise SimError(f"{n} joints: rtik carries at most {wire.MAX_JOINTS}")
    jids = []
    for jn in joint_names:
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jn)
        if jid < 0:
            raise SimError(f"joint {jn} is not in the MuJoCo model")
        if int(m.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            raise SimError(f"joint {jn}: only hinge and slide joints are simulated")
        jids.append(jid)
    lower = np.array([m.jnt_range[j][0] if m.jnt_limited[j] else -math.inf for j in jids])
    upper = np.array([m.jnt_range[j][1] if m.jnt_limited[j] else math.inf for j in jids])
    torque = np.array([m.jnt_actfrcrange[j][1] if m.jnt_actfrclimited[j] else math.inf for j in jids])
    pos_act, vel_act, ff_act = [None] * n, [None] * n, [None] * n
    for a in range(m.nu):
        if int(m.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT):
            continue
        jid = int(m.actuator_trnid[a][0])
        if jid not in jids:
            continue
        i = jids.index(jid)
        # position: bias -kp q; velocity: bias -kv qdot (MuJoCo's shortcuts)
        if m.actuator_biasprm[a][1] != 0:
            pos_act[i] = a
        elif m.actuator_biasprm[a][2] != 0:
            vel_act[i] = a
        elif m.actuator_gainprm[a][0] == 1 and not any(m.actuator_biasprm[a][:3]):
            ff_act[i] = a   # a motor: force = ctrl
    for i, jn in enumerate(joint_names):
        if pos_act[i] is None or vel_act[i] is None or ff_act[i] is None:
            raise SimError(f"joint {jn} needs a position, a velocity and a motor actuator "
                           f"in the model")
    home = np.clip(np.zeros(n), lower, upper)
    ready = home.copy() if ready is None else np.asarray(ready, dtype=float)
    qpos_adr = [int(m.jnt_qposadr[j]) for j in jids]
    dof_adr = [int(m.jnt_dofadr[j]) for j in jids]
    if set_kv:
        d = mujoco.MjData(m)
        d.qpos[qpos_adr] = ready
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        for i in range(n):
            kp = m.actuator_gainprm[pos_act[i]][0]
            kv = 2.0 * math.sqrt(kp * full[dof_adr[i], dof_adr[i]])
            m.actuator_gainprm[vel_act[i]][0] = kv
            m.actuator_biasprm[vel_act[i]][2] = -kv
    kp = np.array([m.actuator_gainprm[a][0] for a in pos_act])
    kv = np.array([m.actuator_gainprm[a][0] for a in vel_act])
    return Arm(model=m, name=name, joint_names=list(joint_names), qpos_adr=qpos_adr,
               dof_adr=dof_adr, lower=lower, upper=upper, torque_limit=torque, kp=kp, kv=kv,
               home=home, ready=ready, pos_act=pos_act, vel_act=vel_act, ff_act=ff_act,
               source=source)


def load_arm(model_arg, tip_link=None):
    """`seed`, an MJCF file (.xml, with its actuators) or a URDF (.urdf)."""
    path = SEED_MJCF if model_arg == "seed" else model_arg
    if not os.path.isfile(path):
        raise SimError(f"--model {model_arg}: no such file (give `seed`, an .xml MJCF or a .urdf)")
    if path.endswith(".xml"):
        if tip_link is not None:
            raise SimError("--tip-link is for a URDF model; an MJCF's chain is all its joints")
        try:
            m = mujoco.MjModel.from_xml_path(path)
        except ValueError as e:
            raise SimError(f"--model {path}: MuJoCo cannot load it: {e}")
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
        kid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "ready")
        ready = None
        if kid >= 0:
            ready = [m.key_qpos[kid][m.jnt_qposadr[j]] for j in range(m.njnt)]
        name = "seed-arm" if model_arg == "seed" else os.path.splitext(os.path.basename(path))[0]
        return _arm_from_model(m, name, names, path, ready=ready)
    if path.endswith(".urdf"):
        mjcf, names, efforts, tip = _mjcf_from_urdf(path, tip_link)
        _add_actuation(mjcf, names, efforts)
        try:
            m = mujoco.MjModel.from_xml_string(ET.tostring(mjcf, encoding="unicode"))
        except ValueError as e:
            raise SimError(f"--model {path}: the generated MJCF does not compile: {e}")
        arm = _arm_from_model(m, mjcf.get("model", "arm"), names, f"{path} (tip {tip})",
                              set_kv=True)
        return arm
    raise SimError(f"--model {model_arg}: give `seed`, an MJCF .xml or a URDF .urdf "
                   f"(a TOML model has no masses: use the seed's MJCF with --model seed)")


def parse_start(arg, arm):
    if arg == "home":
        return arm.home.copy()
    if arg == "ready":
        return arm.ready.copy()
    try:
        deg = [float(x) for x in arg.split(",")]
    except ValueError:
        raise SimError(f"--start {arg}: home, ready, or one angle per joint in degrees, comma separated")
    if len(deg) != arm.n:
        raise SimError(f"--start {arg}: {len(deg)} values for {arm.n} joints")
    q = np.radians(deg)
    for i, v in enumerate(q):
        if not (arm.lower[i] <= v <= arm.upper[i]) or not math.isfinite(v):
            raise SimError(f"--start: joint {arm.joint_names[i]} = {deg[i]} deg is outside its limits "
                           f"[{math.degrees(arm.lower[i]):.2f}, {math.degrees(arm.upper[i]):.2f}] deg")
    return q
