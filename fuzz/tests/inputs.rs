//! Every parser and decoder of rtik fed arbitrary bytes and mutations of
//! valid inputs (bytes flipped, cut, repeated, deleted, inserted): the
//! URDF and TOML model readers, the controller's configuration, the MCAP
//! recording reader, and every wire payload, decoded and offered to a live
//! control core. None may panic, and what they accept must be sound (a
//! model of 1 to 16 joints; commands finite and within the limits).
//!
//! The cases per target are scaled by `FUZZ_SCALE` (default 40: the short
//! run of the test suite, 228,000 inputs in about 20 s; `FUZZ_SCALE=1000`
//! is the longer run of `docs/reliability.md`). Inputs proptest shrinks to are
//! kept in `inputs.proptest-regressions` and run first every time.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use rtik_control::{ControlCore, CoreConfig, FeedbackConfig, Nanos, Tick};
use rtik_kinematics::{Model, UrdfChain};
use rtik_shared_types::{
    ControllerState, Feedback, JointCommand, JointState, ModelInfo, Status, Target, WireBytes,
};

fn cases(base: u32) -> u32 {
    let scale: u32 = std::env::var("FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(40);
    base.saturating_mul(scale.max(1))
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn seed(path: &str) -> Vec<u8> {
    std::fs::read(repo(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// One edit of a byte string.
#[derive(Clone, Debug)]
enum Edit {
    Flip { at: usize, byte: u8 },
    Delete { at: usize, len: usize },
    Insert { at: usize, bytes: Vec<u8> },
    Repeat { at: usize, len: usize, times: usize },
    Cut { at: usize },
}

fn edit() -> impl Strategy<Value = Edit> {
    let at = any::<usize>();
    prop_oneof![
        4 => (at, any::<u8>()).prop_map(|(at, byte)| Edit::Flip { at, byte }),
        2 => (at, 1usize..64).prop_map(|(at, len)| Edit::Delete { at, len }),
        2 => (at, prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Edit::Insert { at, bytes }),
        1 => (at, 1usize..256, 1usize..64)
            .prop_map(|(at, len, times)| Edit::Repeat { at, len, times }),
        1 => at.prop_map(|at| Edit::Cut { at }),
    ]
}

fn apply(mut b: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = b.len().max(1);
        match e {
            Edit::Flip { at, byte } => {
                if !b.is_empty() {
                    let i = at % n;
                    b[i] = *byte;
                }
            }
            Edit::Delete { at, len } => {
                let i = (at % n).min(b.len());
                let end = (i + len).min(b.len());
                b.drain(i..end);
            }
            Edit::Insert { at, bytes } => {
                let i = (at % n).min(b.len());
                b.splice(i..i, bytes.iter().copied());
            }
            Edit::Repeat { at, len, times } => {
                let i = (at % n).min(b.len());
                let end = (i + len).min(b.len());
                let piece = b[i..end].to_vec();
                for _ in 0..*times {
                    b.splice(end..end, piece.iter().copied());
                }
            }
            Edit::Cut { at } => b.truncate(at % n),
        }
    }
    b
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(edit(), 1..6)
}

/// A model a reader accepted is one the controller can run.
fn sound(m: &Model) {
    assert!((1..=16).contains(&m.dof()), "{} joints", m.dof());
    for i in 0..m.dof() {
        assert!(m.lower_limits()[i] < m.upper_limits()[i]);
    }
}

const ARMS: [(&str, Option<&str>); 4] = [
    ("models/panda.urdf", Some("panda_link8")),
    ("models/ur5e.urdf", None),
    ("models/iiwa14.urdf", None),
    ("models/seed-arm.urdf", None),
];

fn urdf(bytes: &[u8], tip: Option<&str>) {
    let text = String::from_utf8_lossy(bytes);
    let chain = UrdfChain {
        base_link: None,
        tip_link: tip.map(str::to_string),
    };
    if let Ok(m) = Model::from_urdf_str(&text, Path::new("fuzz.urdf"), &chain) {
        sound(&m);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(400), ..ProptestConfig::default() })]

    #[test]
    fn urdf_of_arbitrary_bytes_is_refused_or_sound(bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        urdf(&bytes, None);
    }

    #[test]
    fn mutated_shipped_urdfs_are_refused_or_sound(arm in 0usize..4, e in edits()) {
        let (path, tip) = ARMS[arm];
        urdf(&apply(seed(path), &e), tip);
    }

    #[test]
    fn mutated_toml_models_are_refused_or_sound(e in edits()) {
        let text = String::from_utf8_lossy(&apply(seed("models/seed-arm.toml"), &e)).into_owned();
        if let Ok(m) = Model::from_toml_str(&text, Path::new("fuzz.toml")) {
            sound(&m);
        }
    }

    #[test]
    fn toml_models_of_arbitrary_bytes_are_refused_or_sound(bytes in prop::collection::vec(any::<u8>(), 0..1024)) {
        if let Ok(m) = Model::from_toml_str(&String::from_utf8_lossy(&bytes), Path::new("fuzz.toml")) {
            sound(&m);
        }
    }
}

const CONFIG: &str = r#"
instance = "fuzz"
rate_hz = 1000
wait = "hybrid"
spin_us = 50
priority = 0
lock_memory = false
method = "lm"
iterations_per_tick = 4
position_tolerance = 1e-6
orientation_tolerance = 1e-6
cartesian_speed = 100.0
joint_velocity_deg_s = 180.0
joint_acceleration_deg_s2 = 600
joint_jerk_deg_s3 = 30000
velocity_scale = 1.0
start = [0, 30, 0, 30, 0, 30, 0, 30]
stale_after_s = 1.0
feedback = "state"
clock = "robot"
state_timeout_periods = 50
max_state_age_periods = 50
max_missed_states = 10
resync_bound = 0.1
auto_resync = false
status_hz = 10.0
duration_s = 60
"#;

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(300), ..ProptestConfig::default() })]

    /// A configuration file the controller accepts builds a core that runs.
    #[test]
    fn mutated_configurations_are_refused_or_run(e in edits()) {
        let dir = std::env::temp_dir().join(format!("rtik-fuzz-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("c-{:?}.toml", std::thread::current().id()));
        std::fs::write(&path, apply(CONFIG.as_bytes().to_vec(), &e)).unwrap();
        let args = rtik_controller::config::RunArgs {
            config: Some(path),
            ..rtik_controller::config::RunArgs::default()
        };
        if let Ok(cfg) = rtik_controller::config::RunConfig::resolve(&args) {
            let model = Model::seed_arm();
            if let Ok(start) = cfg.start_posture(&model) {
                let mut core = ControlCore::new(model, cfg.core_config(), start);
                if core.smoother().limits().check(core.model().dof()).is_ok() {
                    for k in 0..20 {
                        core.tick(&Tick::at(k, cfg.period() * k));
                    }
                }
            }
        }
    }
}

/// A small recording of every channel, as `rtik-client record` writes it.
fn recording() -> Vec<u8> {
    let path = std::env::temp_dir().join(format!("rtik-fuzz-{}.mcap", std::process::id()));
    let mut r = rtik_lab::recording::Recorder::create(&path, "fuzz").unwrap();
    let model = Model::seed_arm().to_wire();
    r.model(&model, 1).unwrap();
    for k in 0..300u64 {
        r.target(&Target::position(k + 1, k, [20.0, 20.0, 20.0]), 10 + k)
            .unwrap();
        let c = JointCommand {
            tick: k,
            ..JointCommand::default()
        };
        r.command(&c, 10 + k).unwrap();
        if k % 10 == 0 {
            r.status(&Status::default(), 10 + k).unwrap();
            r.joint_state(&JointState::default(), 10 + k).unwrap();
        }
    }
    r.finish().unwrap();
    let b = std::fs::read(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(400), ..ProptestConfig::default() })]

    #[test]
    fn mutated_recordings_are_read_or_refused_never_a_panic(e in edits()) {
        let b = apply(recording(), &e);
        let _ = rtik_lab::recording::read_from_bytes(Path::new("fuzz.mcap"), &b);
    }

    #[test]
    fn recordings_of_arbitrary_bytes_are_refused(tail in prop::collection::vec(any::<u8>(), 0..4096)) {
        // Past the magic, so the reader goes in.
        let mut b = b"\x89MCAP0\r\n".to_vec();
        b.extend_from_slice(&tail);
        let _ = rtik_lab::recording::read_from_bytes(Path::new("fuzz.mcap"), &b);
    }
}

/// A core on the seed arm with joint-state feedback, started.
fn live_core() -> ControlCore {
    let model = Model::seed_arm();
    let cfg = CoreConfig {
        feedback: FeedbackConfig {
            mode: Feedback::State,
            ..FeedbackConfig::default()
        },
        ..CoreConfig::default()
    };
    let start = model.ready();
    let mut core = ControlCore::new(model, cfg, start);
    let mut s = JointState {
        joint_count: 8,
        sequence: 1,
        stamp_ns: 1_000_000,
        valid: rtik_shared_types::STATE_POSITION,
        ..JointState::default()
    };
    s.position[..8].copy_from_slice(&start.as_slice()[..8]);
    core.offer_state(&s, Nanos::from_millis(1));
    core.tick(&Tick::at(0, Nanos::from_millis(1)));
    core
}

/// The commands of a core keep their limits, whatever it was offered.
fn commands_sound(core: &ControlCore) {
    let c = core.command();
    let (lo, hi) = (core.model().lower_limits(), core.model().upper_limits());
    let lim = core.smoother().limits();
    for i in 0..core.model().dof() {
        assert!(c.q[i].is_finite() && c.qdot[i].is_finite() && c.qddot[i].is_finite());
        assert!(c.q[i] >= lo[i] && c.q[i] <= hi[i]);
        assert!(c.qdot[i].abs() <= lim.velocity[i] * (1.0 + 1e-9));
    }
}

/// Bytes that decode as `T` where possible: arbitrary ones, or a valid
/// payload with edits of the same length (so they still decode).
fn payload_bytes<T: WireBytes + Copy>(valid: T) -> impl Strategy<Value = Vec<u8>> {
    let n = std::mem::size_of::<T>();
    let base = valid.as_bytes().to_vec();
    prop_oneof![
        prop::collection::vec(any::<u8>(), n),
        prop::collection::vec((0..n, any::<u8>()), 1..12).prop_map(move |flips| {
            let mut b = base.clone();
            for (i, v) in flips {
                b[i] = v;
            }
            b
        }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(600), ..ProptestConfig::default() })]

    #[test]
    fn any_target_is_taken_or_refused_and_the_commands_keep_their_limits(
        b in payload_bytes(Target::joints(1, 0, &[0.1; 8]))
    ) {
        let t = Target::from_bytes(&b).expect("the size of a Target");
        let _ = t.check();
        let mut core = live_core();
        let _ = core.offer(&t, Nanos::from_millis(2));
        for k in 1..60 {
            core.tick(&Tick::at(k, Nanos::from_millis(k + 1)));
            commands_sound(&core);
        }
    }

    #[test]
    fn any_joint_state_is_taken_or_refused_and_the_commands_keep_their_limits(
        b in payload_bytes(JointState { joint_count: 8, sequence: 2, stamp_ns: 2_000_000, valid: 3, ..JointState::default() })
    ) {
        let s = JointState::from_bytes(&b).expect("the size of a JointState");
        let mut core = live_core();
        core.offer_state(&s, Nanos::from_millis(2));
        for k in 1..60 {
            core.tick(&Tick::at(k, Nanos::from_millis(k + 1)));
            commands_sound(&core);
        }
        prop_assert!(core.state() != ControllerState::Waiting);
    }

    #[test]
    fn any_model_announcement_is_rebuilt_or_refused(b in payload_bytes(Model::seed_arm().to_wire())) {
        let info = ModelInfo::from_bytes(&b).expect("the size of a ModelInfo");
        if let Ok(m) = Model::from_wire(&info) {
            sound(&m);
        }
    }

    #[test]
    fn any_command_and_status_decode_to_known_values_or_errors(
        c in payload_bytes(JointCommand::default()),
        s in payload_bytes(Status::default()),
    ) {
        let c = JointCommand::from_bytes(&c).expect("the size of a JointCommand");
        let _ = (c.state(), c.mode(), c.slowing());
        let s = Status::from_bytes(&s).expect("the size of a Status");
        let _ = (s.state(), s.mode(), s.slowing(), s.last_reject_reason(), s.model());
    }

    #[test]
    fn payloads_of_the_wrong_size_are_refused(len in 0usize..5000) {
        let b = vec![0u8; len];
        prop_assert_eq!(Target::from_bytes(&b).is_some(), len == std::mem::size_of::<Target>());
        prop_assert_eq!(JointState::from_bytes(&b).is_some(), len == std::mem::size_of::<JointState>());
        prop_assert_eq!(ModelInfo::from_bytes(&b).is_some(), len == std::mem::size_of::<ModelInfo>());
    }
}
