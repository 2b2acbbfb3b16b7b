//! The machine around the processes: a shared-memory file system too small
//! for the services. Mapping a file in a full tmpfs succeeds and the first
//! write kills the process with SIGBUS; the controller and a client check
//! the room first and refuse with how much is needed and how to get it.
//!
//! Each test runs in a private mount namespace (`unshare -m`) with a small
//! tmpfs on `/dev/shm` and `/tmp/iceoryx2`, so nothing of the host's is
//! touched. It needs root (CI runs as root); without it the test says it
//! is skipped and why.

use std::process::Command;

use rtik_tests::binary;

/// Runs `script` under `sh` in a private mount namespace with a tmpfs of
/// `shm_mib` MiB on /dev/shm; `None` when namespaces are not permitted.
fn in_small_shm(shm_mib: u32, script: &str) -> Option<(Option<i32>, String)> {
    let setup = format!(
        "mount -t tmpfs -o size={shm_mib}m tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /tmp/iceoryx2 && {script}"
    );
    let probe = Command::new("unshare")
        .args(["-m", "sh", "-c", "mount -t tmpfs tmpfs /mnt"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        println!(
            "skipped: a private mount namespace is not permitted here (unshare -m needs root)"
        );
        return None;
    }
    let o = Command::new("unshare")
        .args(["-m", "sh", "-c", &setup])
        .env("CONTROLLER", binary("rtik-controller"))
        .env("CLIENT", binary("rtik-client"))
        .output()
        .expect("run unshare");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    Some((o.status.code(), text))
}

#[test]
fn a_controller_in_a_too_small_dev_shm_refuses_with_what_it_needs_instead_of_dying() {
    let Some((code, out)) = in_small_shm(16, "\"$CONTROLLER\" run --instance small --duration 2")
    else {
        return;
    };
    // Not SIGBUS (no exit code, or 128 + 7 through a shell): a refusal.
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("/dev/shm has 16.0 MiB free"), "{out}");
    assert!(out.contains("a controller maps about 26.0 MiB"), "{out}");
    assert!(out.contains("--shm-size"), "{out}");
}

#[test]
fn a_client_in_a_nearly_full_dev_shm_refuses_with_what_it_needs_instead_of_dying() {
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
    let Some((code, out)) = in_small_shm(40, script) else {
        return;
    };
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("client exit 2"), "{out}");
    assert!(
        out.contains("MiB free, and a client maps about 1.0 MiB"),
        "{out}"
    );
}
