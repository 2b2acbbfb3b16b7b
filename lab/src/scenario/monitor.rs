//! A live terminal view of the controller's Status.

use std::io::Write;
use std::time::Duration;

use rtik_shared_types::monotonic_ns;

use super::Common;
use crate::measure::us;
use crate::scenario::ScenarioError;
use rtik_client::Connection;

/// The scenario's name: its subcommand.
pub const NAME: &str = "monitor";

/// Flags of `monitor`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    /// Stop after this many seconds (default: until interrupted).
    #[arg(long, value_parser = super::seconds)]
    pub duration: Option<f64>,
}

/// A live view of Status, refreshed in place (ANSI), for `--duration` or
/// until the controller goes silent. It writes no report (it measures
/// nothing), hence no `out` and no `Report`.
pub fn run(conn: &mut Connection, args: &Args) -> Result<(), ScenarioError> {
    let duration = args.duration.map(Duration::from_secs_f64);
    let start = monotonic_ns();
    let mut last_seq = u64::MAX;
    let mut last_print = 0;
    let mut out = std::io::stdout();
    loop {
        // keep the command stream drained (and the heartbeat checked)
        while conn.poll_command()?.is_some() {}
        let now = monotonic_ns();
        if let Some(s) = conn.poll_status() {
            if s.sequence != last_seq && now - last_print > 200_000_000 {
                last_seq = s.sequence;
                last_print = now;
                let state = s.state().map(|x| x.name()).unwrap_or("unknown");
                let _ = write!(
                    out,
                    "\x1b[2J\x1b[Hrtik monitor: instance `{}`, controller pid {}, model {} ({} joints)\n\
                     state {state:<12} rate {} Hz   ticks {}   overruns {}\n\
                     target {}   age {}   stale {}\n\
                     targets received {}   rejected {} (last: {})   superseded {}\n\
                     lateness   p50 {:8.1}  p99 {:8.1}  p99.9 {:8.1}  max {:8.1} us (since start)\n\
                     lateness   p50 {:8.1}  p99 {:8.1}  p99.9 {:8.1}  max {:8.1} us (last interval)\n\
                     compute    p50 {:8.1}  p99 {:8.1}  p99.9 {:8.1}  max {:8.1} us (since start)\n\
                     loop-thread allocations: {} own, {} in iceoryx2\n",
                    conn.instance, s.pid, s.model(), s.joint_count, s.rate_hz, s.ticks, s.overruns,
                    s.target_sequence,
                    if s.target_age_ns == u64::MAX { "-".to_string() } else { format!("{:.1} s", s.target_age_ns as f64 * 1e-9) },
                    if s.stale == 1 { "yes" } else { "no" },
                    s.targets_received, s.targets_rejected,
                    s.last_reject_reason().map(|r| r.name()).unwrap_or("unknown"),
                    s.targets_superseded,
                    us(s.lateness.p50_ns), us(s.lateness.p99_ns), us(s.lateness.p999_ns), us(s.lateness.max_ns),
                    us(s.lateness_interval.p50_ns), us(s.lateness_interval.p99_ns), us(s.lateness_interval.p999_ns), us(s.lateness_interval.max_ns),
                    us(s.compute.p50_ns), us(s.compute.p99_ns), us(s.compute.p999_ns), us(s.compute.max_ns),
                    s.loop_allocations, s.transport_allocations,
                );
                let _ = out.flush();
            }
        }
        if duration.is_some_and(|d| now - start > d.as_nanos() as u64) {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}
