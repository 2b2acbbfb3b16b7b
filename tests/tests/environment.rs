//! The machine around the processes: a shared-memory file system too small
//! for the services. Mapping a file in a full tmpfs succeeds and the first
//! write kills the process with SIGBUS; the controller and a client check
//! the room first and refuse with how much is needed and how to get it.
//!
//! Each test runs in a private user and mount namespace (`unshare -rm`)
//! with a small tmpfs on `/dev/shm` and `/tmp/iceoryx2`, so nothing of the
//! host's is touched. Where such namespaces are not permitted, the runner
//! reports the tests as ignored and says why (this file has its own
//! harness, libtest-mimic, for that).

use std::process::Command;

use libtest_mimic::{Arguments, Failed, Trial};
use rtik_tests::binary;

/// Why a private mount namespace cannot be had here, if it cannot.
fn namespaces_refused() -> Option<String> {
    let probe = Command::new("unshare")
        .args(["-rm", "sh", "-c", "mount -t tmpfs tmpfs /mnt"])
        .output();
    match probe {
        Ok(o) if o.status.success() => None,
        Ok(o) => Some(format!(
            "`unshare -rm` with a tmpfs mount is not permitted here ({}); run as root or allow unprivileged user namespaces",
            String::from_utf8_lossy(&o.stderr).trim()
        )),
        Err(e) => Some(format!("`unshare` cannot be run ({e}); it is in util-linux")),
    }
}

/// Runs `script` under `sh` in a private mount namespace with a tmpfs of
/// `shm_mib` MiB on /dev/shm: its exit code and output.
fn in_small_shm(shm_mib: u32, script: &str) -> (Option<i32>, String) {
    let setup = format!(
        "mount -t tmpfs -o size={shm_mib}m tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /tmp/iceoryx2 && {script}"
    );
    let o = Command::new("unshare")
        .args(["-rm", "sh", "-c", &setup])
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

fn main() {
    let args = Arguments::from_args();
    let refused = namespaces_refused();
    if let Some(why) = &refused {
        println!("the tests of this file are ignored here: {why}");
    }
    let tests = [
        Trial::test(
            "a_controller_in_a_too_small_dev_shm_refuses_with_what_it_needs_instead_of_dying",
            a_controller_in_a_too_small_dev_shm_refuses_with_what_it_needs_instead_of_dying,
        ),
        Trial::test(
            "a_client_in_a_nearly_full_dev_shm_refuses_with_what_it_needs_instead_of_dying",
            a_client_in_a_nearly_full_dev_shm_refuses_with_what_it_needs_instead_of_dying,
        ),
    ]
    .map(|t| t.with_ignored_flag(refused.is_some()));
    libtest_mimic::run(&args, tests.into()).exit();
}
