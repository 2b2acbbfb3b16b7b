//! Whether the machine held a process off its CPU: runnable but not
//! running, waiting on a run queue or on a virtual CPU the hypervisor
//! took, and for how long in a row. `robot` weighs this before it blames a
//! watchdog fault on the software: a simulator starved of CPU publishes
//! nothing, and the controller's watchdog rightly faults `no_state`, but
//! the machine did that, not the software; a simulator that hangs or is
//! stopped (SIGSTOP) is not runnable, and its fault stays a failure.
//!
//! A [`Watch`] looks at chosen threads every [`LOOK_EVERY`]: each one's
//! time on a CPU and run-queue wait so far (`/proc/<pid>/task/<tid>/schedstat`),
//! its state letter (`/proc/.../stat`) and the steal so far on the CPUs it
//! may run on (`/proc/stat`). [`Held::from_looks`] turns the looks into
//! the stretches in which the thread was held off, and [`blame`] decides
//! whether one of them explains a fault: a pure function of the evidence.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use rtik_shared_types::FaultReason;

use crate::procfs;

/// How often a [`Watch`] looks. A stretch is measured to within about one
/// look, which [`blame`] allows for.
pub const LOOK_EVERY: Duration = Duration::from_millis(5);

/// One look at a thread, all times in ns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Look {
    /// `CLOCK_MONOTONIC` when taken.
    pub t_ns: u64,
    /// Time on a CPU since the thread started.
    pub run_ns: u64,
    /// Time runnable but waiting on a run queue since it started.
    pub wait_ns: u64,
    /// Its state letter (`R`, `S`, `D`, `T`, ...).
    pub state: char,
    /// How often it has gone to sleep so far (its voluntary context
    /// switches): a thread seen runnable at two looks that slept between
    /// them was not waiting all along.
    pub slept: u64,
    /// The least steal so far over the CPUs it may run on (a stolen CPU
    /// holds the thread off only if it could not run on another).
    pub steal_ns: u64,
}

/// A stretch in which a thread was held off its CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stretch {
    pub start_ns: u64,
    pub end_ns: u64,
    /// The run-queue wait and steal inside it (at most its length).
    pub held_ns: u64,
}

/// What the looks at one thread over a run show.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Held {
    /// The looks taken, and the time from the first to the last.
    pub looks: usize,
    pub span_ns: u64,
    /// Its run-queue wait over the run (the `schedstat` delta: the kernel
    /// adds a wait when the thread gets a CPU again, so a wait still under
    /// way at the last look is not in it).
    pub wait_ns: u64,
    /// The time between looks that both saw it runnable (`R`) and between
    /// which it did not sleep, less its time on a CPU meanwhile: a wait on
    /// a run queue (or a stolen CPU) as it happens.
    pub queued_ns: u64,
    /// The steal on its CPUs while it was not stopped.
    pub steal_ns: u64,
    /// The time both looks around an interval saw it stopped (`T`, `t`).
    pub stopped_ns: u64,
    /// Every stretch in which it was held off, in time order.
    pub stretches: Vec<Stretch>,
}

fn is_stopped(state: char) -> bool {
    matches!(state, 'T' | 't')
}

/// Running, runnable or sleeping: a thread that a stolen CPU holds off
/// (not stopped, not in uninterruptible I/O, not dead).
fn can_be_held(state: char) -> bool {
    matches!(state, 'R' | 'S')
}

impl Held {
    /// From the looks at one thread, in time order. In an interval between
    /// two looks the thread was held off its CPU for: the interval less its
    /// time on a CPU when both looks saw it runnable (`R`: waiting on a run
    /// queue, or on a CPU the hypervisor took, whose time a thread's CPU
    /// time leaves out) and it did not sleep between them (a 1 kHz loop
    /// seen awake at two looks by chance slept and woke in between), or the
    /// run-queue wait the kernel counted in it (it counts a wait when the
    /// thread gets a CPU again), whichever is more; plus the steal on its
    /// CPUs while it was not stopped (a sleeping thread whose CPU is taken
    /// cannot wake). An interval held for 90% of it or more is *starved*:
    /// the thread got under a tenth of a CPU, less than a 1 kHz loop of
    /// ~100 us a step needs. Starved intervals in a row make a stretch,
    /// however small the crumbs of CPU it got in them. The steal comes in
    /// whole clock ticks (`steal_tick_ns`, 10 ms at USER_HZ 100), so an
    /// interval in the middle of a stolen stretch can show none: a stretch
    /// goes on across intervals shorter than a tick in all in which the
    /// thread did not run at all. A stretch's held time is at most its
    /// length; a wait counted late can add up to one interval at its end.
    pub fn from_looks(looks: &[Look], steal_tick_ns: u64) -> Held {
        let mut h = Held {
            looks: looks.len(),
            ..Held::default()
        };
        // The stretch under way: (start, end, held so far), and the time
        // bridged since its last starved interval.
        let mut open: Option<(u64, u64, u64)> = None;
        let mut bridged = 0u64;
        let close = |open: &mut Option<(u64, u64, u64)>, h: &mut Held| {
            if let Some((start_ns, end_ns, held)) = open.take() {
                h.stretches.push(Stretch {
                    start_ns,
                    end_ns,
                    held_ns: held.min(end_ns - start_ns),
                });
            }
        };
        for w in looks.windows(2) {
            let (a, b) = (w[0], w[1]);
            let dt = b.t_ns.saturating_sub(a.t_ns);
            if dt == 0 {
                continue;
            }
            h.span_ns += dt;
            let wait = b.wait_ns.saturating_sub(a.wait_ns);
            let steal = if can_be_held(a.state) && can_be_held(b.state) {
                b.steal_ns.saturating_sub(a.steal_ns)
            } else {
                0
            };
            let ran = b.run_ns.saturating_sub(a.run_ns);
            let queued = if a.state == 'R' && b.state == 'R' && a.slept == b.slept {
                dt.saturating_sub(ran)
            } else {
                0
            };
            h.wait_ns += wait;
            h.queued_ns += queued;
            h.steal_ns += steal;
            if is_stopped(a.state) && is_stopped(b.state) {
                h.stopped_ns += dt;
            }
            // Judged within the interval; added up whole (a steal tick or
            // a wait counted late belongs to the intervals before it), and
            // the stretch's total kept within its length.
            let raw = queued.max(wait) + steal;
            if 10 * raw.min(dt) >= 9 * dt {
                match &mut open {
                    Some((_, end, sum)) => {
                        *end = b.t_ns;
                        *sum += raw;
                    }
                    None => open = Some((a.t_ns, b.t_ns, raw)),
                }
                bridged = 0;
            } else if open.is_some()
                && ran == 0
                && can_be_held(a.state)
                && can_be_held(b.state)
                && bridged + dt < steal_tick_ns
            {
                bridged += dt;
            } else {
                close(&mut open, &mut h);
                bridged = 0;
            }
        }
        close(&mut open, &mut h);
        h
    }

    /// The stretch holding off the most that overlaps `from_ns..=to_ns`.
    pub fn longest_within(&self, from_ns: u64, to_ns: u64) -> Option<Stretch> {
        self.stretches
            .iter()
            .filter(|s| s.start_ns <= to_ns && s.end_ns >= from_ns)
            .copied()
            .max_by_key(|s| s.held_ns)
    }

    /// The stretch holding off the most over the run.
    pub fn longest(&self) -> Option<Stretch> {
        self.longest_within(0, u64::MAX)
    }
}

/// The limits of the controller's watchdog (its config: `robot --sim`
/// starts it with these, so they are known).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Watchdog {
    pub period_ns: u64,
    pub state_timeout_periods: u64,
    pub max_state_age_periods: u64,
    pub max_missed_states: u64,
}

impl Watchdog {
    /// How long the machine must hold a process off its CPU to cause a
    /// fault of `reason`, and which processes can: `no_state` (no state
    /// for the state timeout), `delayed` (a state older than the maximum
    /// age when it came) and `dropped` (more than `max_missed_states` in a
    /// row lost: the controller's buffer overran) by either the simulator
    /// or the controller's loop; `stall` (the loop did not tick for the
    /// state timeout) by the loop only. None for every other reason: a
    /// frozen, NaN or wrongly stamped state is the driver's data, a
    /// divergence the arm's, and no stall of the machine makes either.
    pub fn caused_by_holding(&self, reason: FaultReason) -> Option<(u64, &'static [Whom])> {
        const BOTH: &[Whom] = &[Whom::Simulator, Whom::Controller];
        const LOOP: &[Whom] = &[Whom::Controller];
        let p = self.period_ns;
        match reason {
            FaultReason::NoState => Some((self.state_timeout_periods * p, BOTH)),
            FaultReason::Delayed => Some((self.max_state_age_periods * p, BOTH)),
            FaultReason::Dropped => Some(((self.max_missed_states + 1) * p, BOTH)),
            FaultReason::Stall => Some((self.state_timeout_periods * p, LOOP)),
            _ => None,
        }
    }
}

/// A process whose threads a run watched.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Whom {
    /// The simulator's step loop (its main thread).
    Simulator,
    /// The controller's loop thread (`rtik-loop`).
    Controller,
}

impl Whom {
    pub fn name(self) -> &'static str {
        match self {
            Whom::Simulator => "the simulator",
            Whom::Controller => "the controller's loop",
        }
    }
}

/// What a run knows about the machine around a fault.
#[derive(Clone, Debug, Default)]
pub struct Evidence {
    /// The looks at the simulator's and the controller's loop thread (None:
    /// not watched, as when `robot` runs against processes it did not start).
    pub simulator: Option<Held>,
    pub controller: Option<Held>,
    /// The simulator's own report: its latest wake-up after a deadline,
    /// the deadlines it stepped late or skipped.
    pub sim_lateness_max_ns: Option<u64>,
    pub sim_missed_deadlines: Option<u64>,
    /// Its longest step (a stop or a hold in the middle of one shows here,
    /// not in its lateness).
    pub sim_step_max_ns: Option<u64>,
}

impl Evidence {
    fn of(&self, whom: Whom) -> Option<&Held> {
        match whom {
            Whom::Simulator => self.simulator.as_ref(),
            Whom::Controller => self.controller.as_ref(),
        }
    }

    /// One clause per watched process: its run-queue wait and steal over
    /// the run, the longest stretch it was held off, the time it was seen
    /// stopped; and the simulator's own lateness.
    pub fn describe(&self) -> String {
        let ms = |ns: u64| ns as f64 * 1e-6;
        let mut parts = Vec::new();
        for whom in [Whom::Simulator, Whom::Controller] {
            match self.of(whom) {
                Some(h) => {
                    let longest = h.longest().map_or(0, |s| s.held_ns);
                    let mut p = format!(
                        "{} held off its CPU at most {:.1} ms in a row (run-queue wait {:.1} ms over the run as the kernel counts it, steal on its CPU {:.1} ms; {} looks)",
                        whom.name(),
                        ms(longest),
                        ms(h.wait_ns),
                        ms(h.steal_ns),
                        h.looks
                    );
                    if h.stopped_ns > 0 {
                        p.push_str(&format!(
                            ", stopped (not runnable) {:.1} ms",
                            ms(h.stopped_ns)
                        ));
                    }
                    parts.push(p);
                }
                None => parts.push(format!("{} not watched", whom.name())),
            }
        }
        if let Some(l) = self.sim_lateness_max_ns {
            parts.push(format!(
                "the simulator's wake-ups up to {:.1} ms late, its steps up to {:.1} ms long, {} deadlines stepped late or skipped",
                ms(l),
                ms(self.sim_step_max_ns.unwrap_or(0)),
                self.sim_missed_deadlines.unwrap_or(0)
            ));
        }
        parts.join("; ")
    }
}

/// Whose a fault is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Blame {
    /// The machine held a process off its CPU long enough to cause it:
    /// the run is inconclusive, with this evidence.
    Machine(String),
    /// Nothing shows the machine caused it: the run fails, with this.
    Software(String),
}

/// Whether the machine explains a watchdog fault of `reason` first seen at
/// `at_ns` (`CLOCK_MONOTONIC`; None: some time in the run): it does when a
/// process that can cause that fault ([`Watchdog::caused_by_holding`]) was
/// held off its CPU in one stretch for at least the fault's limit (less
/// one [`LOOK_EVERY`], the looks' resolution), in the window in which it
/// could have caused it: a stretch from the limit before the fault to the
/// fault (20 ms either side), counted only up to the fault (and one look).
/// Anything else is the software's: a reason no holding causes, a process
/// stopped or hung rather than held, nothing watched.
pub fn blame(
    reason: FaultReason,
    at_ns: Option<u64>,
    watchdog: &Watchdog,
    evidence: &Evidence,
) -> Blame {
    const MARGIN_NS: u64 = 20_000_000;
    let ms = |ns: u64| ns as f64 * 1e-6;
    let facts = evidence.describe();
    let Some((limit_ns, who)) = watchdog.caused_by_holding(reason) else {
        return Blame::Software(format!(
            "`{}` is not a fault the machine causes by holding a process off its CPU ({facts})",
            reason.name()
        ));
    };
    let need = limit_ns.saturating_sub(LOOK_EVERY.as_nanos() as u64);
    let look_ns = LOOK_EVERY.as_nanos() as u64;
    let (from, to, upto) = match at_ns {
        Some(t) => (
            t.saturating_sub(limit_ns + MARGIN_NS),
            t.saturating_add(MARGIN_NS),
            t.saturating_add(look_ns),
        ),
        None => (0, u64::MAX, u64::MAX),
    };
    let mut nearest = Vec::new();
    for &whom in who {
        let Some(h) = evidence.of(whom) else { continue };
        // Held time after the fault did not cause it.
        let before = h
            .stretches
            .iter()
            .filter(|s| s.start_ns <= to && s.end_ns >= from)
            .map(|s| Stretch {
                held_ns: s.held_ns.min(upto.saturating_sub(s.start_ns)),
                ..*s
            })
            .max_by_key(|s| s.held_ns);
        match before {
            Some(s) if s.held_ns >= need => {
                return Blame::Machine(format!(
                    "the machine held {} off its CPU (runnable, not running) for {:.1} ms in a row{}, at least the {:.0} ms after which the watchdog faults `{}` ({facts})",
                    whom.name(),
                    ms(s.held_ns),
                    if at_ns.is_some() { " up to the fault" } else { "" },
                    ms(limit_ns),
                    reason.name()
                ));
            }
            s => nearest.push(format!(
                "{} {:.1} ms",
                whom.name(),
                ms(s.map_or(0, |s| s.held_ns))
            )),
        }
    }
    let seen = if nearest.is_empty() {
        "nothing was watched that could show it".to_string()
    } else {
        format!(
            "{}held off its CPU in a row at most: {}",
            if at_ns.is_some() {
                "near the fault, "
            } else {
                ""
            },
            nearest.join(", ")
        )
    };
    Blame::Software(format!(
        "the machine does not explain `{}` (it needs {:.0} ms held off in a row): {seen} ({facts})",
        reason.name(),
        ms(limit_ns)
    ))
}

/// Looks at threads every [`LOOK_EVERY`] on a thread of its own until
/// [`Watch::stop`].
pub struct Watch {
    stop: Arc<AtomicBool>,
    looker: Option<JoinHandle<Vec<Vec<Look>>>>,
}

impl Watch {
    /// Starts looking at each `(pid, tid)`, from a thread on `cpu` (the
    /// client's core: the one whose time it may take) at SCHED_FIFO
    /// priority 1 where permitted (above every normally scheduled task, so
    /// it keeps looking on a loaded machine; below any real-time one).
    pub fn start(threads: Vec<(u32, u32)>, cpu: usize) -> Watch {
        let stop = Arc::new(AtomicBool::new(false));
        let done = stop.clone();
        let looker = std::thread::Builder::new()
            .name("rtik-watch".into())
            .spawn(move || {
                crate::scenario::pin(cpu);
                let param = libc::sched_param { sched_priority: 1 };
                // SAFETY: sets this thread's own policy; refused, it stays.
                unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
                let cpus: Vec<Vec<usize>> =
                    threads.iter().map(|&(_, t)| procfs::affinity(t)).collect();
                let mut looks: Vec<Vec<Look>> = vec![Vec::new(); threads.len()];
                let every = LOOK_EVERY.as_nanos() as u64;
                let mut next = rtik_shared_types::monotonic_ns();
                while !done.load(Ordering::Relaxed) {
                    let steal = procfs::steal_ns_per_cpu();
                    let t_ns = rtik_shared_types::monotonic_ns();
                    for (i, &(pid, tid)) in threads.iter().enumerate() {
                        let (Some((run_ns, wait_ns)), Some(state), Some(slept)) = (
                            procfs::schedstat(pid, tid),
                            procfs::thread_state(pid, tid),
                            procfs::voluntary_switches(pid, tid),
                        ) else {
                            continue;
                        };
                        let steal_ns = cpus[i]
                            .iter()
                            .filter_map(|&c| steal.get(c).copied().flatten())
                            .min()
                            .unwrap_or(0);
                        looks[i].push(Look {
                            t_ns,
                            run_ns,
                            wait_ns,
                            state,
                            slept,
                            steal_ns,
                        });
                    }
                    next += every;
                    let now = rtik_shared_types::monotonic_ns();
                    if next > now {
                        std::thread::sleep(Duration::from_nanos(next - now));
                    } else {
                        next = now;
                    }
                }
                looks
            })
            .ok();
        Watch { stop, looker }
    }

    /// Stops looking; what the looks show, per thread in the order given
    /// (None where the looker could not be started).
    pub fn stop(mut self) -> Option<Vec<Held>> {
        self.stop.store(true, Ordering::Relaxed);
        let looks = self.looker.take()?.join().ok()?;
        // SAFETY: sysconf has no preconditions.
        let tick_ns = 1_000_000_000 / unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as u64;
        Some(looks.iter().map(|l| Held::from_looks(l, tick_ns)).collect())
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;
    const TICK: u64 = 10 * MS;

    /// Looks every 5 ms from `kinds`: `r` the thread ran (1 ms of its 5),
    /// `w` it waited on a run queue throughout (runnable, no CPU time; the
    /// kernel counts the wait when it runs again), `s` its CPU was stolen
    /// throughout (steal in whole 10 ms ticks), `z` it slept untouched
    /// (neither ran nor waited), `T` it was stopped, `c` it waited and got a
    /// crumb of 0.1 ms (runnable at both looks, as a starved thread is),
    /// `b` it was runnable at both looks and ran 1.5 ms of the 5 (a busy
    /// loop of its own, sleeping between), `p` it was runnable at both
    /// looks, ran 0.4 ms of the 5 and slept five times (a 1 kHz loop seen
    /// awake by chance).
    fn looks(kinds: &str) -> Vec<Look> {
        let mut l = vec![Look {
            t_ns: 0,
            run_ns: 0,
            wait_ns: 0,
            state: 'S',
            slept: 0,
            steal_ns: 0,
        }];
        let mut stolen = 0u64;
        let mut waiting = 0u64;
        for (k, c) in kinds.chars().enumerate() {
            let mut n = *l.last().unwrap();
            n.t_ns = (k as u64 + 1) * 5 * MS;
            n.state = 'S';
            if c != 'w' {
                n.wait_ns += waiting;
                waiting = 0;
            }
            match c {
                'r' => n.run_ns += MS,
                'c' => {
                    n.run_ns += MS / 10;
                    n.wait_ns += 4 * MS;
                    n.state = 'R';
                }
                'b' => {
                    n.run_ns += 3 * MS / 2;
                    n.slept += 1;
                    n.state = 'R';
                }
                'p' => {
                    n.run_ns += 2 * MS / 5;
                    n.slept += 5;
                    n.state = 'R';
                }
                'w' => {
                    waiting += 5 * MS;
                    n.state = 'R';
                }
                's' => stolen += 5 * MS,
                'z' => {}
                'T' => n.state = 'T',
                _ => unreachable!(),
            }
            n.steal_ns = stolen / TICK * TICK;
            l.push(n);
        }
        l
    }

    const WATCHDOG: Watchdog = Watchdog {
        period_ns: MS,
        state_timeout_periods: 50,
        max_state_age_periods: 50,
        max_missed_states: 10,
    };

    fn sim(kinds: &str) -> Evidence {
        Evidence {
            simulator: Some(Held::from_looks(&looks(kinds), TICK)),
            controller: Some(Held::from_looks(
                &looks("rrrrrrrrrrrrrrrrrrrrrrrrrrrrrr"),
                TICK,
            )),
            sim_lateness_max_ns: Some(80 * MS),
            sim_missed_deadlines: Some(70),
            sim_step_max_ns: Some(MS / 2),
        }
    }

    #[test]
    fn waiting_on_a_run_queue_makes_a_stretch_and_running_ends_it() {
        // Runnable from 10 ms (seen from the look at 15) to 30, and from 40
        // (seen at 45) to 50; the kernel counts each wait as it runs again,
        // which holds the interval it ran in too (5 ms at most).
        let h = Held::from_looks(&looks("rrwwwwrrwwr"), TICK);
        assert_eq!(
            h.stretches,
            vec![
                Stretch {
                    start_ns: 15 * MS,
                    end_ns: 35 * MS,
                    held_ns: 20 * MS
                },
                Stretch {
                    start_ns: 45 * MS,
                    end_ns: 55 * MS,
                    held_ns: 10 * MS
                }
            ]
        );
        assert_eq!((h.wait_ns, h.queued_ns), (30 * MS, 20 * MS));
        assert_eq!(h.longest().unwrap().held_ns, 20 * MS);
        assert_eq!(h.looks, 12);
        assert_eq!(h.span_ns, 55 * MS);
        // Crumbs of CPU do not end a starved stretch.
        let h = Held::from_looks(&looks("rrwwcwwcwcwwr"), TICK);
        assert_eq!(h.stretches.len(), 1, "{:?}", h.stretches);
        assert_eq!(h.longest().unwrap().held_ns, 50 * MS);
        // A thread runnable at every look that gets 30% of a CPU is not
        // starved: it runs as a 1 kHz loop needs.
        assert!(Held::from_looks(&looks("rbbbbbbbbbbbbbbbbr"), TICK)
            .stretches
            .is_empty());
        // Nor is a 1 kHz loop that gets 8% of a CPU and happens to be awake
        // at every look: it slept between them, so it was not waiting.
        let h = Held::from_looks(&looks("rpppppppppppppppppppr"), TICK);
        assert!(h.stretches.is_empty(), "{:?}", h.stretches);
        assert_eq!(h.queued_ns, 0);
    }

    #[test]
    fn a_stolen_cpu_holds_a_sleeping_thread_off_across_the_ticks_steal_comes_in() {
        // 60 ms stolen: the steal shows 10 ms every other look.
        let h = Held::from_looks(&looks("rrssssssssssssrr"), TICK);
        assert_eq!(h.stretches.len(), 1, "{:?}", h.stretches);
        // The 60 ms to within a look: the first tick shows 5 ms late.
        let held = h.longest().unwrap().held_ns;
        assert!((55 * MS..=60 * MS).contains(&held), "{held}");
        // A thread that sleeps untouched is not held: no wait, no steal.
        assert!(Held::from_looks(&looks("rzzzzzzzzzzzzr"), TICK)
            .stretches
            .is_empty());
    }

    #[test]
    fn a_stopped_thread_is_not_held_off_even_on_a_stolen_cpu() {
        let mut l = looks("rrTTTTTTTTTTTTTTTTTTTTrr");
        // The hypervisor steals 10 ms in every look meanwhile.
        for (k, x) in l.iter_mut().enumerate() {
            x.steal_ns = k as u64 * 10 * MS;
        }
        let h = Held::from_looks(&l, TICK);
        assert!(h.stretches.iter().all(|s| s.held_ns <= 10 * MS), "{h:?}");
        assert_eq!(h.stopped_ns, 95 * MS);
    }

    #[test]
    fn a_simulator_held_off_past_the_timeout_is_the_machines_fault() {
        // 80 ms on a run queue from 10 ms on; no_state at 60 ms.
        let ev = sim("rrwwwwwwwwwwwwwwwwrr");
        match blame(FaultReason::NoState, Some(60 * MS), &WATCHDOG, &ev) {
            Blame::Machine(why) => assert!(
                why.contains("held the simulator off its CPU (runnable, not running) for 50.0 ms")
                    && why.contains("50 ms after which the watchdog faults `no_state`")
                    && why.contains("run-queue wait 80.0 ms over the run")
                    && why.contains("wake-ups up to 80.0 ms late"),
                "{why}"
            ),
            b => panic!("{b:?}"),
        }
        // Seen at some time in the run, the same.
        assert!(matches!(
            blame(FaultReason::NoState, None, &WATCHDOG, &ev),
            Blame::Machine(_)
        ));
        // delayed and dropped too; dropped needs only 11 periods.
        assert!(matches!(
            blame(FaultReason::Delayed, Some(90 * MS), &WATCHDOG, &ev),
            Blame::Machine(_)
        ));
        let short = sim("rrwwwrrrr");
        assert!(matches!(
            blame(FaultReason::Dropped, Some(25 * MS), &WATCHDOG, &short),
            Blame::Machine(_)
        ));
        assert!(matches!(
            blame(FaultReason::NoState, Some(25 * MS), &WATCHDOG, &short),
            Blame::Software(_)
        ));
    }

    #[test]
    fn held_off_too_briefly_far_from_the_fault_or_by_the_wrong_process_is_the_softwares() {
        // 40 ms held: under the 50 ms timeout (less one look).
        let ev = sim("rrwwwwwwwwrrrrrrrrr");
        match blame(FaultReason::NoState, Some(60 * MS), &WATCHDOG, &ev) {
            Blame::Software(why) => assert!(
                why.contains("does not explain `no_state` (it needs 50 ms held off in a row)")
                    && why.contains("the simulator 40.0 ms"),
                "{why}"
            ),
            b => panic!("{b:?}"),
        }
        // 45 ms is within a look of it.
        assert!(matches!(
            blame(
                FaultReason::NoState,
                Some(60 * MS),
                &WATCHDOG,
                &sim("rrwwwwwwwwwrrrr")
            ),
            Blame::Machine(_)
        ));
        // Held 80 ms from 15 ms on, but a no_state at 40 ms began before
        // that: only the 30 ms to a look after the fault count.
        assert!(matches!(
            blame(FaultReason::NoState, Some(40 * MS), &WATCHDOG, &ev),
            Blame::Software(_)
        ));
        // Held 80 ms, but the fault came a second later.
        let ev = sim("rrwwwwwwwwwwwwwwwwrr");
        assert!(matches!(
            blame(FaultReason::NoState, Some(1_000 * MS), &WATCHDOG, &ev),
            Blame::Software(_)
        ));
        // A stall is the controller's loop's own: the simulator's holding
        // does not explain it.
        assert!(matches!(
            blame(FaultReason::Stall, Some(60 * MS), &WATCHDOG, &ev),
            Blame::Software(_)
        ));
        let looped = Evidence {
            controller: ev.simulator.clone(),
            ..Evidence::default()
        };
        assert!(matches!(
            blame(FaultReason::Stall, Some(60 * MS), &WATCHDOG, &looped),
            Blame::Machine(_)
        ));
    }

    #[test]
    fn a_stopped_hung_or_lying_simulator_fails_whatever_the_machine_did() {
        // SIGSTOP for 100 ms: not runnable, so not held off.
        let ev = sim("rrTTTTTTTTTTTTTTTTTTTTrr");
        match blame(FaultReason::NoState, Some(60 * MS), &WATCHDOG, &ev) {
            Blame::Software(why) => {
                assert!(why.contains("stopped (not runnable) 95.0 ms"), "{why}")
            }
            b => panic!("{b:?}"),
        }
        // Hung: asleep on a lock, never runnable.
        assert!(matches!(
            blame(
                FaultReason::NoState,
                Some(60 * MS),
                &WATCHDOG,
                &sim("rrzzzzzzzzzzzzzzzzzzzz")
            ),
            Blame::Software(_)
        ));
        // Lies are never the machine's, however starved the simulator was.
        let starved = sim("rrwwwwwwwwwwwwwwwwrr");
        for lie in [
            FaultReason::Frozen,
            FaultReason::StampAhead,
            FaultReason::StampBackwards,
            FaultReason::NonFinite,
            FaultReason::OutOfLimits,
            FaultReason::Diverged,
        ] {
            match blame(lie, Some(60 * MS), &WATCHDOG, &starved) {
                Blame::Software(why) => {
                    assert!(why.contains("is not a fault the machine causes"), "{why}")
                }
                b => panic!("{lie:?}: {b:?}"),
            }
        }
        // Nothing watched: nothing shows the machine did it.
        match blame(FaultReason::NoState, None, &WATCHDOG, &Evidence::default()) {
            Blame::Software(why) => assert!(why.contains("nothing was watched"), "{why}"),
            b => panic!("{b:?}"),
        }
    }

    #[test]
    fn a_watch_looks_at_the_threads_it_is_given() {
        let pid = std::process::id();
        // SAFETY: gettid has no preconditions.
        let tid = unsafe { libc::gettid() } as u32;
        let w = Watch::start(vec![(pid, tid), (pid, u32::MAX)], 0);
        std::thread::sleep(Duration::from_millis(100));
        let held = w.stop().expect("the looker ran");
        assert!(held[0].looks >= 2, "{:?}", held[0]);
        assert_eq!(held[1].looks, 0, "a thread that is not there");
    }
}
