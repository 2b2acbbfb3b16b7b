//! The main thread's work while the loop runs: report the loop's events
//! (overruns summarised once a second), pass on iceoryx2's log lines, and
//! remove dead nodes' resources about once a second, so a crashed client
//! leaves nothing behind for long.

use std::thread::JoinHandle;
use std::time::Duration;

use rtik_control::Nanos;
use rtik_shared_types::remove_dead_nodes;

use super::rt;
use super::{Event, Output, Report, StartError, Summary};

const SECOND: Nanos = Nanos::from_secs(1);

/// Runs until the loop thread has ended; `t0` is the first deadline.
pub fn while_running(
    handle: &JoinHandle<Result<Summary, StartError>>,
    mut events: rtrb::Consumer<Event>,
    t0: Nanos,
    out: &mut dyn Output,
) {
    // Report times are from the first deadline.
    let at = |t: Nanos| t.saturating_sub(t0);
    let (mut overruns, mut last_overrun_report) = (0u64, rt::now());
    let mut last_cleanup = rt::now();
    loop {
        while let Ok(e) = events.pop() {
            match e {
                Event::State {
                    deadline,
                    state,
                    target,
                    position_error,
                    orientation_error,
                } => out.report(Report::State {
                    at: Some(at(deadline)),
                    state,
                    target,
                    position_error,
                    orientation_error,
                }),
                Event::Rejected {
                    deadline,
                    sequence,
                    client_id,
                    reason,
                } => out.report(Report::Rejected {
                    at: at(deadline),
                    sequence,
                    client_id,
                    reason,
                }),
                Event::Fault {
                    deadline,
                    reason,
                    resynced,
                    refused,
                } => out.report(Report::Fault {
                    at: at(deadline),
                    reason,
                    resynced,
                    refused,
                }),
                Event::StateRefused { deadline, refusal } => out.report(Report::StateRefused {
                    at: at(deadline),
                    refusal,
                }),
                Event::Stall {
                    deadline,
                    gap,
                    feedback,
                } => out.report(Report::Stall {
                    at: at(deadline),
                    gap,
                    feedback,
                }),
                Event::Overrun => overruns += 1,
            }
        }
        let now = rt::now();
        if overruns > 0 && now - last_overrun_report > SECOND {
            out.report(Report::Overruns {
                at: at(now),
                count: overruns,
            });
            overruns = 0;
            last_overrun_report = now;
        }
        super::output::report_transport_log(out);
        if now - last_cleanup > SECOND {
            last_cleanup = now;
            let count = remove_dead_nodes();
            if count > 0 {
                out.report(Report::DeadNodesRemoved { at: at(now), count });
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
                        at: None,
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
