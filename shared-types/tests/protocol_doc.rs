//! `docs/protocol.md` states every payload's size, alignment, field types and
//! offsets, the service QoS and the enumeration values; this test parses it
//! and holds the Rust definitions to it.

use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};

use iceoryx2::prelude::ZeroCopySend;
use rtik_shared_types::*;

fn doc() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md"))
        .expect("docs/protocol.md")
}

/// A field as the document lists it: name, type, offset.
type Field = (String, String, usize);
/// A payload table: iceoryx2 type name, size, alignment, fields.
type Table = (String, usize, usize, Vec<Field>);

/// `### Name (`type`, N bytes, alignment A)` followed by `| field | type | offset | ... |` rows.
fn tables(doc: &str) -> BTreeMap<String, Table> {
    let mut out = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix("### ") {
            current = None;
            if let Some((name, rest)) = h.split_once(" (`") {
                let (ty, rest) = rest.split_once("`, ").unwrap();
                let size: usize = rest.split(' ').next().unwrap().parse().unwrap();
                let align: usize = rest
                    .rsplit(' ')
                    .next()
                    .unwrap()
                    .trim_end_matches(')')
                    .parse()
                    .unwrap();
                out.insert(name.to_string(), (ty.to_string(), size, align, Vec::new()));
                current = Some(name.to_string());
            }
        } else if let Some(name) = &current {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            if cells.len() >= 5 {
                if let Ok(offset) = cells[3].parse::<usize>() {
                    out.get_mut(name).unwrap().3.push((
                        cells[1].to_string(),
                        cells[2].to_string(),
                        offset,
                    ));
                }
            }
        }
    }
    out
}

macro_rules! fields {
    ($t:ty: $($f:ident : $ty:literal),* $(,)?) => {
        vec![$((stringify!($f).to_string(), $ty.to_string(), offset_of!($t, $f))),*]
    };
}

fn check<T: ZeroCopySend>(docs: &BTreeMap<String, Table>, name: &str, actual: Vec<Field>) {
    let (ty, size, align, rows) = docs
        .get(name)
        .unwrap_or_else(|| panic!("no table for {name}"));
    // SAFETY: type_name only reads a static string.
    let type_name = unsafe { <T as ZeroCopySend>::type_name() };
    assert_eq!(type_name, ty.as_str(), "{name}: iceoryx2 type name");
    assert_eq!(size_of::<T>(), *size, "{name}: size");
    assert_eq!(align_of::<T>(), *align, "{name}: alignment");
    assert_eq!(rows, &actual, "{name}: fields, types and offsets");
    // No implicit padding: every field starts where the one before it ends,
    // and the last one ends at the payload's size.
    let mut end = 0;
    for (field, ty, offset) in rows {
        assert_eq!(*offset, end, "{name}: padding before `{field}`");
        end = offset + type_size(docs, ty);
    }
    assert_eq!(end, *size, "{name}: padding after the last field");
}

/// The size in bytes of a type as the document writes it: `u32`, `f64`,
/// `[T; N]` (nested too), or a payload with its own table.
fn type_size(docs: &BTreeMap<String, Table>, ty: &str) -> usize {
    if let Some(inner) = ty.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
        let (elem, n) = inner.rsplit_once("; ").expect("an array type `[T; N]`");
        return type_size(docs, elem) * n.parse::<usize>().expect("an array length");
    }
    match ty {
        "u8" => 1,
        "u32" => 4,
        "u64" | "f64" => 8,
        other => {
            docs.get(other)
                .unwrap_or_else(|| panic!("unknown type `{other}`"))
                .1
        }
    }
}

#[test]
fn payload_sizes_alignments_and_offsets_are_those_the_document_states() {
    let d = tables(&doc());
    check::<Target>(
        &d,
        "Target",
        fields!(Target:
        layout_version: "u32", task: "u32", sequence: "u64", send_time_ns: "u64",
        position: "[f64; 3]", orientation: "[f64; 4]", max_speed: "f64",
        kind: "u32", frame: "u32", joint_count: "u32", reserved: "u32", joints: "[f64; 16]",
        twist: "[f64; 6]", timeout_ns: "u64", speed_override: "f64", client_id: "u64"),
    );
    check::<JointCommand>(
        &d,
        "JointCommand",
        fields!(JointCommand:
        layout_version: "u32", state: "u32", tick: "u64", deadline_ns: "u64", publish_ns: "u64",
        target_sequence: "u64", target_send_ns: "u64", joint_count: "u32", reserved: "u32",
        q: "[f64; 16]", qdot: "[f64; 16]", position_error: "f64", orientation_error: "f64",
        sigma_min: "f64", tip: "[f64; 3]",
        qddot: "[f64; 16]", trajectory_time_ns: "u64",
        mode: "u32", slowing: "u32", speed_override: "f64",
        wake_ns: "u64", targets_taken: "u64", states_taken: "u64", target_client_id: "u64",
        closest_distance: "f64", closest_shape: "u32", closest_other: "u32", closest_kind: "u32",
        reserved_closest: "u32"),
    );
    check::<JointState>(
        &d,
        "JointState",
        fields!(JointState:
        layout_version: "u32", joint_count: "u32", sequence: "u64", stamp_ns: "u64",
        valid: "u32", reserved: "u32", position: "[f64; 16]", velocity: "[f64; 16]",
        effort: "[f64; 16]"),
    );
    check::<Percentiles>(
        &d,
        "Percentiles",
        fields!(Percentiles:
        p50_ns: "u64", p99_ns: "u64", p999_ns: "u64", max_ns: "u64"),
    );
    check::<Status>(
        &d,
        "Status",
        fields!(Status:
        layout_version: "u32", state: "u32", pid: "u32", joint_count: "u32", sequence: "u64",
        time_ns: "u64", rate_hz: "f64", ticks: "u64", overruns: "u64", targets_received: "u64",
        targets_rejected: "u64", targets_superseded: "u64", last_reject_reason: "u32", stale: "u32",
        target_sequence: "u64", lateness: "Percentiles", lateness_interval: "Percentiles",
        compute: "Percentiles", compute_interval: "Percentiles", loop_allocations: "u64",
        transport_allocations: "u64", target_age_ns: "u64", model_name: "[u8; 32]",
        system_allocations: "u64", pool_high_water_bytes: "u64", mode: "u32", slowing: "u32",
        speed_override: "f64", requested_override: "f64", halts: "u64", stream_timeouts: "u64",
        states_received: "u64", states_rejected: "u64", state_age_ns: "u64", state_error: "f64",
        feedback: "u32", clock: "u32", fault_reason: "u32", reserved: "u32", faults: "u64",
        resets: "u64", states_missed: "u64", state_sequence: "u64", state_delay_ns: "u64",
        target_client_id: "u64", rejected_client_id: "u64", rejected_sequence: "u64",
        stalls: "u64", targets_lost: "u64", halts_recovered: "u64", wakeups_ignored: "u64",
        closest_distance: "f64", stop_distance: "f64", collision_stops: "u64",
        scene_version: "u64", closest_shape: "u32", closest_other: "u32", closest_kind: "u32",
        collision_shapes: "u32", obstacles: "u32", reserved_collision: "u32"),
    );
    check::<ModelInfo>(
        &d,
        "ModelInfo",
        fields!(ModelInfo:
        layout_version: "u32", joint_count: "u32", name: "[u8; 32]", hash: "u64", reach: "f64",
        base: "[f64; 12]", tool: "[f64; 12]", joint_names: "[[u8; 32]; 16]", kinds: "[u32; 16]",
        origins: "[[f64; 12]; 16]", axes: "[[f64; 3]; 16]", offsets: "[f64; 16]",
        lower: "[f64; 16]", upper: "[f64; 16]", max_velocity: "[f64; 16]", ready: "[f64; 16]",
        max_acceleration: "[f64; 16]", max_jerk: "[f64; 16]", command_max_velocity: "[f64; 16]",
        command_max_acceleration: "[f64; 16]", command_max_jerk: "[f64; 16]", jerk_limited: "u32",
        reserved: "u32"),
    );
}

/// The `| value | name | meaning |` table under `### {heading}` holds exactly
/// these values and names, in this order, and each value decodes to itself.
fn enumeration(doc: &str, heading: &str, values: &[(u32, &str)]) {
    let mut rows = Vec::new();
    let mut inside = false;
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix("### ") {
            inside = h == heading;
        } else if inside {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            if let (Some(v), Some(name)) = (cells.get(1), cells.get(2)) {
                if let Ok(v) = v.parse::<u32>() {
                    rows.push((v, name.to_string()));
                }
            }
        }
    }
    let want: Vec<(u32, String)> = values.iter().map(|(v, n)| (*v, n.to_string())).collect();
    assert_eq!(rows, want, "the `{heading}` table");
    for (i, (v, _)) in values.iter().enumerate() {
        assert_eq!(*v, i as u32, "{heading}: wire values run from 0");
    }
}

#[test]
fn qos_version_and_enumerations_are_those_the_document_states() {
    let d = doc();
    assert!(d.contains(&format!("iceoryx2 **{ICEORYX2_VERSION}**")));
    assert!(d.contains(&format!("must be {LAYOUT_VERSION} (`LAYOUT_VERSION`)")));
    for (svc, ty, q) in [
        ("target", "Target", TARGET_QOS),
        ("halt", "Target", HALT_QOS),
        ("command", "JointCommand", COMMAND_QOS),
        ("status", "Status", STATUS_QOS),
        ("model", "ModelInfo", MODEL_QOS),
        ("joint_state", "JointState", JOINT_STATE_QOS),
    ] {
        let row = format!(
            "| `I/{svc}` | `rtik::{ty}` | {} | {} | {} | {} | {} | yes |",
            q.max_publishers, q.max_subscribers, q.max_nodes, q.subscriber_buffer, q.history
        );
        assert!(d.contains(&row), "missing or different: {row}");
    }
    enumeration(
        &d,
        "Controller state",
        &ControllerState::ALL.map(|e| (e as u32, e.name())),
    );
    enumeration(
        &d,
        "Reject reason",
        &RejectReason::ALL.map(|e| (e as u32, e.name())),
    );
    enumeration(&d, "Command kind", &Kind::ALL.map(|e| (e as u32, e.name())));
    enumeration(&d, "Task", &Task::ALL.map(|e| (e as u32, e.name())));
    enumeration(&d, "Frame", &Frame::ALL.map(|e| (e as u32, e.name())));
    enumeration(&d, "Mode", &Mode::ALL.map(|e| (e as u32, e.name())));
    enumeration(&d, "Slowing", &Slowing::ALL.map(|e| (e as u32, e.name())));
    enumeration(
        &d,
        "Closest kind",
        &ClosestKind::ALL.map(|e| (e as u32, e.name())),
    );
    enumeration(&d, "Feedback", &Feedback::ALL.map(|e| (e as u32, e.name())));
    enumeration(&d, "Clock", &Clock::ALL.map(|e| (e as u32, e.name())));
    enumeration(
        &d,
        "Fault reason",
        &FaultReason::ALL.map(|e| (e as u32, e.name())),
    );
    assert!(FaultReason::try_from(FaultReason::ALL.len() as u32).is_err());
    let q = JOINT_STATE_READY_QOS;
    let row = format!(
        "| `I/joint_state_ready` | {} | {} | {} | 0 (any) |",
        q.max_notifiers, q.max_listeners, q.max_nodes
    );
    assert!(d.contains(&row), "missing or different: {row}");
    assert_eq!(joint_state_ready_service_name("I"), "I/joint_state_ready");
    assert_eq!(halt_service_name("I"), "I/halt");
    fn same_name<T: ZeroCopySend + WireBytes>() {
        // SAFETY: type_name only reads a static string.
        assert_eq!(T::TYPE_NAME, unsafe { <T as ZeroCopySend>::type_name() });
    }
    same_name::<Target>();
    same_name::<JointCommand>();
    same_name::<Status>();
    same_name::<ModelInfo>();
    same_name::<JointState>();
    assert_eq!(
        Kind::try_from(Kind::ALL.len() as u32).unwrap_err().field,
        "kind"
    );
    assert!(Frame::try_from(2).is_err() && Mode::try_from(5).is_err());
    assert!(Slowing::try_from(Slowing::ALL.len() as u32).is_err());
    assert!(
        d.contains(&format!("must be {LAYOUT_VERSION} (`LAYOUT_VERSION`)")),
        "the Target table states the layout version"
    );
    assert!(
        d.contains(&format!("| {LAYOUT_VERSION} | ")),
        "the layout history lists version {LAYOUT_VERSION}"
    );
    let n = ControllerState::ALL.len() as u32;
    assert!(ControllerState::try_from(n).is_err());
    for (v, r) in RejectReason::ALL.iter().enumerate() {
        assert_eq!(RejectReason::try_from(v as u32), Ok(*r));
    }
    let n = RejectReason::ALL.len() as u32;
    assert!(RejectReason::try_from(n).is_err());
    assert!(Task::try_from(2).is_err());
    for (name, value) in [
        ("MIN_SPEED", MIN_SPEED),
        ("UNIT_QUATERNION_TOLERANCE", UNIT_QUATERNION_TOLERANCE),
        ("MAX_COORDINATE", MAX_COORDINATE),
        ("DEFAULT_TIMEOUT_NS", DEFAULT_TIMEOUT_NS as f64),
        ("MAX_TIMEOUT_NS", MAX_TIMEOUT_NS as f64),
    ] {
        let row = d
            .lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("no row for {name}"));
        let documented: f64 = row.split('|').nth(2).unwrap().trim().parse().unwrap();
        assert_eq!(documented, value, "{name}");
    }
    assert_eq!(target_service_name("rtik"), "rtik/target");
    assert_eq!(command_service_name("rtik"), "rtik/command");
    assert_eq!(status_service_name("rtik"), "rtik/status");
    assert_eq!(model_service_name("rtik"), "rtik/model");
    assert_eq!(joint_state_service_name("rtik"), "rtik/joint_state");
    assert_eq!(
        (STATE_POSITION, STATE_VELOCITY, STATE_EFFORT),
        (1, 2, 4),
        "the valid bits as documented"
    );
    assert!(d.contains("1 = position, 2 = velocity, 4 = effort"));
    assert!(d.contains("| 0 | revolute |") && d.contains("| 1 | prismatic |"));
    assert_eq!(JointKindWire::try_from(0), Ok(JointKindWire::Revolute));
    assert!(JointKindWire::try_from(2).is_err());
}

#[test]
fn instance_names_are_checked() {
    assert!(check_instance("rtik").is_ok());
    assert!(check_instance("t-1_a.b").is_ok());
    for bad in ["", "a/b", "a b", &"x".repeat(65)] {
        assert!(check_instance(bad).is_err(), "{bad:?}");
    }
}

#[test]
fn model_names_round_trip_and_truncate_at_a_character_boundary() {
    let mut s = Status::default();
    s.set_model("seed-arm");
    assert_eq!(s.model(), "seed-arm");
    s.set_model(&"é".repeat(40));
    assert_eq!(s.model(), "é".repeat(16));
}

#[test]
fn target_check_applies_the_documented_rules_in_order() {
    let good = Target::position(1, 0, [1.0, 2.0, 3.0]);
    assert_eq!(good.check(), Ok(Kind::Goal));
    let pose = Target::pose(1, 0, [1.0, 2.0, 3.0], [0.0, 1.0, 0.0, 0.0]);
    assert_eq!(pose.check(), Ok(Kind::Goal));
    let with = |f: &dyn Fn(&mut Target)| {
        let mut t = pose;
        f(&mut t);
        t.check()
    };
    use RejectReason as R;
    assert_eq!(with(&|t| t.layout_version = 0), Err(R::LayoutVersion));
    assert_eq!(with(&|t| t.task = 9), Err(R::UnknownTask));
    assert_eq!(with(&|t| t.max_speed = f64::INFINITY), Err(R::NonFinite));
    assert_eq!(with(&|t| t.max_speed = -1.0), Err(R::BadSpeed));
    assert_eq!(with(&|t| t.max_speed = MIN_SPEED / 2.0), Err(R::BadSpeed));
    assert_eq!(with(&|t| t.max_speed = MIN_SPEED), Ok(Kind::Goal));
    assert_eq!(with(&|t| t.max_speed = MAX_COORDINATE), Ok(Kind::Goal));
    assert_eq!(
        with(&|t| t.max_speed = 2.0 * MAX_COORDINATE),
        Err(R::BadSpeed),
        "max_speed has the coordinates' bound, per second"
    );
    assert_eq!(with(&|t| t.position[1] = f64::NAN), Err(R::NonFinite));
    assert_eq!(with(&|t| t.orientation[0] = f64::NAN), Err(R::NonFinite));
    assert_eq!(
        with(&|t| t.orientation = [1.0, 0.0, 0.0, 3.0 * UNIT_QUATERNION_TOLERANCE]),
        Ok(Kind::Goal),
        "inside the tolerance: |q| - 1 is about 4.5e-12"
    );
    assert_eq!(
        with(&|t| t.orientation = [1.1, 0.0, 0.0, 0.0]),
        Err(R::NonUnitQuaternion)
    );
    assert_eq!(
        with(&|t| t.position[2] = -2.0 * MAX_COORDINATE),
        Err(R::OutOfRange)
    );
    // A position target ignores its orientation.
    let mut p = good;
    p.orientation = [f64::NAN; 4];
    assert_eq!(p.check(), Ok(Kind::Goal));
    // The command kinds' own fields.
    assert_eq!(with(&|t| t.kind = 8), Err(R::UnknownKind));
    assert_eq!(with(&|t| t.sequence = 0), Err(R::NoSequence));
    assert_eq!(
        with(&|t| {
            t.sequence = 0;
            t.layout_version = 1
        }),
        Err(R::LayoutVersion),
        "the layout version first"
    );
    assert_eq!(with(&|t| t.kind = 7), Ok(Kind::Reset));
    let joints = Target::joints(2, 0, &[0.1, 0.2, 0.3]);
    assert_eq!(joints.check(), Ok(Kind::Joints));
    assert_eq!(joints.joint_values(), &[0.1, 0.2, 0.3]);
    let mut j = joints;
    j.joint_count = 0;
    assert_eq!(j.check(), Err(R::JointCount));
    j.joint_count = 17;
    assert_eq!(j.check(), Err(R::JointCount));
    j = joints;
    j.joints[2] = f64::NAN;
    assert_eq!(j.check(), Err(R::NonFinite));
    j.joints[2] = 0.0;
    j.joints[3] = f64::NAN; // beyond joint_count: ignored
    assert_eq!(j.check(), Ok(Kind::Joints));
    let twist = Target::twist(
        3,
        0,
        Task::Pose,
        Frame::Tool,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.5],
        0,
    );
    assert_eq!(twist.check(), Ok(Kind::Twist));
    assert_eq!(twist.timeout(), DEFAULT_TIMEOUT_NS);
    let mut tw = twist;
    tw.frame = 2;
    assert_eq!(tw.check(), Err(R::UnknownFrame));
    tw = twist;
    tw.task = 5;
    assert_eq!(tw.check(), Err(R::UnknownTask));
    tw = twist;
    tw.twist[4] = f64::NAN;
    assert_eq!(tw.check(), Err(R::NonFinite));
    tw.twist[4] = 2.0 * MAX_COORDINATE;
    assert_eq!(tw.check(), Err(R::OutOfRange));
    // A position twist's angular part is unused, so ignored whatever it
    // holds, as every field a kind does not use.
    tw = twist;
    tw.task = Task::Position as u32;
    tw.twist[3..].fill(f64::NAN);
    assert_eq!(tw.check(), Ok(Kind::Twist));
    tw.twist[2] = f64::NAN;
    assert_eq!(tw.check(), Err(R::NonFinite));
    tw = twist;
    tw.timeout_ns = MAX_TIMEOUT_NS + 1;
    assert_eq!(tw.check(), Err(R::BadTimeout));
    tw.timeout_ns = MAX_TIMEOUT_NS;
    assert_eq!(tw.check(), Ok(Kind::Twist));
    let jog = Target::jog(4, 0, &[0.5; 7], 50_000_000);
    assert_eq!(jog.check(), Ok(Kind::Jog));
    let mut jg = jog;
    jg.timeout_ns = u64::MAX;
    assert_eq!(jg.check(), Err(R::BadTimeout));
    jg.joint_count = 0;
    assert_eq!(
        jg.check(),
        Err(R::JointCount),
        "the joint count is checked first"
    );
    for f in [0.0, 0.5, 1.0] {
        assert_eq!(Target::speed_override(5, 0, f).check(), Ok(Kind::Override));
    }
    for f in [-0.1, 1.01] {
        assert_eq!(Target::speed_override(5, 0, f).check(), Err(R::BadOverride));
    }
    assert_eq!(
        Target::speed_override(5, 0, f64::NAN).check(),
        Err(R::NonFinite)
    );
    for k in [Kind::Halt, Kind::Resume] {
        let mut t = Target::of_kind(k, 6, 0);
        t.position = [f64::NAN; 3]; // unused by the kind
        assert_eq!(t.check(), Ok(k));
    }
    // The first rule broken is the reason.
    assert_eq!(
        with(&|t| {
            t.layout_version = 0;
            t.task = 9
        }),
        Err(R::LayoutVersion)
    );
}

#[test]
fn unknown_enum_values_are_errors_that_name_the_field() {
    let c = JointCommand {
        state: 77,
        ..JointCommand::default()
    };
    let e = c.state().unwrap_err();
    assert_eq!((e.field, e.value), ("state", 77));
    assert!(e.to_string().contains("unknown `state` value 77"), "{e}");
    let s = Status {
        last_reject_reason: 99,
        ..Status::default()
    };
    assert_eq!(
        s.last_reject_reason().unwrap_err().field,
        "last_reject_reason"
    );
    assert_eq!(s.state(), Ok(ControllerState::Holding));
}

/// Every prose mention of a layout version outside the protocol's history
/// table names the current one (or says "since", for history), so a bump
/// cannot leave a doc, the C header or the Python package behind.
#[test]
fn no_doc_names_a_stale_layout_version() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        // The record of what was measured when, with the versions of then.
        .filter(|p| !p.ends_with("measurements.md"))
        .collect();
    for f in [
        "README.md",
        "python/README.md",
        "python/pyproject.toml",
        "include/rtik.h",
        "python/rtik/wire.py",
        "python/rtik/__init__.py",
        "python/rtik/client.py",
        "sim/rtik_wire.py",
        "sim/rtik_sim.py",
    ] {
        files.push(root.join(f));
    }
    let mut stale = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            // The history table of protocol.md: one row per version.
            if line.starts_with("| ")
                && line[2..]
                    .split(' ')
                    .next()
                    .is_some_and(|c| c.parse::<u32>().is_ok())
            {
                continue;
            }
            let words: Vec<&str> = line.split_whitespace().collect();
            for (i, w) in words.iter().enumerate() {
                if !w.eq_ignore_ascii_case("layout") {
                    continue;
                }
                let next = words.get(i + 1).copied().unwrap_or("");
                let after_version = if next == "version" {
                    words.get(i + 2).copied().unwrap_or("")
                } else {
                    next
                };
                let digits: String = after_version
                    .chars()
                    .take_while(|c| c.is_ascii_digit())
                    .collect();
                let since = i > 0
                    && words[i - 1]
                        .trim_matches(|c: char| !c.is_alphanumeric())
                        .eq_ignore_ascii_case("since");
                if let Ok(v) = digits.parse::<u32>() {
                    if v != LAYOUT_VERSION && !since {
                        stale.push(format!("{}:{}: {}", f.display(), n + 1, line.trim()));
                    }
                }
            }
        }
    }
    assert!(
        stale.is_empty(),
        "layout versions other than {LAYOUT_VERSION}:\n{}",
        stale.join("\n")
    );
}

#[test]
fn the_model_hash_covers_every_byte_but_the_version_and_itself() {
    // FNV-1a over the byte ranges the document names, read from the payload
    // as it lies in memory.
    let info = model_of_every_field();
    let bytes = info.as_bytes().to_vec();
    let fnv = |ranges: &[std::ops::Range<usize>]| {
        let mut h: u64 = 0xcbf29ce484222325;
        for r in ranges {
            for &b in &bytes[r.clone()] {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x100000001b3);
            }
        }
        h
    };
    let hash_at = offset_of!(ModelInfo, hash);
    assert_eq!(offset_of!(ModelInfo, joint_count), 4);
    let doc = doc();
    assert!(doc.contains("bytes 4 to 40") && doc.contains("48 to the end"));
    assert_eq!(
        fnv(&[4..hash_at, hash_at + 8..size_of::<ModelInfo>()]),
        info.compute_hash()
    );
    // Every byte in those ranges counts: a change anywhere changes the hash.
    let mut other = info;
    other.reserved = 1;
    assert_ne!(other.compute_hash(), info.compute_hash());
}

/// A model payload with every field set to something not 0, built from the
/// wire type alone.
fn model_of_every_field() -> ModelInfo {
    let mut m = ModelInfo {
        layout_version: LAYOUT_VERSION,
        joint_count: 3,
        ..ModelInfo::default()
    };
    m.name[..4].copy_from_slice(b"test");
    m.reach = 2.5;
    for (i, x) in m.base.iter_mut().chain(m.tool.iter_mut()).enumerate() {
        *x = i as f64 * 0.25;
    }
    for i in 0..3 {
        m.joint_names[i][0] = b'a' + i as u8;
        m.kinds[i] = (i % 2) as u32;
        m.origins[i][11] = 1.0 + i as f64;
        m.axes[i][2] = 1.0;
        m.lower[i] = -1.0;
        m.upper[i] = 1.0;
        m.max_velocity[i] = 2.0;
        m.command_max_jerk[i] = 30.0;
    }
    m.jerk_limited = 1;
    m.hash = m.compute_hash();
    m
}
