//! `rtik-bridge`'s set-up errors, the binary itself: each exits 2 and says
//! what to do. (The bridges at work, with a controller, are in
//! `tests/tests/bridge/`; this file also makes cargo build the binary
//! those tests run.)

use std::process::Command;

fn run(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_rtik-bridge"))
        .args(args)
        .output()
        .expect("run rtik-bridge");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn bad_flags_exit_2_and_say_what_to_do() {
    let instance = format!("cli{}", std::process::id());
    let cases: [(&[&str], &str); 9] = [
        (
            &[
                "serve",
                "--instance",
                &instance,
                "--insecure",
                "--listen",
                "udp/127.0.0.1:7447",
            ],
            "an endpoint is `tcp/HOST:PORT`",
        ),
        (
            &[
                "serve",
                "--instance",
                &instance,
                "--insecure",
                "--prefix",
                "rtik/*",
            ],
            "no wildcards",
        ),
        (
            &[
                "mirror",
                "--prefix",
                "rtik/x",
                "--instance",
                &instance,
                "--insecure",
                "--mode",
                "router",
            ],
            "use `peer` or `client`",
        ),
        (
            &[
                "serve",
                "--instance",
                &instance,
                "--insecure",
                "--zenoh-config",
                "/nonexistent/z.json5",
            ],
            "cannot read the Zenoh config `/nonexistent/z.json5`",
        ),
        (
            &["serve", "--instance", "bad name", "--insecure"],
            "instance",
        ),
        // Neither certificates nor --insecure: no plain link by default.
        (
            &["serve", "--instance", &instance],
            "no --ca, --cert, --key: a bridge authenticates its peers by mutual TLS",
        ),
        // Plain TCP beyond loopback needs both flags.
        (
            &[
                "serve",
                "--instance",
                &instance,
                "--insecure",
                "--listen",
                "tcp/0.0.0.0:7447",
            ],
            "add --insecure-network if you mean it",
        ),
        (
            &[
                "mirror",
                "--prefix",
                "rtik/x",
                "--instance",
                &instance,
                "--insecure-network",
            ],
            "--insecure",
        ),
        (
            &[
                "serve",
                "--instance",
                &instance,
                "--ca",
                "/nonexistent/ca.pem",
                "--cert",
                "/nonexistent/c.pem",
                "--key",
                "/nonexistent/k.pem",
            ],
            "--ca `/nonexistent/ca.pem`: cannot read it",
        ),
    ];
    for (args, want) in cases {
        let (code, err) = run(args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

#[test]
fn a_mirror_needs_a_prefix() {
    let (code, err) = run(&["mirror", "--instance", "x"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--prefix"), "{err}");
}
