//! `rtik-controller run`: the controller process.

use std::process::ExitCode;

use rtik_control::Nanos;
use rtik_controller::config::{RunArgs, RunConfig};
use rtik_controller::runtime::{self, Output, Report};

use super::load_model;

pub fn run(args: RunArgs) -> Result<ExitCode, String> {
    let cfg = RunConfig::resolve(&args).map_err(|e| e.to_string())?;
    let model = load_model(cfg.model.as_deref(), &cfg.urdf_chain())?;
    let mut printer = Printer { quiet: cfg.quiet };
    match runtime::run(cfg, model, &mut printer) {
        Ok(summary) => {
            let s = summary.status.unwrap_or_default();
            println!(
                "stopped after {} ticks: {} overruns, {} deadlines skipped after them; wake-up lateness p50 {} us, p99 {} us, p99.9 {} us, max {} us; compute p50 {} us, p99 {} us, max {} us; loop-thread allocations: {} own, {} in iceoryx2 (from a {} KiB pool, {} bytes at most in use; {} system-allocator calls)",
                summary.ticks,
                summary.overruns,
                summary.skipped,
                us(s.lateness.p50_ns),
                us(s.lateness.p99_ns),
                us(s.lateness.p999_ns),
                us(s.lateness.max_ns),
                us(s.compute.p50_ns),
                us(s.compute.p99_ns),
                us(s.compute.max_ns),
                summary.own_allocations,
                summary.transport_allocations,
                rtik_controller::alloc_count::POOL_BYTES / 1024,
                summary.pool_high_water_bytes,
                summary.system_allocations,
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("rtik-controller: {e}");
            // A configuration the model cannot run is the operator's to fix
            // (exit 2, as every configuration error); the rest (another
            // controller, shared memory, the loop thread) exit 1.
            let code = if matches!(e, runtime::StartError::Config(_)) {
                2
            } else {
                1
            };
            Ok(ExitCode::from(code))
        }
    }
}

/// A state report's errors: length units, then radians.
fn errors(position: f64, orientation: f64) -> String {
    format!("position error {position:.3e}, orientation error {orientation:.3e} rad")
}

/// A latency percentile of the Status (ns on the wire), in us.
fn us(ns: u64) -> String {
    format!("{:.1}", Nanos::from_nanos(ns).as_micros_f64())
}

/// Prints the runtime's reports: events to stdout (unless quiet),
/// warnings and iceoryx2's lines to stderr.
pub struct Printer {
    pub quiet: bool,
}

impl Output for Printer {
    fn report(&mut self, r: Report<'_>) {
        match r {
            Report::Warning(w) => eprintln!("rtik-controller: warning: {w}"),
            Report::Transport(line) => eprintln!("iceoryx2 {line}"),
            Report::TransportDropped(n) => {
                eprintln!("iceoryx2: {n} log line(s) dropped in all (the queue was full)")
            }
            // The final state is printed even when quiet: it says how the
            // run ended.
            Report::State {
                at: None,
                state,
                target,
                position_error,
                orientation_error,
            } => println!(
                "state {} (target {target}, {})",
                state.name(),
                errors(position_error, orientation_error)
            ),
            _ if self.quiet => {}
            Report::Config(dump) => println!("{dump}"),
            Report::Serving {
                instance: i,
                cleaned_dead_nodes,
            } => println!(
                "serving instance `{i}`: {i}/target -> {i}/command, {i}/status (cleaned {cleaned_dead_nodes} dead node(s) at start)"
            ),
            Report::State {
                at: Some(at),
                state,
                target,
                position_error,
                orientation_error,
            } => println!(
                "[{:9.3} s] state {} (target {target}, {})",
                at.as_secs_f64(),
                state.name(),
                errors(position_error, orientation_error)
            ),
            Report::Rejected {
                at,
                sequence,
                client_id,
                reason,
            } => println!(
                "[{:9.3} s] target {sequence} of client {client_id:#x} rejected: {} ({})",
                at.as_secs_f64(),
                reason.name(),
                reason.advice()
            ),
            Report::Stall { at, gap, feedback } => println!(
                "[{:9.3} s] stall: this controller did not tick for {:.1} ms (stopped, or starved of CPU); {}",
                at.as_secs_f64(),
                gap.as_millis_f64(),
                if feedback {
                    "braking from the measured state (fault: stall)"
                } else {
                    "the command restarts at rest where it was, as the arm held it"
                }
            ),
            Report::StateRefused { at, refusal } => println!(
                "[{:9.3} s] a joint state refused (counted in states_rejected; said once per kind): {refusal}",
                at.as_secs_f64()
            ),
            Report::Fault {
                at,
                reason,
                resynced,
                refused,
            } => println!(
                "[{:9.3} s] fault: {} ({}); {}",
                at.as_secs_f64(),
                reason.name(),
                match (reason, refused) {
                    (rtik_shared_types::FaultReason::NoState, Some(r)) => format!(
                        "joint states came, but none was valid for state_timeout_periods: the last was refused for its {r}"
                    ),
                    _ => fault_meaning(reason).to_string(),
                },
                if resynced {
                    "going on from the measured posture (auto_resync)"
                } else {
                    "braking to rest and holding; send a reset target once the driver publishes valid joint states"
                }
            ),
            Report::Overruns { at, count } => {
                println!("[{:9.3} s] {count} overrun(s) in the last second", at.as_secs_f64())
            }
            Report::DeadNodesRemoved { at, count } => {
                println!(
                    "[{:9.3} s] removed the resources of {count} dead node(s)",
                    at.as_secs_f64()
                )
            }
        }
    }
}

/// What a fault reason means, for the operator.
fn fault_meaning(reason: rtik_shared_types::FaultReason) -> &'static str {
    use rtik_shared_types::FaultReason as F;
    match reason {
        F::None => "none",
        F::NoState => "no joint state for state_timeout_periods: is the robot driver running?",
        F::Delayed => "a joint state came older than max_state_age_periods",
        F::Dropped => "more than max_missed_states joint states missing in a row",
        F::Frozen => "the driver repeated a joint state (same stamp)",
        F::StampBackwards => "a joint state stamped before the one before it",
        F::NonFinite => "a NaN or infinite measured position or velocity",
        F::OutOfLimits => "a measured position beyond the model's limits",
        F::Diverged => "measured and commanded further apart than resync_bound: the arm was moved, or the driver restarted",
        F::StampAhead => "a joint state stamped more than a period ahead of this host's CLOCK_MONOTONIC: refused; the driver's clock is another one, or lies",
        F::Stall => "this controller's own loop did not tick for longer than the state timeout (stopped, or starved of CPU); it braked from the measured state: check what stopped it, then reset",
        F::CannotStop => "the measured state cannot be brought to rest within the limits (beyond a position limit, or moving toward one too fast to stop before it): no command from it; bring the arm inside its limits, then reset",
    }
}
