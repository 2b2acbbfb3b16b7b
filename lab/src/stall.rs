//! Stalls of the machine, and which figures they explain.
//!
//! On a shared or virtual machine the hypervisor (or another process) can
//! take a core for tens of milliseconds. While the controller's loop or the
//! client is off its core, the arm falls behind a moving reference, and a
//! figure with a bound (tracking error, settle time) can exceed it with the
//! software doing nothing wrong. A verdict must not blame the software for
//! that, nor hide a real fault behind it. So:
//!
//! - a [`StallLog`] marks every stall it can see in the command stream: a
//!   gap between consecutive deadlines of more than a period (deadlines
//!   passed over after an overrun), or a command published more than a
//!   period after its deadline (the loop woke late); and on the client's
//!   side, any planned action (a send) that ran more than a period late;
//! - a sample taken at time `t` is *disturbed* when a stall ended less than
//!   its catch-up window ([`CatchUp`]: 5x its length plus 10 ms) before
//!   `t`, or was under way at `t`;
//! - [`split`] reports a figure twice (all samples, and the undisturbed
//!   ones), and [`judge`] decides on the undisturbed ones: pass, fail (an
//!   error above its bound that no stall explains), or inconclusive (too few
//!   undisturbed samples remain to judge).
//!
//! ```
//! use rtik_lab::stall::{judge, split, CatchUp, Judgement, StallLog};
//! let mut log = StallLog::new(1_000_000); // a 1 ms loop
//! log.late(10_000_000, 40_000_000);       // the loop ran 30 ms late
//! let samples: Vec<(u64, f64)> = (0..1000u64).map(|k| {
//!     let t = k * 1_000_000;
//!     // the arm lags after the stall, and is on track otherwise
//!     (t, if (10_000_000..140_000_000).contains(&t) { 2.0 } else { 0.01 })
//! }).collect();
//! let figure = split(&samples, log.stalls(), CatchUp::default());
//! assert!(figure.all.p99 > 1.0 && figure.undisturbed.p99 < 1.0);
//! assert_eq!(judge(&figure, 1.0, 100), Judgement::Pass);
//! ```

use crate::quantiles::Quantiles;

/// A stretch of time in which the loop or the client did not run on time,
/// `CLOCK_MONOTONIC` ns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stall {
    pub start_ns: u64,
    pub end_ns: u64,
}

impl Stall {
    pub fn len_ns(&self) -> u64 {
        self.end_ns.saturating_sub(self.start_ns)
    }
}

/// The stalls seen in a run, in the order they were seen.
#[derive(Clone, Debug, Default)]
pub struct StallLog {
    period_ns: u64,
    last_deadline_ns: Option<u64>,
    stalls: Vec<Stall>,
}

impl StallLog {
    /// `period_ns`: the controller's loop period (a lateness above it is a
    /// stall).
    pub fn new(period_ns: u64) -> StallLog {
        StallLog {
            period_ns: period_ns.max(1),
            last_deadline_ns: None,
            stalls: Vec::new(),
        }
    }

    /// A command from the stream: a gap in deadlines or a late publication
    /// marks a stall. Restarts (a new controller) are [`StallLog::restart`].
    /// A gap is a deadline more than 1.5 periods after the one before: on
    /// the controller's own clock the deadlines are whole periods apart, so
    /// that is a deadline passed over; on the robot's clock each deadline
    /// is a joint state's stamp, a period apart give or take the driver's
    /// jitter, which is no stall.
    pub fn command(&mut self, deadline_ns: u64, publish_ns: u64) {
        if let Some(last) = self.last_deadline_ns {
            if deadline_ns > last + self.period_ns + self.period_ns / 2 {
                self.push(last, deadline_ns);
            }
        }
        self.last_deadline_ns = Some(deadline_ns);
        self.late(deadline_ns, publish_ns);
    }

    /// Something planned for `planned_ns` happened at `actual_ns`: more than
    /// a period late is a stall.
    pub fn late(&mut self, planned_ns: u64, actual_ns: u64) {
        if actual_ns > planned_ns + self.period_ns {
            self.push(planned_ns, actual_ns);
        }
    }

    /// The command stream starts anew (a restarted controller).
    pub fn restart(&mut self) {
        self.last_deadline_ns = None;
    }

    fn push(&mut self, start_ns: u64, end_ns: u64) {
        // Overlapping or touching stalls are one.
        if let Some(last) = self.stalls.last_mut() {
            if start_ns <= last.end_ns && end_ns >= last.start_ns {
                last.start_ns = last.start_ns.min(start_ns);
                last.end_ns = last.end_ns.max(end_ns);
                return;
            }
        }
        self.stalls.push(Stall { start_ns, end_ns });
    }

    pub fn stalls(&self) -> &[Stall] {
        &self.stalls
    }

    /// The longest stall, ns (0: none).
    pub fn longest_ns(&self) -> u64 {
        self.stalls.iter().map(Stall::len_ns).max().unwrap_or(0)
    }
}

/// How long after a stall the figures still follow it: `factor` times the
/// stall's length, plus `margin_ns`.
///
/// The default (5x, plus 10 ms) is stated for the controller's defaults:
/// after a stall of length d, a reference moving at v is v d ahead of the
/// arm, which closes the lag at its own speed less v. At the 100 units/s
/// path speed and the `track` default of 20 units/s that takes d / 4; where
/// the 180 deg/s joint velocity limit caps the tip speed at 1.25 v (the
/// slowest catch-up we allow for), it takes 4 d. Five times the stall and
/// 10 ms (ten periods at 1 kHz) to settle cover both.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CatchUp {
    pub factor: f64,
    pub margin_ns: u64,
}

impl Default for CatchUp {
    fn default() -> Self {
        CatchUp {
            factor: 5.0,
            margin_ns: 10_000_000,
        }
    }
}

impl CatchUp {
    /// The end of the window a stall disturbs.
    pub fn until(&self, s: &Stall) -> u64 {
        let w = (s.len_ns() as f64 * self.factor) as u64;
        s.end_ns.saturating_add(w).saturating_add(self.margin_ns)
    }

    pub fn describe(&self) -> String {
        format!(
            "samples within {}x a stall's length plus {:.0} ms after it are attributed to it",
            self.factor,
            self.margin_ns as f64 * 1e-6
        )
    }
}

/// A figure over all samples and over the undisturbed ones.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Figure {
    pub all: Quantiles,
    pub undisturbed: Quantiles,
}

/// Whether a sample at `t_ns` is disturbed by one of `stalls`.
pub fn disturbed(t_ns: u64, stalls: &[Stall], catch_up: CatchUp) -> bool {
    stalls
        .iter()
        .any(|s| t_ns >= s.start_ns && t_ns <= catch_up.until(s))
}

/// Splits `(time, value)` samples into all and undisturbed.
pub fn split(samples: &[(u64, f64)], stalls: &[Stall], catch_up: CatchUp) -> Figure {
    let all: Vec<f64> = samples.iter().map(|s| s.1).collect();
    let undisturbed: Vec<f64> = samples
        .iter()
        .filter(|(t, _)| !disturbed(*t, stalls, catch_up))
        .map(|s| s.1)
        .collect();
    Figure {
        all: Quantiles::of(&all),
        undisturbed: Quantiles::of(&undisturbed),
    }
}

/// Whether a figure that spans `start_ns..end_ns` (a settle time: from a
/// target's send to its convergence) overlaps a stall or its catch-up window.
pub fn disturbed_span(start_ns: u64, end_ns: u64, stalls: &[Stall], catch_up: CatchUp) -> bool {
    stalls
        .iter()
        .any(|s| s.start_ns <= end_ns && catch_up.until(s) >= start_ns)
}

/// [`split`] for figures that span time: `(start, end, value)`.
pub fn split_spans(samples: &[(u64, u64, f64)], stalls: &[Stall], catch_up: CatchUp) -> Figure {
    let all: Vec<f64> = samples.iter().map(|s| s.2).collect();
    let undisturbed: Vec<f64> = samples
        .iter()
        .filter(|(a, b, _)| !disturbed_span(*a, *b, stalls, catch_up))
        .map(|s| s.2)
        .collect();
    Figure {
        all: Quantiles::of(&all),
        undisturbed: Quantiles::of(&undisturbed),
    }
}

/// What a bounded figure says about the software.
#[derive(Clone, Debug, PartialEq)]
pub enum Judgement {
    Pass,
    /// Above its bound with no stall to explain it.
    Fail(String),
    /// Too few undisturbed samples to judge.
    Inconclusive(String),
}

/// Judges a figure's undisturbed p99 against `bound`; at least `min_samples`
/// undisturbed samples (and half of all) are needed to judge at all.
pub fn judge(f: &Figure, bound: f64, min_samples: usize) -> Judgement {
    let enough = f.undisturbed.n >= min_samples && 2 * f.undisturbed.n >= f.all.n;
    if !enough {
        return Judgement::Inconclusive(format!(
            "only {} of {} samples undisturbed by stalls of the machine; judging needs at least {}",
            f.undisturbed.n,
            f.all.n,
            min_samples.max(f.all.n.div_ceil(2))
        ));
    }
    if f.undisturbed.p99 > bound {
        return Judgement::Fail(format!(
            "p99 {:.4} above {bound} over {} samples no stall explains",
            f.undisturbed.p99, f.undisturbed.n
        ));
    }
    Judgement::Pass
}

/// The hypervisor's steal on the controller's and the client's cores over
/// a run (from `/proc/stat`).
#[derive(Clone, Copy, Debug)]
pub struct Steal {
    controller_cpu: usize,
    client_cpu: usize,
    at_start: [Option<(u64, u64)>; 2],
}

impl Steal {
    /// Starts measuring.
    pub fn start(controller_cpu: usize, client_cpu: usize) -> Steal {
        Steal {
            controller_cpu,
            client_cpu,
            at_start: [
                crate::procfs::cpu_times(controller_cpu),
                crate::procfs::cpu_times(client_cpu),
            ],
        }
    }

    /// The steal fractions since [`Steal::start`], as text.
    pub fn describe(&self) -> String {
        let f = |cpu: usize, at: Option<(u64, u64)>| match crate::procfs::steal_fraction(
            at,
            crate::procfs::cpu_times(cpu),
        ) {
            Some(x) => format!("{:.1}% on cpu {cpu}", x * 100.0),
            None => format!("unknown on cpu {cpu}"),
        };
        format!(
            "hypervisor steal {} (controller), {} (client)",
            f(self.controller_cpu, self.at_start[0]),
            f(self.client_cpu, self.at_start[1])
        )
    }
}

/// Overruns second by second, split by whether the hypervisor took time
/// from the controller's core in that second (`/proc/stat` steal, counted
/// in 10 ms clock ticks). An overrun in a second with steal is the
/// machine's; one in a clear second is the software's to answer for.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OverrunLedger {
    last: Option<(u64, u64, (u64, u64))>,
    /// Overruns in seconds with steal.
    pub explained: u64,
    /// Ticks and overruns in seconds without steal.
    pub clear_ticks: u64,
    pub clear_overruns: u64,
    /// Seconds with and without steal.
    pub stolen_seconds: u64,
    pub clear_seconds: u64,
}

impl OverrunLedger {
    /// One sample, about a second after the last: the controller's tick
    /// and overrun counts (from Status) and its core's (all, steal) times.
    pub fn sample(&mut self, ticks: u64, overruns: u64, cpu: Option<(u64, u64)>) {
        let Some(cpu) = cpu else { return };
        if let Some((t0, o0, (_, s0))) = self.last {
            if ticks >= t0 && overruns >= o0 {
                let (dt, dov) = (ticks - t0, overruns - o0);
                if cpu.1 > s0 {
                    self.stolen_seconds += 1;
                    self.explained += dov;
                } else {
                    self.clear_seconds += 1;
                    self.clear_ticks += dt;
                    self.clear_overruns += dov;
                }
            }
            // else: a restarted controller; its counts start again.
        }
        self.last = Some((ticks, overruns, cpu));
    }

    /// Judges the overrun fraction of the clear seconds against `bound`;
    /// needs `min_seconds` clear seconds and half of all.
    pub fn judge(&self, bound: f64, min_seconds: u64) -> Judgement {
        let all = self.clear_seconds + self.stolen_seconds;
        if self.clear_seconds < min_seconds || 2 * self.clear_seconds < all {
            return Judgement::Inconclusive(format!(
                "the hypervisor took time from the controller's core in {} of {all} seconds; {} clear seconds are too few to judge",
                self.stolen_seconds, self.clear_seconds
            ));
        }
        let f = self.clear_overruns as f64 / self.clear_ticks.max(1) as f64;
        if f > bound {
            return Judgement::Fail(format!(
                "{:.3}% of ticks overran in the {} seconds without steal, above {:.3}%",
                f * 100.0,
                self.clear_seconds,
                bound * 100.0
            ));
        }
        Judgement::Pass
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    /// A synthetic command stream at 1 kHz: the arm tracks within 0.01
    /// except after a stall, when it lags 2 units for 50 ms.
    fn stream(stall_at: Option<(u64, u64)>, fault: bool) -> (StallLog, Vec<(u64, f64)>) {
        let mut log = StallLog::new(MS);
        let mut samples = Vec::new();
        let mut k = 0u64;
        let mut lag_until = 0;
        while k < 5000 {
            let mut deadline = k * MS;
            if let Some((at, len)) = stall_at {
                if k == at {
                    // The loop is off its core for `len` ms: deadlines
                    // passed over, the next command comes late.
                    deadline += len * MS;
                    k += len;
                    lag_until = deadline + 50 * MS;
                }
            }
            log.command(deadline, deadline + 5_000);
            let mut error = if deadline < lag_until { 2.0 } else { 0.01 };
            if fault && k.is_multiple_of(50) {
                error = 3.0; // a fault of the software: regular, unexplained
            }
            samples.push((deadline, error));
            k += 1;
        }
        (log, samples)
    }

    #[test]
    fn deadlines_a_period_apart_with_jitter_are_no_stall_but_a_passed_over_one_is() {
        let ms = 1_000_000;
        let mut log = StallLog::new(ms);
        // The robot's clock: stamps 1 ms apart, +-0.3 ms.
        for (k, j) in [0i64, 300_000, -300_000, 200_000, 0].iter().enumerate() {
            let d = (10 * ms as i64 + k as i64 * ms as i64 + j) as u64;
            log.command(d, d + 50_000);
        }
        assert!(log.stalls().is_empty(), "{:?}", log.stalls());
        // The own clock passing over one deadline: 2 periods.
        log.command(16 * ms, 16 * ms + 50_000);
        assert_eq!(
            log.stalls(),
            &[Stall {
                start_ns: 14 * ms,
                end_ns: 16 * ms
            }]
        );
    }

    #[test]
    fn an_error_after_an_injected_stall_is_explained_by_it() {
        let (log, samples) = stream(Some((2000, 40)), false);
        assert_eq!(log.stalls().len(), 1);
        assert_eq!(log.longest_ns(), 41 * MS, "from the last deadline kept");
        let f = split(&samples, log.stalls(), CatchUp::default());
        assert!(f.all.max >= 2.0, "the stall shows in all samples");
        assert!(f.undisturbed.max < 0.1, "and not in the undisturbed ones");
        assert_eq!(judge(&f, 1.0, 100), Judgement::Pass);
    }

    #[test]
    fn an_error_without_a_stall_is_unexplained_and_fails() {
        let (log, samples) = stream(None, true);
        assert!(log.stalls().is_empty());
        let f = split(&samples, log.stalls(), CatchUp::default());
        assert_eq!(f.all, f.undisturbed);
        assert!(matches!(judge(&f, 1.0, 100), Judgement::Fail(_)));
    }

    #[test]
    fn a_fault_is_not_hidden_by_a_stall_elsewhere() {
        let (log, samples) = stream(Some((2000, 40)), true);
        let f = split(&samples, log.stalls(), CatchUp::default());
        assert!(matches!(judge(&f, 1.0, 100), Judgement::Fail(_)));
    }

    #[test]
    fn a_machine_that_stalls_throughout_is_inconclusive() {
        let mut log = StallLog::new(MS);
        let mut samples = Vec::new();
        for k in 0..200u64 {
            // every 60 ms a 30 ms stall: nothing is ever undisturbed
            let d = k * 60 * MS;
            log.command(d, d + 30 * MS);
            samples.push((d + 30 * MS, 2.0));
        }
        let f = split(&samples, log.stalls(), CatchUp::default());
        assert_eq!(f.undisturbed.n, 0);
        assert!(matches!(judge(&f, 1.0, 100), Judgement::Inconclusive(_)));
    }

    #[test]
    fn lateness_within_a_period_is_no_stall_and_touching_stalls_merge() {
        let mut log = StallLog::new(MS);
        log.command(0, 900_000);
        log.command(MS, MS + 999_999);
        assert!(log.stalls().is_empty());
        log.late(10 * MS, 20 * MS);
        log.late(15 * MS, 30 * MS);
        assert_eq!(
            log.stalls(),
            &[Stall {
                start_ns: 10 * MS,
                end_ns: 30 * MS
            }]
        );
    }

    #[test]
    fn overruns_in_seconds_with_steal_are_the_machines() {
        let mut l = OverrunLedger::default();
        let (mut ticks, mut overruns, mut steal) = (0u64, 0u64, 0u64);
        for second in 0..60u64 {
            l.sample(ticks, overruns, Some((second * 100, steal)));
            ticks += 1000;
            // every fourth second the VM takes the core: 30 overruns
            if second.is_multiple_of(4) {
                steal += 3;
                overruns += 30;
            }
        }
        assert_eq!(l.stolen_seconds, 15);
        assert_eq!(l.explained, 15 * 30);
        assert_eq!(l.clear_seconds, 44, "59 deltas after the first sample");
        assert_eq!(l.clear_overruns, 0);
        assert_eq!(l.judge(0.01, 10), Judgement::Pass);
        // The same overruns in clear seconds are the software's.
        let mut f = OverrunLedger::default();
        for second in 0..60u64 {
            f.sample(second * 1000, second * 30, Some((second * 100, 0)));
        }
        assert!(matches!(f.judge(0.01, 10), Judgement::Fail(_)));
        // Steal in most seconds leaves nothing to judge.
        let mut m = OverrunLedger::default();
        for second in 0..60u64 {
            m.sample(second * 1000, second * 30, Some((second * 100, second)));
        }
        assert!(matches!(m.judge(0.01, 10), Judgement::Inconclusive(_)));
    }

    #[test]
    fn a_settle_time_is_disturbed_by_a_stall_anywhere_inside_it() {
        let c = CatchUp::default();
        let stall = [Stall {
            start_ns: 100 * MS,
            end_ns: 120 * MS,
        }];
        assert!(disturbed_span(50 * MS, 400 * MS, &stall, c), "inside");
        assert!(
            disturbed_span(200 * MS, 400 * MS, &stall, c),
            "in its catch-up"
        );
        assert!(!disturbed_span(300 * MS, 400 * MS, &stall, c), "after it");
        assert!(!disturbed_span(0, 90 * MS, &stall, c), "before it");
        let f = split_spans(
            &[(50 * MS, 400 * MS, 350.0), (500 * MS, 600 * MS, 100.0)],
            &stall,
            c,
        );
        assert_eq!((f.all.n, f.undisturbed.n), (2, 1));
        assert_eq!(f.undisturbed.max, 100.0);
    }

    #[test]
    fn the_catch_up_window_grows_with_the_stall() {
        let c = CatchUp::default();
        let short = Stall {
            start_ns: 0,
            end_ns: 5 * MS,
        };
        let long = Stall {
            start_ns: 0,
            end_ns: 100 * MS,
        };
        assert_eq!(c.until(&short), 40 * MS);
        assert_eq!(c.until(&long), 610 * MS);
        assert!(disturbed(39 * MS, &[short], c) && !disturbed(41 * MS, &[short], c));
    }
}
