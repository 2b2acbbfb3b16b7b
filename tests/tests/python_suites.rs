//! The Python halves of the test suite, run by the same `cargo test`: the
//! simulator's tests (`sim/tests`, the MuJoCo arm against the real
//! controller) and the Python package's (`python/tests`, and its
//! examples). Each makes its venv first with its own setup script (pinned
//! packages from PyPI; nothing to do when it is up to date), so the check
//! always runs; pytest's own output, with its counts, goes to this test's
//! output as it comes.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use rtik_tests::{bin_dir, serial};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Runs `bash <dir>/<script>` from the repository, its output shown as it
/// comes, against the binaries of this build; its exit code.
fn run(dir: &str, script: &str) -> Option<i32> {
    Command::new("bash")
        .arg(repo().join(dir).join(script))
        .current_dir(repo())
        .env("RTIK_BIN_DIR", bin_dir())
        .stdin(Stdio::null())
        .stdout(Stdio::inherit())
        .stderr(Stdio::inherit())
        .status()
        .unwrap_or_else(|e| panic!("run {dir}/{script}: {e}"))
        .code()
}

/// Makes `dir`'s venv, then runs its pytest suite.
fn suite(dir: &str) {
    let _turn = serial();
    assert_eq!(
        run(dir, "setup.sh"),
        Some(0),
        "{dir}/setup.sh could not make its venv (it needs python3 with venv, and PyPI): see its message above"
    );
    assert_eq!(
        run(dir, "test.sh"),
        Some(0),
        "{dir}/test.sh: pytest failed (its report is above)"
    );
}

#[test]
fn the_simulator_suite_passes() {
    suite("sim");
}

#[test]
fn the_python_package_suite_passes() {
    suite("python");
}
