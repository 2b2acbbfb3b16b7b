//! The machine around the processes: file systems too small, and another
//! user on the host.
//!
//! - A shared-memory file system too small for the services: mapping a file
//!   in a full tmpfs succeeds and the first write kills the process with
//!   SIGBUS, so the controller and a client check the room first and refuse
//!   with how much is needed and how to get it.
//! - A disk that fills under the recorder.
//! - A second Unix user, who must not command the arm.
//!
//! The file-system tests run in a private mount namespace (`unshare -m`;
//! not as root `unshare -rm`, in a user namespace) with a small tmpfs, so nothing of the host's is
//! touched; the user test makes a throwaway user and removes it, which
//! needs root. A test whose precondition the machine refuses is reported
//! by the runner as ignored, with the reason printed (this file has its
//! own harness, libtest-mimic, for that), never passed without its check.

use std::process::Command;

use std::path::PathBuf;

use libtest_mimic::{Arguments, Failed, Trial};
use rtik_shared_types::monotonic_ns;
use rtik_tests::{binary, instance, Client, Controller, Proc};

/// `unshare`'s flags for a private mount namespace: as root `-m`; else
/// `-rm`, in a user namespace mapping this user to root (so the files of
/// the host's iceoryx2 stay this user's own inside).
fn private_mounts() -> &'static str {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } == 0 {
        "-m"
    } else {
        "-rm"
    }
}

/// Why a private mount namespace cannot be had here, if it cannot.
fn namespaces_refused() -> Option<String> {
    let probe = Command::new("unshare")
        .args([private_mounts(), "sh", "-c", "mount -t tmpfs tmpfs /mnt"])
        .output();
    match probe {
        Ok(o) if o.status.success() => None,
        Ok(o) => Some(format!(
            "`unshare {}` with a tmpfs mount is not permitted here ({}); run as root or allow unprivileged user namespaces",
            private_mounts(),
            String::from_utf8_lossy(&o.stderr).trim()
        )),
        Err(e) => Some(format!("`unshare` cannot be run ({e}); it is in util-linux")),
    }
}

/// Why a throwaway user cannot be made here, if it cannot.
fn useradd_refused() -> Option<String> {
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    if uid != 0 {
        return Some(format!(
            "making a throwaway user needs root (running as uid {uid})"
        ));
    }
    match Command::new("useradd").arg("--help").output() {
        Ok(_) => None,
        Err(e) => Some(format!("`useradd` cannot be run ({e})")),
    }
}

fn recording_path(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("rtik-{tag}-{}.mcap", std::process::id()))
}

/// Runs `script` under `sh` in a private mount namespace with a tmpfs of
/// `shm_mib` MiB on /dev/shm: its exit code and output.
fn in_small_shm(shm_mib: u32, script: &str) -> (Option<i32>, String) {
    let setup = format!(
        "mount -t tmpfs -o size={shm_mib}m tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /tmp/iceoryx2 && {script}"
    );
    let o = Command::new("unshare")
        .args([private_mounts(), "sh", "-c", &setup])
        .env("CONTROLLER", binary("rtik-controller"))
        .env("CLIENT", binary("rtik-client"))
        .output()
        .expect("run unshare");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    (o.status.code(), text)
}

/// `Err` with `message` unless `ok`.
fn check(ok: bool, message: impl FnOnce() -> String) -> Result<(), Failed> {
    if ok {
        Ok(())
    } else {
        Err(message().into())
    }
}

fn a_controller_in_a_too_small_dev_shm_refuses_with_what_it_needs_instead_of_dying(
) -> Result<(), Failed> {
    let (code, out) = in_small_shm(16, "\"$CONTROLLER\" run --instance small --duration 2");
    // Not SIGBUS (no exit code, or 128 + 7 through a shell): a refusal.
    check(code == Some(1), || format!("exit {code:?}, want 1:\n{out}"))?;
    for part in [
        "/dev/shm has 16.0 MiB free",
        "a controller maps about 26.0 MiB",
        "--shm-size",
    ] {
        check(out.contains(part), || {
            format!("{part:?} missing from\n{out}")
        })?;
    }
    Ok(())
}

fn a_client_in_a_nearly_full_dev_shm_refuses_with_what_it_needs_instead_of_dying(
) -> Result<(), Failed> {
    // Room for the controller; then a file takes all but 0.5 MiB.
    let script = r#"
log=$(mktemp)
"$CONTROLLER" run --instance nearly --duration 20 > "$log" 2>&1 &
controller=$!
for i in $(seq 100); do grep -q serving "$log" && break; sleep 0.1; done
grep -q serving "$log" || { echo "the controller did not start:"; cat "$log"; exit 9; }
free=$(df -B1 --output=avail /dev/shm | tail -1)
fallocate -l $((free - 512 * 1024)) /dev/shm/filler
"$CLIENT" monitor --instance nearly --duration 1
echo "client exit $?"
kill $controller; wait $controller; rm -f "$log"
exit 0
"#;
    let (code, out) = in_small_shm(40, script);
    check(code == Some(0), || format!("exit {code:?}, want 0:\n{out}"))?;
    for part in ["client exit 2", "MiB free, and a client maps about 1.0 MiB"] {
        check(out.contains(part), || {
            format!("{part:?} missing from\n{out}")
        })?;
    }
    Ok(())
}

/// `id <flag> <user>` as a number (the user's uid with -u, gid with -g).
fn id_of(user: &str, flag: &str) -> u32 {
    let out = Command::new("id").args([flag, user]).output().unwrap();
    String::from_utf8(out.stdout)
        .unwrap()
        .trim()
        .parse()
        .unwrap()
}

fn another_unix_user_cannot_command_the_arm() {
    let _turn = rtik_tests::serial();
    // A throwaway user of this test alone, removed when it ends (however it
    // ends), never left on the host.
    let user = format!("rtik-t{}", std::process::id());
    let made = Command::new("useradd")
        .args(["--no-create-home", "--shell", "/usr/sbin/nologin", &user])
        .status();
    assert!(
        made.as_ref().is_ok_and(|s| s.success()),
        "useradd {user}: {made:?}"
    );
    struct Throwaway(String);
    impl Drop for Throwaway {
        fn drop(&mut self) {
            let _ = Command::new("userdel").arg(&self.0).status();
        }
    }
    let _user = Throwaway(user.clone());
    let (uid, gid) = (id_of(&user, "-u"), id_of(&user, "-g"));
    let name = instance("r-uid");
    let _c = Controller::start(&name, &["--cpu", "1", "--duration", "600"]);
    let client = Client::new(&name);
    client.command_until("at all", |_| true);
    // A copy of the client the other user may execute.
    let dir = std::env::temp_dir().join(format!("rtik-uid-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("rtik-client");
    std::fs::copy(binary("rtik-client"), &exe).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = Proc::start_with(
        &exe,
        &[
            "faults",
            "--instance",
            &name,
            "--heartbeat-ms",
            "500",
            "--out",
            "/tmp",
        ],
        &[("HOME", "/tmp")],
        Some((uid, gid)),
    )
    .finish();
    let err = &out.stderr;
    assert_eq!(out.code, Some(2), "the other user got through: {err}");
    println!("as uid {uid}: {}", err.trim());
    // Told whose the resources are, not invited to chmod them.
    assert!(
        err.contains("belongs to another user (uid 0)") && err.contains("do not chmod"),
        "{err}"
    );
    // A Status written after the other user's attempt ended.
    let attempted_ns = monotonic_ns();
    let s = client.status_until("a fresh status", |s| s.time_ns > attempted_ns);
    assert_eq!(
        s.targets_received, 0,
        "no target of the other user reached the controller"
    );
}

fn a_recorder_stopped_by_a_full_disk_says_so_and_its_file_reads_up_to_its_last_chunk() {
    let _turn = rtik_tests::serial();
    let name = instance("rp-full");
    let kept = recording_path("full");
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--start", "ready", "--duration", "300"],
    );
    // A 1 MiB file system for the recording: full after about 2 s of commands.
    let dir = std::env::temp_dir().join(format!("rtik-full-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = format!(
        "mount -t tmpfs -o size=1m tmpfs {d} && \"$CLIENT\" record --instance {name} --file {d}/r.mcap --duration 20; echo \"recorder exit $?\"; cp {d}/r.mcap {kept}",
        d = dir.display(),
        kept = kept.display()
    );
    let o = std::process::Command::new("unshare")
        .args([private_mounts(), "sh", "-c", &script])
        .env("CLIENT", rtik_tests::binary("rtik-client"))
        .output()
        .expect("unshare");
    let out = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("recorder exit 2"), "{out}");
    assert!(
        out.contains("disk full: the recording ends at its last complete chunk"),
        "{out}"
    );
    let r = rtik_lab::recording::read(&kept).expect("a recording cut by a full disk reads");
    assert!(r.ends_early.is_some());
    assert!(r.commands.len() > 500, "{} commands kept", r.commands.len());
    let _ = std::fs::remove_file(&kept);
    let _ = std::fs::remove_dir(&dir);
}

/// A test that panics fails; one that returns passes.
fn trial(name: &str, test: fn(), refused: &Option<String>) -> Trial {
    Trial::test(name, move || {
        test();
        Ok(())
    })
    .with_ignored_flag(refused.is_some())
}

fn main() {
    let args = Arguments::from_args();
    let namespaces = namespaces_refused();
    let users = useradd_refused();
    for why in [&namespaces, &users].into_iter().flatten() {
        println!("ignored here: {why}");
    }
    let tests = vec![
        Trial::test(
            "a_controller_in_a_too_small_dev_shm_refuses_with_what_it_needs_instead_of_dying",
            a_controller_in_a_too_small_dev_shm_refuses_with_what_it_needs_instead_of_dying,
        )
        .with_ignored_flag(namespaces.is_some()),
        Trial::test(
            "a_client_in_a_nearly_full_dev_shm_refuses_with_what_it_needs_instead_of_dying",
            a_client_in_a_nearly_full_dev_shm_refuses_with_what_it_needs_instead_of_dying,
        )
        .with_ignored_flag(namespaces.is_some()),
        trial(
            "a_recorder_stopped_by_a_full_disk_says_so_and_its_file_reads_up_to_its_last_chunk",
            a_recorder_stopped_by_a_full_disk_says_so_and_its_file_reads_up_to_its_last_chunk,
            &namespaces,
        ),
        trial(
            "another_unix_user_cannot_command_the_arm",
            another_unix_user_cannot_command_the_arm,
            &users,
        ),
    ];
    libtest_mimic::run(&args, tests).exit();
}
