//! The smallest rtik client: open an instance, wait for the controller,
//! send one position target, wait until it is served and converged.
//!
//! Start a controller first (`./target/release/rtik-controller run`), then
//! `cargo run --release -p rtik-examples --example minimal_client -- [INSTANCE] [X Y Z]`.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use rtik_shared_types::{
    monotonic_ns, node, ClientPorts, ControllerState, Target, DEFAULT_INSTANCE,
};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let instance = args.first().map(String::as_str).unwrap_or(DEFAULT_INSTANCE);
    let xyz: Vec<f64> = args.iter().skip(1).filter_map(|a| a.parse().ok()).collect();
    let goal = match xyz.as_slice() {
        [] => [20.0, 20.0, 20.0],
        [x, y, z] => [*x, *y, *z],
        _ => {
            eprintln!("usage: minimal_client [INSTANCE] [X Y Z]");
            return ExitCode::from(2);
        }
    };
    match run(instance, goal) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("minimal_client: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(instance: &str, goal: [f64; 3]) -> Result<(), Box<dyn std::error::Error>> {
    // iceoryx2 speaks only of errors unless IOX2_LOG_LEVEL says otherwise.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    // 1. A node and the client's ports (the QoS every process uses).
    let node = node(None)?;
    let ports = ClientPorts::open(&node, instance)?;
    // 2. A target sent before the controller subscribes is lost: wait for
    //    a running controller (its Status; it subscribes before it
    //    publishes).
    let first = ports.wait_for_controller(instance, Duration::from_secs(2))?;
    println!(
        "controller on `{instance}`: {} joints, state {}",
        first.joint_count,
        first.state()?.name()
    );
    // 3. One target, with a sequence number the commands will echo: one
    //    past the target the controller serves now (0: none yet).
    let sequence = first.target_sequence + 1;
    let sent_ns = monotonic_ns();
    ports
        .targets
        .send_copy(Target::position(sequence, sent_ns, goal))?;
    // 4. Commands come every tick; wait for one that serves this target
    //    and says where it ended.
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(30) {
        while let Some(sample) = ports.commands.receive()? {
            let c = *sample.payload();
            if c.target_sequence != sequence || c.publish_ns < sent_ns {
                continue;
            }
            match c.state()? {
                ControllerState::Converged => {
                    println!(
                        "converged at {:?}, position error {:.1e}",
                        c.tip, c.position_error
                    );
                    return Ok(());
                }
                ControllerState::Unreachable => {
                    return Err(format!(
                        "unreachable: holding at {:?}, {:.3} from the target",
                        c.tip, c.position_error
                    )
                    .into())
                }
                _ => {}
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Err("no result within 30 s".into())
}
