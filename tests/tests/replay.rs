//! Record and replay, real processes: `rtik-client record` writes an MCAP
//! file while `rtik-client soak` drives a controller through every command
//! kind (goals, a NaN, twists and their timeouts, jogs beyond the limits,
//! a halt and resume, overrides); then the recording's targets go through a
//! fresh control core, offline, tick by tick with the recorded tick times,
//! and every recorded command comes out again bit for bit.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use rtik_control::{ControlCore, Nanos, Tick};
use rtik_controller::config::{RunConfig, StartPosture};
use rtik_kinematics::Model;
use rtik_shared_types::{ControllerState, WireBytes};
use rtik_tests::{instance, Controller, Proc, PATIENCE};

fn recording_path(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("rtik-{tag}-{}.mcap", std::process::id()))
}

#[test]
fn a_recording_replayed_through_the_core_gives_every_command_again_bit_for_bit() {
    let _turn = rtik_tests::serial();
    let name = instance("rp-bits");
    let file = recording_path("bits");
    let mut rec = Proc::start(
        "rtik-client",
        &[
            "record",
            "--instance",
            &name,
            "--file",
            file.to_str().unwrap(),
        ],
    );
    let t0 = Instant::now();
    while !rec.stdout().contains("recording instance") {
        assert!(rec.is_running(), "the recorder exited: {}", rec.stderr());
        assert!(t0.elapsed() < PATIENCE, "the recorder did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "600"],
    );
    let soak = Proc::start(
        "rtik-client",
        &[
            "soak",
            "--instance",
            &name,
            "--duration",
            "11",
            "--max-overrun-fraction",
            "1",
            "--out",
            std::env::temp_dir()
                .join(format!("rtik-rp-soak-{}", std::process::id()))
                .to_str()
                .unwrap(),
        ],
    )
    .finish_within(Duration::from_secs(30));
    assert!(
        matches!(soak.code, Some(0) | Some(3)),
        "{}\n{}",
        soak.stdout,
        soak.stderr
    );
    c.signal(libc::SIGTERM);
    assert_eq!(c.wait(), Some(0));
    std::thread::sleep(Duration::from_millis(200));
    rec.signal(libc::SIGINT);
    let done = rec.finish();
    assert_eq!(done.code, Some(0), "{}\n{}", done.stdout, done.stderr);
    assert!(
        done.stdout.contains("commands missing by tick number: 0"),
        "{}",
        done.stdout
    );

    let r = rtik_lab::recording::read(&file).expect("the recording reads back");
    // The controller's model, as announced, is the built-in seed arm.
    let model = Model::seed_arm();
    let (_, announced) = r.models.first().expect("the model recorded");
    assert_eq!(
        (announced.name(), announced.joint_count),
        ("seed-arm", 8),
        "the built-in seed arm"
    );
    // The core, as the controller built it (the same run configuration).
    let cfg = RunConfig {
        start: StartPosture::Ready,
        ..RunConfig::default()
    };
    let start = cfg.start_posture(&model).unwrap();
    let mut core = ControlCore::new(model, cfg.core_config(), start);
    let commands = &r.commands;
    assert_eq!(
        commands.first().map(|(_, c)| c.tick),
        Some(0),
        "from tick 0"
    );
    assert_eq!(
        commands.last().map(|(_, c)| c.state),
        Some(ControllerState::Stopped as u32),
        "to the last tick"
    );
    let mut targets = r.targets.iter().map(|(_, t)| *t);
    let mut taken = 0;
    let mut rejected = 0;
    for (_, want) in commands {
        while taken < want.targets_taken {
            let t = targets
                .next()
                .expect("a recorded target for every one taken");
            if core.offer(&t, Nanos::from_nanos(want.wake_ns)).is_err() {
                rejected += 1;
            }
            taken += 1;
        }
        assert_eq!(want.states_taken, 0, "no joint states in this run");
        core.tick(&Tick {
            tick: want.tick,
            deadline: Nanos::from_nanos(want.deadline_ns),
            wake: Nanos::from_nanos(want.wake_ns),
            stop: want.state == ControllerState::Stopped as u32,
        });
        let got = *core.stamp_publish(Nanos::from_nanos(want.publish_ns));
        assert!(
            got.as_bytes() == want.as_bytes(),
            "tick {}: the replayed command differs from the recorded one:\n{got:?}\n{want:?}",
            want.tick
        );
    }
    assert!(commands.len() > 5_000, "{} commands", commands.len());
    assert!(
        rejected >= 1,
        "the soak's NaN targets were replayed and rejected"
    );
    println!(
        "{} commands, {} targets ({} rejected) replayed bit for bit",
        commands.len(),
        taken,
        rejected
    );
    let _ = std::fs::remove_file(&file);
}

#[test]
fn a_bad_recording_is_refused_with_what_to_do() {
    let file = recording_path("bad");
    std::fs::write(&file, b"not an mcap file").unwrap();
    let name = instance("rp-bad");
    let _c = Controller::start(&name, &["--cpu", "1", "--duration", "300"]);
    let o = rtik_tests::run(
        "rtik-client",
        &[
            "replay",
            "--instance",
            &name,
            "--file",
            file.to_str().unwrap(),
            "--out",
            std::env::temp_dir()
                .join(format!("rtik-rp-bad-{}", std::process::id()))
                .to_str()
                .unwrap(),
        ],
    );
    // Could not run: exit 2, never a verdict on the software.
    assert_eq!(o.code, Some(2), "{}\n{}", o.stdout, o.stderr);
    let all = format!("{}{}", o.stdout, o.stderr);
    assert!(all.contains("not a readable MCAP recording"), "{all}");
    let _ = std::fs::remove_file(&file);
}

/// Starts `rtik-client record` into `file` and waits until it records.
fn recorder(name: &str, file: &std::path::Path) -> Proc {
    let mut rec = Proc::start(
        "rtik-client",
        &[
            "record",
            "--instance",
            name,
            "--file",
            file.to_str().unwrap(),
        ],
    );
    let t0 = Instant::now();
    while !rec.stdout().contains("recording instance") {
        assert!(rec.is_running(), "the recorder exited: {}", rec.stderr());
        assert!(t0.elapsed() < PATIENCE, "the recorder did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    rec
}

/// `rtik-client track` on `name` for `seconds` (traffic to record).
fn track(name: &str, seconds: &str) {
    let out = std::env::temp_dir().join(format!("rtik-rp-track-{name}"));
    let o = rtik_tests::run(
        "rtik-client",
        &[
            "track",
            "--instance",
            name,
            "--duration",
            seconds,
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_ne!(o.code, Some(2), "{}", o.stderr);
}

/// `rtik-client replay` of `file` to `name`: exit code and all it printed.
fn replay(name: &str, file: &std::path::Path, tag: &str) -> (Option<i32>, String) {
    let out = std::env::temp_dir().join(format!("rtik-rp-{tag}-{}", std::process::id()));
    let o = rtik_tests::run(
        "rtik-client",
        &[
            "replay",
            "--instance",
            name,
            "--file",
            file.to_str().unwrap(),
            "--speed",
            "4",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    (o.code, format!("{}{}", o.stdout, o.stderr))
}

#[test]
fn a_recorder_killed_mid_write_leaves_a_file_read_and_replayed_up_to_its_last_chunk() {
    let _turn = rtik_tests::serial();
    let name = instance("rp-kill");
    let file = recording_path("kill");
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "300"],
    );
    let rec = recorder(&name, &file);
    track(&name, "1.5");
    rec.signal(libc::SIGKILL);
    drop(rec);
    let r = rtik_lab::recording::read(&file).expect("a killed recording reads");
    let why = r.ends_early.as_deref().expect("it says it ends early");
    assert!(why.contains("was the recorder killed"), "{why}");
    assert!(
        r.commands.len() > 1000,
        "{} commands kept",
        r.commands.len()
    );
    assert!(!r.targets.is_empty());
    // And replays, saying so.
    let (code, out) = replay(&name, &file, "kill");
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("ends before its summary"), "{out}");
    let _ = std::fs::remove_file(&file);
}

#[test]
fn replay_refuses_a_tampered_file_another_model_and_impossible_gaps() {
    let _turn = rtik_tests::serial();
    let name = instance("rp-refuse");
    let file = recording_path("refuse");
    {
        let _c = Controller::start(
            &name,
            &["--cpu", "1", "--start", "ready", "--duration", "300"],
        );
        let rec = recorder(&name, &file);
        track(&name, "1");
        rec.signal(libc::SIGINT);
        assert_eq!(rec.finish().code, Some(0));
    }
    let bytes = std::fs::read(&file).unwrap();
    // A byte of a recorded message changed: its chunk's CRC refuses the file.
    let tampered = recording_path("tampered");
    let mut t = bytes.clone();
    let at = t.len() / 3;
    t[at] ^= 0x01;
    std::fs::write(&tampered, &t).unwrap();
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "300"],
    );
    let (code, out) = replay(&name, &tampered, "tampered");
    assert_eq!(code, Some(2), "{out}");
    assert!(out.contains("CRC") && out.contains("altered"), "{out}");
    // Another model: the Panda's controller.
    let panda_name = instance("rp-panda");
    let panda = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/panda.urdf");
    let _p = Controller::start(
        &panda_name,
        &[
            "--cpu",
            "1",
            "--model",
            panda,
            "--tip-link",
            "panda_link8",
            "--duration",
            "300",
        ],
    );
    let (code, out) = replay(&panda_name, &file, "panda");
    assert_eq!(code, Some(2), "{out}");
    assert!(
        out.contains("was recorded with model `seed-arm`") && out.contains("same model"),
        "{out}"
    );
    // A target 10^18 ns after the one before (the hang).
    let r = rtik_lab::recording::read(&file).unwrap();
    assert!(r.targets.len() >= 2);
    let gap = recording_path("gap");
    {
        let mut w = rtik_lab::recording::Recorder::create(&gap, &name).unwrap();
        for (log, m) in &r.models {
            w.model(m, *log).unwrap();
        }
        let (log, t) = r.targets[0];
        w.target(&t, log).unwrap();
        w.target(&r.targets[1].1, log + 1_000_000_000_000_000_000)
            .unwrap();
        w.finish().unwrap();
    }
    let (code, out) = replay(&name, &gap, "gap");
    assert_eq!(code, Some(2), "{out}");
    assert!(out.contains("received 1000000000.000 s apart"), "{out}");
    for f in [&file, &tampered, &gap] {
        let _ = std::fs::remove_file(f);
    }
}
