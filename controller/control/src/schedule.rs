//! The fixed-rate grid: absolute deadlines `start + k * period`. After an
//! overrun the loop does not burst to catch up: it counts the overrun and
//! moves to the first deadline still ahead, staying on the grid.

use crate::Nanos;

/// Deadlines of a fixed-rate loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Schedule {
    pub start: Nanos,
    pub period: Nanos,
    /// Index of the next deadline on the grid.
    next_slot: u64,
    /// Ticks run (grid slots skipped after overruns are not ticks).
    ticks: u64,
    overruns: u64,
}

/// What the loop should do next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WakeUp {
    /// The tick number this deadline serves.
    pub tick: u64,
    pub deadline: Nanos,
}

impl Schedule {
    pub fn new(start: Nanos, period: Nanos) -> Schedule {
        assert!(period > Nanos::ZERO, "a loop period must be positive");
        Schedule {
            start,
            period,
            next_slot: 0,
            ticks: 0,
            overruns: 0,
        }
    }

    /// The next deadline to sleep until.
    pub fn next(&self) -> WakeUp {
        WakeUp {
            tick: self.ticks,
            deadline: self.start + self.period * self.next_slot,
        }
    }

    /// Records that the tick of [`Schedule::next`] finished its work at
    /// `done`, and advances. If the work ran past the following deadline
    /// that is one overrun, and the deadlines already missed are skipped.
    /// Returns whether this tick overran.
    pub fn finish(&mut self, done: Nanos) -> bool {
        self.ticks += 1;
        self.next_slot += 1;
        let next_deadline = self.start + self.period * self.next_slot;
        if done > next_deadline {
            self.overruns += 1;
            // first slot strictly after done
            let behind = (done - self.start) / self.period + 1;
            self.next_slot = behind;
            true
        } else {
            false
        }
    }

    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Grid slots passed over after overruns: deadlines with no tick.
    pub fn skipped(&self) -> u64 {
        self.next_slot - self.ticks
    }
}

/// Ticks a robot-clock loop may run beyond its period's share of wall
/// time, after a late one: the burst a wall-clock window can hold.
pub const ROBOT_CLOCK_BURST: f64 = 2.0;

/// Which wake-ups of a loop on the robot's clock are ticks. A tick needs a
/// new joint state whose stamp moved on by at least half a period since the
/// last tick's (or, without one, two periods of silence: a tick of the
/// loop's own, so the watchdog sees it), and a share of wall time: each
/// tick advances the trajectory one period, so ticks never come faster
/// than the wall clock allows, up to [`ROBOT_CLOCK_BURST`] after a late one.
/// Any other wake-up (an extra or early notification, a state stamped too
/// soon) is ignored and counted; its states wait for the next tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotClock {
    period: Nanos,
    /// The stamp of the last tick's newest state.
    last_stamp: Option<Nanos>,
    /// Ticks the wall clock allows now, and when that was reckoned.
    credit: f64,
    reckoned: Option<Nanos>,
    ignored: u64,
}

impl RobotClock {
    pub fn new(period: Nanos) -> RobotClock {
        assert!(period > Nanos::ZERO, "a loop period must be positive");
        RobotClock {
            period,
            last_stamp: None,
            credit: 1.0,
            reckoned: None,
            ignored: 0,
        }
    }

    /// A wake-up at `now`: `newest_stamp` is the newest joint state
    /// taken since the last tick (if any), `silent` that two periods passed
    /// since the last tick. Whether it is a tick.
    pub fn admit(&mut self, now: Nanos, newest_stamp: Option<Nanos>, silent: bool) -> bool {
        let since = self.reckoned.map_or(Nanos::ZERO, |t| now.saturating_sub(t));
        self.reckoned = Some(now);
        // Periods of wall time passed, as a fraction.
        let periods = since.as_nanos() as f64 / self.period.as_nanos() as f64;
        self.credit = (self.credit + periods).min(ROBOT_CLOCK_BURST);
        let moved_on = match (newest_stamp, self.last_stamp) {
            (Some(stamp), Some(last)) => stamp >= last.saturating_add(self.period / 2),
            (Some(_), None) => true,
            (None, _) => false,
        };
        if !(moved_on || silent) || self.credit < 1.0 {
            self.ignored += 1;
            return false;
        }
        self.credit -= 1.0;
        if moved_on {
            self.last_stamp = newest_stamp;
        }
        true
    }

    /// Wake-ups that were not ticks.
    pub fn ignored(&self) -> u64 {
        self.ignored
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ns(n: u64) -> Nanos {
        Nanos::from_nanos(n)
    }

    #[test]
    fn deadlines_are_absolute_on_the_grid() {
        let mut s = Schedule::new(ns(1_000), ns(100));
        for k in 0..5 {
            assert_eq!(
                s.next(),
                WakeUp {
                    tick: k,
                    deadline: ns(1_000 + k * 100)
                }
            );
            assert!(!s.finish(ns(1_000 + k * 100 + 30)));
        }
        assert_eq!(s.overruns(), 0);
    }

    #[test]
    fn an_overrun_is_counted_and_skips_missed_deadlines_without_bursting() {
        let mut s = Schedule::new(ns(0), ns(100));
        // tick 0 at 0
        assert!(!s.finish(ns(10)));
        // tick 1 (deadline 100) works until 350: deadlines 200 and 300 are gone
        assert!(s.finish(ns(350)));
        assert_eq!(s.overruns(), 1);
        assert_eq!(s.skipped(), 2);
        assert_eq!(
            s.next(),
            WakeUp {
                tick: 2,
                deadline: ns(400)
            }
        );
        assert!(!s.finish(ns(410)));
        assert_eq!(s.next().deadline, ns(500), "back on the grid");
        assert_eq!(s.skipped(), 2);
    }

    #[test]
    fn finishing_exactly_at_the_next_deadline_is_not_an_overrun() {
        let mut s = Schedule::new(ns(0), ns(100));
        assert!(!s.finish(ns(100)));
        assert_eq!(s.next().deadline, ns(100));
    }

    const P: u64 = 1_000_000;

    #[test]
    fn a_state_each_period_is_a_tick_each_period() {
        let mut c = RobotClock::new(ns(P));
        for k in 0..1000 {
            assert!(
                c.admit(ns(k * P + 30_000), Some(ns(k * P)), false),
                "tick {k}"
            );
        }
        assert_eq!(c.ignored(), 0);
    }

    #[test]
    fn notifications_without_a_new_state_are_ignored_and_counted() {
        let mut c = RobotClock::new(ns(P));
        assert!(c.admit(ns(0), Some(ns(0)), false));
        for i in 1..=5 {
            assert!(!c.admit(ns(i * P / 5 - 1), None, false));
        }
        assert_eq!(c.ignored(), 5);
        assert!(c.admit(ns(P + 10), Some(ns(P)), false));
    }

    #[test]
    fn states_stamped_too_soon_wait_for_the_next_tick() {
        let mut c = RobotClock::new(ns(P));
        assert!(c.admit(ns(0), Some(ns(0)), false));
        // A second publisher's state a quarter period on.
        assert!(!c.admit(ns(P / 4), Some(ns(P / 4)), false));
        assert!(c.admit(ns(P), Some(ns(P)), false));
        assert_eq!(c.ignored(), 1);
    }

    #[test]
    fn ticks_never_outrun_the_wall_clock_whatever_the_stamps_say() {
        let mut c = RobotClock::new(ns(P));
        // States stamped a period apart, but arriving 5 per period.
        let (mut ticks, mut stamp) = (0u64, 0u64);
        for i in 0..50_000u64 {
            if c.admit(ns(i * P / 5), Some(ns(stamp)), false) {
                ticks += 1;
            }
            stamp += P;
        }
        // 10,000 periods of wall time: at most one tick each, and the burst.
        assert!(
            ticks as f64 <= 10_000.0 + ROBOT_CLOCK_BURST,
            "{ticks} ticks"
        );
        assert!(ticks >= 9_999, "{ticks} ticks");
    }

    #[test]
    fn a_late_state_may_be_followed_by_a_burst_of_at_most_two() {
        let mut c = RobotClock::new(ns(P));
        assert!(c.admit(ns(0), Some(ns(0)), false));
        // Nothing for 10 periods, then three states at once.
        assert!(c.admit(ns(10 * P), Some(ns(9 * P)), false));
        assert!(c.admit(ns(10 * P + 1), Some(ns(10 * P)), false));
        assert!(!c.admit(ns(10 * P + 2), Some(ns(11 * P)), false));
    }

    #[test]
    fn two_periods_of_silence_make_a_tick_of_its_own() {
        let mut c = RobotClock::new(ns(P));
        assert!(c.admit(ns(0), Some(ns(0)), false));
        assert!(c.admit(ns(2 * P), None, true));
        assert!(c.admit(ns(4 * P), None, true));
        assert_eq!(c.ignored(), 0);
    }
}
