//! `rtik-bridge`: an rtik instance on a Zenoh network. Exit code 0 after
//! SIGINT/SIGTERM, 2 when it cannot start (the message says why), 1 when
//! iceoryx2 or Zenoh fails while it runs.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use rtik_bridge::{mirror, serve, BridgeError};
use rtik_shared_types::stop;

/// What of Zenoh's log a bridge prints unless `RUST_LOG` says otherwise.
const ZENOH_LOG: &str = "error,zenoh::net::routing::interceptor::access_control=info";

#[derive(Parser)]
#[command(
    name = "rtik-bridge",
    version,
    about = "rtik instances over Zenoh: serve one beside its controller, mirror it on another host"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Beside the controller: targets from Zenoh into the instance; its
    /// commands, status and model out to Zenoh.
    Serve(serve::Args),
    /// On another host: a local instance made of a bridged one, for any
    /// rtik client to connect to.
    Mirror(mirror::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Zenoh's own log, on stdout: its errors, and each peer its access
    // list finds no identity for, by Zenoh id. RUST_LOG overrides.
    zenoh::init_log_from_env_or(ZENOH_LOG);
    stop::install();
    let started = std::time::Instant::now();
    let (role, result) = match &cli.command {
        Cmd::Serve(a) => (
            "serve",
            serve::run(a, &stop::requested).map(|c| c.to_string()),
        ),
        Cmd::Mirror(a) => (
            "mirror",
            mirror::run(a, &stop::requested).map(|c| c.to_string()),
        ),
    };
    match result {
        Ok(counts) => {
            eprintln!(
                "rtik-bridge {role}: stopped after {:.1} s: {counts}",
                started.elapsed().as_secs_f64()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("rtik-bridge {role}: {e}");
            match e {
                // iceoryx2 or Zenoh failed while the bridge ran.
                BridgeError::Transport(_) => ExitCode::from(1),
                // Before the loop: flags, the Zenoh config, ports, the session.
                _ => ExitCode::from(2),
            }
        }
    }
}
