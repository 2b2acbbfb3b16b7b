//! `include/rtik.h` (written by hand) against the Rust definitions: this test
//! writes a C11 program that prints `sizeof`, `_Alignof` and, for every field,
//! `offsetof`, `sizeof` and the element type of every payload struct, every
//! enumerator and every constant of the header; compiles it with `cc` (or `$CC`),
//! runs it and compares each number with `size_of`, `align_of`, `offset_of!`, the
//! enums' `ALL` and the constants of `rtik-shared-types`. A C++17 program (`c++`,
//! or `$CXX`) checks the same layout as C++ sees it and each struct's
//! `IOX2_TYPE_NAME` (what iceoryx2's C++ bindings read) against the Rust type name.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::mem::{align_of, offset_of, size_of};
use std::path::{Path, PathBuf};
use std::process::Command;

use iceoryx2::prelude::ZeroCopySend;
use rtik_shared_types::*;

fn header() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../include/rtik.h")
}

/// The type of a payload field, spelled as docs/protocol.md spells it.
trait WireType {
    fn wire() -> String;
}
macro_rules! scalar {
    ($($t:ty => $n:literal),*) => { $(impl WireType for $t { fn wire() -> String { $n.into() } })* };
}
scalar!(u8 => "u8", u32 => "u32", u64 => "u64", f64 => "f64", Percentiles => "Percentiles");
impl<T: WireType, const N: usize> WireType for [T; N] {
    fn wire() -> String {
        format!("[{}; {N}]", T::wire())
    }
}

fn type_of<T, F: WireType>(_: fn(&T) -> &F) -> (String, usize) {
    (F::wire(), size_of::<F>())
}

/// A field: name, offset, size, type.
type Field = (&'static str, usize, usize, String);

macro_rules! fields {
    ($t:ty: $($f:ident),* $(,)?) => {
        vec![$({
            let (ty, size) = type_of(|x: &$t| &x.$f);
            (stringify!($f), offset_of!($t, $f), size, ty)
        }),*]
    };
}

/// A payload: C name, Rust type name (iceoryx2), size, alignment, fields.
struct Payload {
    c: &'static str,
    type_name: &'static str,
    size: usize,
    align: usize,
    fields: Vec<Field>,
}

fn payload<T: ZeroCopySend>(c: &'static str, fields: Vec<Field>) -> Payload {
    // SAFETY: type_name only reads a static string.
    let type_name = unsafe { <T as ZeroCopySend>::type_name() };
    Payload {
        c,
        type_name,
        size: size_of::<T>(),
        align: align_of::<T>(),
        fields,
    }
}

fn payloads() -> Vec<Payload> {
    vec![
        payload::<Target>(
            "rtik_target",
            fields!(Target: layout_version, task, sequence, send_time_ns, position, orientation,
                max_speed, kind, frame, joint_count, reserved, joints, twist, timeout_ns,
                speed_override, client_id),
        ),
        payload::<JointCommand>(
            "rtik_joint_command",
            fields!(JointCommand: layout_version, state, tick, deadline_ns, publish_ns,
                target_sequence, target_send_ns, joint_count, reserved, q, qdot, position_error,
                orientation_error, sigma_min, tip, qddot, trajectory_time_ns, mode, slowing,
                speed_override, wake_ns, targets_taken, states_taken, target_client_id,
                closest_distance, closest_shape, closest_other, closest_kind, reserved_closest),
        ),
        payload::<Percentiles>(
            "rtik_percentiles",
            fields!(Percentiles: p50_ns, p99_ns, p999_ns, max_ns),
        ),
        payload::<Status>(
            "rtik_status",
            fields!(Status: layout_version, state, pid, joint_count, sequence, time_ns, rate_hz,
                ticks, overruns, targets_received, targets_rejected, targets_superseded,
                last_reject_reason, stale, target_sequence, lateness, lateness_interval, compute,
                compute_interval, loop_allocations, transport_allocations, target_age_ns,
                model_name, system_allocations, pool_high_water_bytes, mode, slowing,
                speed_override, requested_override, halts, stream_timeouts, states_received,
                states_rejected, state_age_ns, state_error, feedback, clock, fault_reason,
                reserved, faults, resets, states_missed, state_sequence, state_delay_ns,
                target_client_id, rejected_client_id, rejected_sequence, stalls, targets_lost,
                halts_recovered, wakeups_ignored, closest_distance, stop_distance,
                collision_stops, scene_version, closest_shape, closest_other, closest_kind,
                collision_shapes, obstacles, reserved_collision),
        ),
        payload::<ModelInfo>(
            "rtik_model_info",
            fields!(ModelInfo: layout_version, joint_count, name, hash, reach, base, tool,
                joint_names, kinds, origins, axes, offsets, lower, upper, max_velocity, ready,
                max_acceleration, max_jerk, command_max_velocity, command_max_acceleration,
                command_max_jerk, jerk_limited, reserved),
        ),
        payload::<JointState>(
            "rtik_joint_state",
            fields!(JointState: layout_version, joint_count, sequence, stamp_ns, valid, reserved,
                position, velocity, effort),
        ),
    ]
}

/// An enumeration: C typedef name, enumerator prefix, (value, name) in wire order.
type Enum = (&'static str, &'static str, Vec<(u32, &'static str)>);

fn enums() -> Vec<Enum> {
    macro_rules! e {
        ($c:literal, $p:literal, $t:ty) => {
            (
                $c,
                $p,
                <$t>::ALL.iter().map(|v| (*v as u32, v.name())).collect(),
            )
        };
    }
    vec![
        e!("rtik_state", "RTIK_STATE_", ControllerState),
        e!("rtik_kind", "RTIK_KIND_", Kind),
        e!("rtik_task", "RTIK_TASK_", Task),
        e!("rtik_frame", "RTIK_FRAME_", Frame),
        e!("rtik_mode", "RTIK_MODE_", Mode),
        e!("rtik_slowing", "RTIK_SLOWING_", Slowing),
        e!("rtik_closest_kind", "RTIK_CLOSEST_", ClosestKind),
        e!("rtik_reject_reason", "RTIK_REJECT_", RejectReason),
        e!("rtik_feedback", "RTIK_FEEDBACK_", Feedback),
        e!("rtik_clock", "RTIK_CLOCK_", Clock),
        e!("rtik_fault_reason", "RTIK_FAULT_", FaultReason),
        (
            "rtik_joint_kind",
            "RTIK_JOINT_KIND_",
            vec![
                (JointKindWire::Revolute as u32, "revolute"),
                (JointKindWire::Prismatic as u32, "prismatic"),
            ],
        ),
    ]
}

/// The header's numeric constants with the Rust value each must have.
fn numbers() -> Vec<(String, f64)> {
    let mut v: Vec<(String, f64)> = vec![
        ("RTIK_LAYOUT_VERSION".into(), LAYOUT_VERSION as f64),
        ("RTIK_MAX_JOINTS".into(), MAX_JOINTS as f64),
        ("RTIK_MODEL_NAME_LEN".into(), MODEL_NAME_LEN as f64),
        ("RTIK_JOINT_NAME_LEN".into(), JOINT_NAME_LEN as f64),
        ("RTIK_MIN_SPEED".into(), MIN_SPEED),
        (
            "RTIK_UNIT_QUATERNION_TOLERANCE".into(),
            UNIT_QUATERNION_TOLERANCE,
        ),
        ("RTIK_MAX_COORDINATE".into(), MAX_COORDINATE),
        ("RTIK_DEFAULT_TIMEOUT_NS".into(), DEFAULT_TIMEOUT_NS as f64),
        ("RTIK_MAX_TIMEOUT_NS".into(), MAX_TIMEOUT_NS as f64),
        ("RTIK_VALID_POSITION".into(), STATE_POSITION as f64),
        ("RTIK_VALID_VELOCITY".into(), STATE_VELOCITY as f64),
        ("RTIK_VALID_EFFORT".into(), STATE_EFFORT as f64),
        ("RTIK_SAFE_OVERFLOW".into(), 1.0),
        ("RTIK_MAX_OBSERVERS".into(), MAX_OBSERVERS as f64),
        ("RTIK_MAX_NODES".into(), MAX_NODES as f64),
    ];
    for (svc, q) in [
        ("TARGET", TARGET_QOS),
        ("HALT", HALT_QOS),
        ("COMMAND", COMMAND_QOS),
        ("STATUS", STATUS_QOS),
        ("MODEL", MODEL_QOS),
        ("JOINT_STATE", JOINT_STATE_QOS),
    ] {
        for (k, n) in [
            ("MAX_PUBLISHERS", q.max_publishers),
            ("MAX_SUBSCRIBERS", q.max_subscribers),
            ("MAX_NODES", q.max_nodes),
            ("SUBSCRIBER_BUFFER", q.subscriber_buffer),
            ("HISTORY", q.history),
        ] {
            v.push((format!("RTIK_{svc}_{k}"), n as f64));
        }
    }
    let e = JOINT_STATE_READY_QOS;
    v.push((
        "RTIK_JOINT_STATE_READY_MAX_NOTIFIERS".into(),
        e.max_notifiers as f64,
    ));
    v.push((
        "RTIK_JOINT_STATE_READY_MAX_LISTENERS".into(),
        e.max_listeners as f64,
    ));
    v.push((
        "RTIK_JOINT_STATE_READY_MAX_NODES".into(),
        e.max_nodes as f64,
    ));
    v
}

/// The header's string constants with the Rust value each must have.
fn strings() -> Vec<(String, String)> {
    let mut v = vec![
        (
            "RTIK_ICEORYX2_VERSION".to_string(),
            ICEORYX2_VERSION.to_string(),
        ),
        ("RTIK_DEFAULT_INSTANCE".into(), DEFAULT_INSTANCE.into()),
        ("RTIK_USER_HEADER_TYPE_NAME".into(), "()".into()),
        (
            "RTIK_SERVICE_TARGET".into(),
            suffix(&target_service_name("I")),
        ),
        ("RTIK_SERVICE_HALT".into(), suffix(&halt_service_name("I"))),
        (
            "RTIK_SERVICE_COMMAND".into(),
            suffix(&command_service_name("I")),
        ),
        (
            "RTIK_SERVICE_STATUS".into(),
            suffix(&status_service_name("I")),
        ),
        (
            "RTIK_SERVICE_MODEL".into(),
            suffix(&model_service_name("I")),
        ),
        (
            "RTIK_SERVICE_JOINT_STATE".into(),
            suffix(&joint_state_service_name("I")),
        ),
        (
            "RTIK_EVENT_JOINT_STATE_READY".into(),
            suffix(&joint_state_ready_service_name("I")),
        ),
    ];
    for p in payloads() {
        let macro_name = format!("{}_TYPE_NAME", p.c.to_uppercase());
        v.push((macro_name, p.type_name.to_string()));
    }
    v
}

fn suffix(service: &str) -> String {
    service.strip_prefix("I/").expect("`I/<name>`").to_string()
}

/// The C expression of a field's innermost element: `x.f[0][0]` for `[[T; N]; M]`.
fn element(field: &str, ty: &str) -> String {
    format!("x.{field}{}", "[0]".repeat(ty.matches('[').count()))
}

fn c_program() -> String {
    let mut c = String::from(
        "#include \"rtik.h\"\n#include <stddef.h>\n#include <stdio.h>\n\n\
         #define KIND(e) _Generic((e), uint8_t: \"u8\", uint32_t: \"u32\", uint64_t: \"u64\", \
         double: \"f64\", rtik_percentiles: \"Percentiles\", default: \"other\")\n\n\
         int main(void) {\n",
    );
    for p in payloads() {
        let _ = writeln!(
            c,
            "    {{ {t} x = {{0}}; (void)x;\n      printf(\"struct {t} %zu %zu\\n\", sizeof({t}), _Alignof({t}));",
            t = p.c
        );
        for (f, _, _, ty) in &p.fields {
            let _ = writeln!(
                c,
                "      printf(\"field {t}.{f} %zu %zu %s\\n\", offsetof({t}, {f}), sizeof(x.{f}), KIND({e}));",
                t = p.c,
                e = element(f, ty)
            );
        }
        c.push_str("    }\n");
    }
    for (_, prefix, values) in enums() {
        for (_, name) in values {
            let k = format!("{prefix}{}", name.to_uppercase());
            let _ = writeln!(c, "    printf(\"enum {k} %d\\n\", (int){k});");
        }
    }
    for (k, _) in numbers() {
        let _ = writeln!(c, "    printf(\"number {k} %.17g\\n\", (double)({k}));");
    }
    for (k, _) in strings() {
        let _ = writeln!(c, "    printf(\"string {k} %s\\n\", {k});");
    }
    c.push_str("    return 0;\n}\n");
    c
}

fn cxx_program() -> String {
    let mut c = String::from(
        "#include \"rtik.h\"\n#include <cstddef>\n#include <cstdio>\n\nint main() {\n",
    );
    for p in payloads() {
        let _ = writeln!(
            c,
            "    static_assert(sizeof({t}) == {s} && alignof({t}) == {a}, \"{t}: size and alignment\");",
            t = p.c,
            s = p.size,
            a = p.align
        );
        for (f, off, size, _) in &p.fields {
            let _ = writeln!(
                c,
                "    static_assert(offsetof({t}, {f}) == {off} && sizeof((({t}*)nullptr)->{f}) == {size}, \"{t}.{f}: offset and size\");",
                t = p.c
            );
        }
        let _ = writeln!(
            c,
            "    std::printf(\"type {t} %s\\n\", {t}::IOX2_TYPE_NAME);",
            t = p.c
        );
    }
    c.push_str("    return 0;\n}\n");
    c
}

/// Compiles `source` with `compiler` (flags after it) and runs it: its output.
fn build_and_run(compiler: &str, flags: &[&str], source: &str, file: &str) -> String {
    let dir = std::env::temp_dir().join(format!("rtik-c-header-{}-{file}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join(file);
    let exe = dir.join(format!("{file}.out"));
    std::fs::write(&src, source).unwrap();
    let include = header().parent().unwrap().to_path_buf();
    let out = Command::new(compiler)
        .args(flags)
        .arg("-I")
        .arg(&include)
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "cannot run the compiler `{compiler}` ({e}): install gcc and g++ (Debian: apt-get install gcc g++), or set CC and CXX to a C11 and a C++17 compiler"
            )
        });
    assert!(
        out.status.success(),
        "`{compiler}` cannot compile {} against include/rtik.h:\n{}",
        src.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe)
        .output()
        .expect("run the compiled program");
    assert!(run.status.success(), "{} failed", exe.display());
    let _ = std::fs::remove_dir_all(&dir);
    String::from_utf8(run.stdout).unwrap()
}

/// `kind key rest...` lines into a map.
fn parse(out: &str) -> BTreeMap<(String, String), String> {
    out.lines()
        .map(|l| {
            let mut it = l.splitn(3, ' ');
            let kind = it.next().unwrap().to_string();
            let key = it.next().unwrap().to_string();
            ((kind, key), it.next().unwrap_or("").to_string())
        })
        .collect()
}

fn innermost(ty: &str) -> &str {
    let t = ty.trim_start_matches('[');
    t.split(';').next().unwrap()
}

#[test]
fn the_c_header_matches_the_rust_payloads_enums_and_constants() {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = build_and_run(
        &cc,
        &["-std=c11", "-Wall", "-Wextra", "-pedantic", "-Werror"],
        &c_program(),
        "rtik_h_check.c",
    );
    let got = parse(&out);
    let get = |kind: &str, key: &str| -> &str {
        got.get(&(kind.to_string(), key.to_string()))
            .unwrap_or_else(|| panic!("the C program printed no {kind} {key}"))
    };
    for p in payloads() {
        assert_eq!(
            get("struct", p.c),
            format!("{} {}", p.size, p.align),
            "{}: size and alignment in C against {}",
            p.c,
            p.type_name
        );
        let mut end = 0;
        for (f, off, size, ty) in &p.fields {
            assert_eq!(
                get("field", &format!("{}.{f}", p.c)),
                format!("{off} {size} {}", innermost(ty)),
                "{}.{f}: offset, size and element type in C against Rust ({ty})",
                p.c
            );
            assert_eq!(*off, end, "{}: padding before {f}", p.c);
            end = off + size;
        }
        assert_eq!(end, p.size, "{}: the fields fill the struct", p.c);
    }
    let text = std::fs::read_to_string(header()).unwrap();
    for (c_name, prefix, values) in enums() {
        for (v, name) in &values {
            let k = format!("{prefix}{}", name.to_uppercase());
            assert_eq!(get("enum", &k), v.to_string(), "{k}");
        }
        // the header's enum has these enumerators and no others
        let block = text
            .split(&format!("typedef enum {c_name} {{"))
            .nth(1)
            .and_then(|b| b.split(&format!("}} {c_name};")).next())
            .unwrap_or_else(|| panic!("no `typedef enum {c_name}` in include/rtik.h"));
        let listed = block.lines().filter(|l| l.contains(" = ")).count();
        assert_eq!(listed, values.len(), "{c_name}: enumerators in the header");
    }
    for (k, v) in numbers() {
        let c: f64 = get("number", &k).parse().unwrap();
        assert_eq!(c, v, "{k}");
    }
    for (k, v) in strings() {
        assert_eq!(get("string", &k), v, "{k}");
    }
}

#[test]
fn the_cxx_view_of_the_header_has_the_same_layout_and_the_iceoryx2_type_names() {
    let cxx = std::env::var("CXX").unwrap_or_else(|_| "c++".into());
    let out = build_and_run(
        &cxx,
        &["-std=c++17", "-Wall", "-Wextra", "-pedantic", "-Werror"],
        &cxx_program(),
        "rtik_h_check.cpp",
    );
    let got = parse(&out);
    for p in payloads() {
        assert_eq!(
            got.get(&("type".into(), p.c.into())).map(String::as_str),
            Some(p.type_name),
            "{}::IOX2_TYPE_NAME against the Rust type name",
            p.c
        );
    }
}
