//! The main thread's work while the loop runs: report the loop's events
//! (overruns summarised once a second), pass on iceoryx2's log lines, and
//! remove dead nodes' resources about once a second, so a crashed client
//! leaves nothing behind for long.

use std::thread::JoinHandle;
use std::time::Duration;

use rtik_shared_types::{monotonic_ns, remove_dead_nodes};

use super::{Event, Output, Report, StartError, Summary};

const SECOND_NS: u64 = 1_000_000_000;

/// Runs until the loop thread has ended; `t0` is the first deadline.
pub fn while_running(
    handle: &JoinHandle<Result<Summary, StartError>>,
    mut events: rtrb::Consumer<Event>,
    t0: u64,
    out: &mut dyn Output,
) {
    let at = |ns: u64| ns.saturating_sub(t0) as f64 * 1e-9;
    let (mut overruns, mut last_overrun_report) = (0u64, monotonic_ns());
    let mut last_cleanup = monotonic_ns();
    loop {
        while let Ok(e) = events.pop() {
            match e {
                Event::State {
                    deadline_ns,
                    state,
                    target,
                    position_error,
                    orientation_error,
                } => out.report(Report::State {
                    at_s: Some(at(deadline_ns)),
                    state,
                    target,
                    position_error,
                    orientation_error,
                }),
                Event::Rejected {
                    deadline_ns,
                    sequence,
                    client_id,
                    reason,
                } => out.report(Report::Rejected {
                    at_s: at(deadline_ns),
                    sequence,
                    client_id,
                    reason,
                }),
                Event::Fault {
                    deadline_ns,
                    reason,
                    resynced,
                    refused,
                } => out.report(Report::Fault {
                    at_s: at(deadline_ns),
                    reason,
                    resynced,
                    refused,
                }),
                Event::StateRefused {
                    deadline_ns,
                    refusal,
                } => out.report(Report::StateRefused {
                    at_s: at(deadline_ns),
                    refusal,
                }),
                Event::Stall {
                    deadline_ns,
                    gap_ns,
                    feedback,
                } => out.report(Report::Stall {
                    at_s: at(deadline_ns),
                    gap_s: gap_ns as f64 * 1e-9,
                    feedback,
                }),
                Event::Overrun => overruns += 1,
            }
        }
        let now = monotonic_ns();
        if overruns > 0 && now - last_overrun_report > SECOND_NS {
            out.report(Report::Overruns {
                at_s: at(now),
                count: overruns,
            });
            overruns = 0;
            last_overrun_report = now;
        }
        super::output::report_transport_log(out);
        if now - last_cleanup > SECOND_NS {
            last_cleanup = now;
            let count = remove_dead_nodes();
            if count > 0 {
                out.report(Report::DeadNodesRemoved {
                    at_s: at(now),
                    count,
                });
            }
        }
        if handle.is_finished() {
            // What the loop said last (its stop), without a time.
            while let Ok(e) = events.pop() {
                if let Event::State {
                    state,
                    target,
                    position_error,
                    orientation_error,
                    ..
                } = e
                {
                    out.report(Report::State {
                        at_s: None,
                        state,
                        target,
                        position_error,
                        orientation_error,
                    });
                }
            }
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}
