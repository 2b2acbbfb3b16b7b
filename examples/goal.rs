//! A goal and wait through the Rust client library (`rtik-client`, the twin
//! of the Python package): connect, send one tip goal, wait until the
//! controller says it converged or is unreachable.
//!
//! Start a controller first (`./target/release/rtik-controller run`), then
//! `cargo run --release -p rtik-examples --example goal -- [INSTANCE] [X Y Z]`.
//! Without X Y Z the goal is the tip's position now, moved 10% of the way
//! toward the base's origin.

use std::process::ExitCode;
use std::time::Duration;

use rtik_client::{ClientError, Connection};
use rtik_shared_types::{ControllerState, DEFAULT_INSTANCE};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let instance = args.first().map_or(DEFAULT_INSTANCE, String::as_str);
    let xyz: Result<Vec<f64>, _> = args.iter().skip(1).map(|a| a.parse::<f64>()).collect();
    let goal = match xyz.as_deref() {
        Ok([]) => None,
        Ok(&[x, y, z]) => Some([x, y, z]),
        _ => {
            eprintln!("usage: goal [INSTANCE] [X Y Z]");
            return ExitCode::from(2);
        }
    };
    match run(instance, goal) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("goal: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Whether the goal converged.
fn run(instance: &str, goal: Option<[f64; 3]>) -> Result<bool, ClientError> {
    // Waits up to 2 s for the controller's first command and its Status.
    let mut c = Connection::open(instance, Duration::from_secs(2))?;
    let now = c.wait_command(|_| true)?;
    let tip = now.command.tip;
    let goal = goal.unwrap_or(tip.map(|x| 0.9 * x));
    println!(
        "controller on `{instance}`: {} joints, state {}",
        c.model().dof(),
        now.state.name()
    );
    let seq = c.send_position(goal)?;
    println!("target {seq}: go from {tip:.3?} to {goal:.3?}");
    let done = c.wait_finished(seq)?;
    let c = done.command;
    if done.state == ControllerState::Converged {
        println!(
            "converged at {:.3?}, position error {:.1e}",
            c.tip, c.position_error
        );
        Ok(true)
    } else {
        println!(
            "unreachable: holding at {:.3?}, {:.3} from the goal",
            c.tip, c.position_error
        );
        Ok(false)
    }
}
