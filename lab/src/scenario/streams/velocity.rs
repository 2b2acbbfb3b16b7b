//! The velocity the arm moved at on a stream, against the one asked:
//! [`judge_velocity`] judges it command by command once the ramp-up
//! ([`ramp_ns`]) is over, [`Quantiles`] sums the errors up.

use std::collections::BTreeMap;

use rtik_shared_types::{JointCommand, Slowing};

use super::run::streaming;
use super::{stopping_time, StreamParams, StreamRun, BOUND_PERIODS};
use crate::quantiles::Quantiles;
use rtik_client::limits::CommandLimits;

/// The velocity the arm moved at against the one asked, command by
/// command (relative errors), over the stream once the ramp-up is over.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Velocity {
    /// `(trajectory time from the stream's first command, ns; relative
    /// error)` of every command judged (`slowing` none).
    pub judged: Vec<(u64, f64)>,
    /// Commands of the stream not judged because they were slowed, by
    /// reason (`slowing` name).
    pub slowed: BTreeMap<&'static str, u64>,
    /// Commands of the ramp-up, not judged.
    pub ramp: u64,
    /// The ramp-up's length from the stream's first command, ns.
    pub ramp_ns: u64,
}

impl Velocity {
    pub fn errors(&self) -> Quantiles {
        Quantiles::of(&self.judged.iter().map(|s| s.1).collect::<Vec<_>>())
    }
}

/// A command of a stream that stopped: ramping to rest on its timeout, or
/// no stream served any more.
fn stopping(c: &JointCommand) -> bool {
    !streaming(c) || c.slowing == Slowing::Timeout as u32
}

/// Judges each pair of consecutive commands of the stream (`error(prev,
/// cur)`, the relative error of what moved from `prev` to `cur`) from
/// `ramp_ns` after the stream's first command up to the ramp to rest at its
/// end; the ramp-up starts again where the stream had stopped mid-way (a
/// timeout: those commands count as slowed by it). `slowing` of `cur`
/// other than none: counted, not judged.
pub fn judge_velocity(
    rec: &StreamRun,
    ramp_ns: u64,
    mut error: impl FnMut(&JointCommand, &JointCommand) -> f64,
) -> Velocity {
    let mut v = Velocity {
        ramp_ns,
        ..Velocity::default()
    };
    let Some(first) = rec.commands.iter().position(|c| rec.serves(c)) else {
        return v;
    };
    let t0 = rec.commands[first].trajectory_time_ns;
    let end = rec.final_stop().unwrap_or(rec.commands.len());
    // Where the current stretch of the stream began: its first command, or
    // the first after the stream had stopped mid-way (its timeout passed
    // when the client's samples stalled): each stretch ramps up anew.
    let mut stretch = t0;
    for k in (first + 1)..end {
        let (prev, cur) = (&rec.commands[k - 1], &rec.commands[k]);
        if !rec.serves(cur) {
            continue;
        }
        if stopping(prev) && !stopping(cur) {
            stretch = cur.trajectory_time_ns;
        }
        if cur.tick != prev.tick + 1 {
            continue;
        }
        if !streaming(cur) {
            // At rest after a stream that stopped mid-way.
            *v.slowed.entry(Slowing::Timeout.name()).or_insert(0) += 1;
            continue;
        }
        if cur.trajectory_time_ns.saturating_sub(stretch) < ramp_ns {
            v.ramp += 1;
            continue;
        }
        let t = cur.trajectory_time_ns.saturating_sub(t0);
        match Slowing::try_from(cur.slowing) {
            Ok(Slowing::None) => v.judged.push((t, error(prev, cur))),
            Ok(s) => *v.slowed.entry(s.name()).or_insert(0) += 1,
            Err(_) => *v.slowed.entry("unknown").or_insert(0) += 1,
        }
    }
    v
}

/// The ramp-up to leave out before judging a stream's velocity, ns: twice
/// the time the limits need to reach (or leave) the fastest velocity each
/// joint had, from rest (the output accelerates, then closes the lag it
/// built up), plus [`BOUND_PERIODS`] periods.
pub fn ramp_ns(
    stream: &StreamParams,
    limits: &CommandLimits,
    peak_velocity: &[f64],
    period_ns: u64,
) -> u64 {
    if let Some(ms) = stream.ramp_ms {
        return (ms.max(0.0) * 1e6) as u64;
    }
    let n = peak_velocity.len();
    let t = stopping_time(limits, peak_velocity, &vec![0.0; n]);
    (2.0 * t * 1e9).ceil() as u64 + BOUND_PERIODS * period_ns
}

#[cfg(test)]
mod tests {
    use rtik_shared_types::{ControllerState, Mode};

    use super::super::fixtures::stream;
    use super::*;

    #[test]
    fn the_velocity_is_judged_after_the_ramp_and_before_the_stop() {
        let rec = stream(150, Some(100));
        let v = judge_velocity(&rec, 20_000_000, |_, c| (c.qdot[0] - 1.0).abs());
        // Stream commands from tick 10 to 129: the pairs from tick 11 on;
        // 20 ms of ramp from tick 10 (setpoint 11 ms): ticks 11..=29.
        assert_eq!(v.ramp, 19);
        assert_eq!(v.judged.len(), 100);
        let e = v.errors();
        assert_eq!((e.p50, e.max), (0.0, 1.0));
        assert!(v.slowed.is_empty());
        // Slowed commands are counted by reason, not judged.
        let mut rec = stream(150, None);
        for c in &mut rec.commands[60..70] {
            c.slowing = Slowing::Limit as u32;
        }
        let v = judge_velocity(&rec, 20_000_000, |_, _| 0.0);
        assert_eq!(v.slowed.get("limit"), Some(&10));
        assert_eq!(v.judged.len(), 90);
        // A stream that stopped mid-way (ticks 60..70 ramping to rest,
        // 70..80 at rest): those count as timeout, and ticks 80..=99 ramp up
        // again.
        let mut rec = stream(150, None);
        for c in &mut rec.commands[60..70] {
            c.slowing = Slowing::Timeout as u32;
        }
        for c in &mut rec.commands[70..80] {
            c.mode = Mode::Idle as u32;
            c.state = ControllerState::Holding as u32;
        }
        let v = judge_velocity(&rec, 20_000_000, |_, _| 0.0);
        assert_eq!(v.slowed.get("timeout"), Some(&20));
        assert_eq!(v.ramp, 19 + 20);
        assert_eq!(v.judged.len(), 100 - 20 - 20);
    }
}
