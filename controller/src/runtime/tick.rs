//! The loop thread: its ports, the control core and the tick in phases.
//!
//! - `preprocess` (a lead time before the deadline: the loop wakes, works,
//!   and sleeps again to the deadline): iceoryx2 `update_connections` on the
//!   target subscriber and the command publisher, so a client that came or
//!   went while the loop slept is connected before the deadline, not inside
//!   the next `receive` or `loan`.
//! - `process` (the timed window, wake to publish): drain targets, offer
//!   each in order, tick the core, publish the command.
//! - `postprocess`: the Status when due (its publisher takes connection
//!   changes as it sends) and events for the main thread. Changes that come
//!   during a tick are taken by the next tick's `preprocess`.
//!
//! With `clock = robot` the wait is for the driver's `joint_state_ready`
//! event instead of a deadline (at most two periods; without a state the
//! loop ticks on its own at its rate, so the watchdog sees the silence and
//! a fault still brakes in real time). The event only wakes the loop: a
//! tick needs a new joint state stamped about a period after the last
//! tick's, within the wall clock's share ([`RobotClock`]), so an extra
//! notifier cannot speed the arm up; other wake-ups are counted and their
//! states wait for the next tick. The tick's deadline is the newest state's
//! `stamp_ns`: lateness is measured from it.
//!
//! Nothing here allocates of its own, locks, blocks or prints: events go
//! into a wait-free ring the main thread drains. (The one exception is
//! iceoryx2's `Listener::timed_wait`, in the robot clock's wait, not its
//! tick: it takes an uncontended mutex of the listener's own.)

use iceoryx2::port::listener::Listener;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use rtik_control::{
    ControlCore, LatencyStats, Nanos, RobotClock, Schedule, ShellFigures, Tick, WakeUp,
};
use rtik_shared_types::{
    Clock, ControllerPorts, ControllerState, Intake, JointState, RejectReason, JOINT_STATE_QOS,
};

use super::rt;
use crate::alloc_count::{
    in_transport, own_allocations, pool_high_water, system_calls, transport_allocations,
};
use crate::config::WaitStrategy;

/// Something the loop thread tells the main thread, which reports it.
#[derive(Clone, Copy, Debug)]
pub enum Event {
    State {
        /// The tick's deadline, on `CLOCK_MONOTONIC`.
        deadline: Nanos,
        state: ControllerState,
        target: u64,
        /// The command's errors to its target: length units, radians.
        position_error: f64,
        orientation_error: f64,
    },
    Rejected {
        deadline: Nanos,
        sequence: u64,
        client_id: u64,
        reason: RejectReason,
    },
    Overrun,
    /// The loop's own stall: no tick for `gap` (longer than the state
    /// timeout); the command went on from where the arm is.
    Stall {
        deadline: Nanos,
        gap: Nanos,
        /// With feedback `state` (then also a fault, reason `stall`).
        feedback: bool,
    },
    /// The watchdog tripped: in `fault`, or (`resynced`) gone on from the
    /// measured posture at once (`auto_resync`). `refused`: the last
    /// malformed joint state's refusal, when one came since the last valid
    /// state (a `no_state` of a driver that sends states of another arm).
    Fault {
        deadline: Nanos,
        reason: rtik_shared_types::FaultReason,
        resynced: bool,
        refused: Option<rtik_control::StateRefusal>,
    },
    /// The first joint state refused of its kind (malformed: another
    /// layout or joint count, no position, a NaN).
    StateRefused {
        deadline: Nanos,
        refusal: rtik_control::StateRefusal,
    },
}

/// The loop's settings, fixed at start.
#[derive(Clone, Copy, Debug)]
pub struct LoopSettings {
    pub wait: WaitStrategy,
    /// Hybrid wait: how long before the deadline the spin starts.
    pub spin: Nanos,
    /// How long before the deadline `preprocess` runs.
    pub preprocess_lead: Nanos,
    /// Ticks' first deadline.
    pub start: Nanos,
    pub period: Nanos,
    pub status_period: Nanos,
    /// Stop at this time (else at a signal only).
    pub stop_at: Option<Nanos>,
    pub rate_hz: f64,
    pub clock: Clock,
}

/// The loop thread's state.
pub struct LoopThread {
    /// The node outlives its ports (it is dropped after them).
    ports: ControllerPorts,
    _node: Node<ipc::Service>,
    core: ControlCore,
    stats: LatencyStats,
    schedule: Schedule,
    settings: LoopSettings,
    next_status: Nanos,
    pid: u32,
    /// `clock = robot`: the driver's `joint_state_ready` event, and the
    /// tally of that loop (ticks, overruns: done later than a period after
    /// the state's stamp).
    ready: Option<Listener<ipc::Service>>,
    robot_ticks: u64,
    robot_overruns: u64,
    /// Faults and stalls already told to the main thread.
    faults_told: u64,
    stalls_told: u64,
    /// Kinds of malformed joint state told (bits of `StateRefusal::kind`).
    refusals_told: u32,
    /// Each tick's targets in their senders' order, halts never lost.
    intake: Intake,
    /// `clock = robot`: which wake-ups are ticks. The joint states taken
    /// since the last tick are held (on the robot clock across wake-ups
    /// that are not ticks) and offered to the core at the next tick.
    robot_clock: RobotClock,
    states: [JointState; JOINT_STATE_QOS.subscriber_buffer],
    held_states: usize,
}

/// What `process` hands to `postprocess`.
struct Processed {
    wake_up: WakeUp,
    changed: bool,
    /// A target was rejected this tick (a Status goes out at once).
    rejected: bool,
    stopping: bool,
}

impl LoopThread {
    pub fn new(
        node: Node<ipc::Service>,
        ports: ControllerPorts,
        core: ControlCore,
        settings: LoopSettings,
        ready: Option<Listener<ipc::Service>>,
    ) -> LoopThread {
        LoopThread {
            ports,
            _node: node,
            core,
            stats: LatencyStats::default(),
            schedule: Schedule::new(settings.start, settings.period),
            next_status: settings.start,
            settings,
            pid: std::process::id(),
            ready,
            robot_ticks: 0,
            robot_overruns: 0,
            faults_told: 0,
            stalls_told: 0,
            refusals_told: 0,
            intake: Intake::default(),
            robot_clock: RobotClock::new(settings.period),
            states: [JointState::default(); JOINT_STATE_QOS.subscriber_buffer],
            held_states: 0,
        }
    }

    /// Runs ticks until a signal or the configured duration; returns the
    /// loop's tally.
    pub fn run(&mut self, events: &mut rtrb::Producer<Event>) -> super::Summary {
        if self.ready.is_some() {
            return self.run_on_robot_clock(events);
        }
        loop {
            let wake_up = self.schedule.next();
            self.wait(wake_up.deadline);
            let woke = rt::now();
            // The joint states first, then the time the core is given: a
            // state is never stamped after the time it is judged at, however
            // long the thread was held off between its wake-up and here.
            self.hold_joint_states();
            let now = rt::now();
            let done = self.process(wake_up, woke, now, events);
            let stopping = done.stopping;
            self.postprocess(&done, events);
            if stopping {
                break;
            }
            if self.schedule.finish(rt::now()) {
                let _ = events.push(Event::Overrun);
            }
        }
        super::Summary {
            ticks: self.schedule.ticks() + 1,
            overruns: self.schedule.overruns(),
            skipped: self.schedule.skipped(),
            own_allocations: own_allocations(),
            transport_allocations: transport_allocations(),
            system_allocations: system_calls(),
            pool_high_water_bytes: pool_high_water(),
            status: None,
        }
    }

    /// `clock = robot`: a new joint state of the driver starts a tick (its
    /// event wakes the loop; see [`RobotClock`] for which wake-ups count).
    fn run_on_robot_clock(&mut self, events: &mut rtrb::Producer<Event>) -> super::Summary {
        let period = self.settings.period;
        let mut last_tick = rt::now();
        let mut last_deadline = Nanos::ZERO;
        loop {
            self.preprocess();
            // Up to two periods after the last tick for the driver's event;
            // then a tick of our own.
            let until = last_tick + period * 2;
            let wait: std::time::Duration = until.saturating_sub(rt::now()).into();
            if let Some(listener) = &self.ready {
                let _ = in_transport(|| listener.timed_wait(|_| {}, wait));
            }
            // As on the own clock: the states first, then the time.
            let newest = self.hold_joint_states();
            let woke = rt::now();
            let silent = woke >= until;
            if !self.robot_clock.admit(woke, newest, silent) && !rt::stop_requested() {
                continue;
            }
            self.offer_held_states(woke);
            // The deadline: the newest state's stamp (never after the
            // wake-up), or, without one, the wake-up itself; never before
            // the last tick's (a state measured before a tick of our own
            // but taken after it), so deadlines only go forward.
            let deadline = newest
                .map_or(woke, |stamp| stamp.min(woke))
                .max(last_deadline + Nanos::from_nanos(1));
            last_deadline = deadline;
            last_tick = woke;
            let wake_up = WakeUp {
                tick: self.robot_ticks,
                deadline,
            };
            let done = self.process(wake_up, woke, woke, events);
            let stopping = done.stopping;
            self.postprocess(&done, events);
            self.robot_ticks += 1;
            if stopping {
                break;
            }
            if rt::now() > deadline + period {
                self.robot_overruns += 1;
                let _ = events.push(Event::Overrun);
            }
        }
        super::Summary {
            ticks: self.robot_ticks,
            overruns: self.robot_overruns,
            skipped: 0,
            own_allocations: own_allocations(),
            transport_allocations: transport_allocations(),
            system_allocations: system_calls(),
            pool_high_water_bytes: pool_high_water(),
            status: None,
        }
    }

    /// Drains the driver's joint states into the held ones (the oldest
    /// make room, as the subscriber's buffer would); the newest stamp held,
    /// if any. Each tick holds them before it takes the time it gives the
    /// core, so no state is judged at a time before its own stamp.
    fn hold_joint_states(&mut self) -> Option<Nanos> {
        let cap = self.states.len();
        while let Ok(Some(sample)) = in_transport(|| self.ports.joint_states.receive()) {
            if self.held_states == cap {
                self.states.copy_within(1.., 0);
                self.held_states -= 1;
            }
            self.states[self.held_states] = *sample.payload();
            self.held_states += 1;
        }
        self.states[..self.held_states]
            .last()
            .map(|s| Nanos::from_nanos(s.stamp_ns))
    }

    /// The held joint states, in order, offered to the core at a tick.
    fn offer_held_states(&mut self, now: Nanos) {
        for i in 0..self.held_states {
            let s = self.states[i];
            self.core.offer_state(&s, now);
        }
        self.held_states = 0;
    }

    fn ticks_and_overruns(&self) -> (u64, u64) {
        if self.ready.is_some() {
            (self.robot_ticks + 1, self.robot_overruns)
        } else {
            (self.schedule.ticks() + 1, self.schedule.overruns())
        }
    }

    /// Waits for the deadline, with `preprocess` a lead time before it: a
    /// wake-up then, the connection changes, and the usual wait.
    fn wait(&mut self, deadline: Nanos) {
        let s = self.settings;
        if s.wait != WaitStrategy::Spin {
            rt::sleep_until(deadline.saturating_sub(s.preprocess_lead));
        }
        self.preprocess();
        rt::wait_until(deadline, s.wait, s.spin);
    }

    /// Connection changes (a client came or went) on the ports the timed
    /// window uses, processed before the deadline instead of inside the
    /// next `receive` or `loan`, and on the model publisher (which sends
    /// only once, so delivers its history to a new client only here). The
    /// status publisher takes its changes when it sends, in `postprocess`.
    fn preprocess(&self) {
        let p = &self.ports;
        let _ = in_transport(|| {
            (
                p.targets.update_connections(),
                p.joint_states.update_connections(),
                p.commands.update_connections(),
                // A new subscriber receives the model from its history here.
                p.model.update_connections(),
            )
        });
    }

    /// The timed window: drain, offer, tick, publish.
    /// `woke`: when the tick woke (its lateness and compute time count
    /// from it); `now`: when the joint states had been taken, the time the
    /// core is given for this tick's inputs.
    fn process(
        &mut self,
        wake_up: WakeUp,
        woke: Nanos,
        now: Nanos,
        events: &mut rtrb::Producer<Event>,
    ) -> Processed {
        self.stats
            .lateness
            .record(woke.saturating_sub(wake_up.deadline));
        // Every sample, in each sender's order: a halt or an override is
        // never skipped (a motion replaced by a newer one counts as
        // superseded), and the copies on `I/halt` stand in for any halt or
        // resume a flood overwrote on `I/target`.
        while let Ok(Some(sample)) = in_transport(|| self.ports.halts.receive()) {
            self.intake.hold(sample.payload());
        }
        let mut rejected = false;
        let core = &mut self.core;
        let mut take = |t: &rtik_shared_types::Target| {
            if let Err(reason) = core.offer(t, now) {
                rejected = true;
                let _ = events.push(Event::Rejected {
                    deadline: wake_up.deadline,
                    sequence: t.sequence,
                    client_id: t.client_id,
                    reason,
                });
            }
        };
        while let Ok(Some(sample)) = in_transport(|| self.ports.targets.receive()) {
            let t = *sample.payload();
            drop(sample);
            self.intake.target(&t, &mut take);
        }
        self.intake.end_tick(&mut take);
        // The robot driver's joint states: counted, compared with the
        // command and, with feedback state, watched (the core's watchdog).
        // On the robot clock they were offered at the wake-up already.
        if self.ready.is_none() {
            self.offer_held_states(now);
        }
        let stopping = rt::stop_requested() || self.settings.stop_at.is_some_and(|t| now >= t);
        let out = self.core.tick(&Tick {
            tick: wake_up.tick,
            deadline: wake_up.deadline,
            wake: now,
            stop: stopping,
        });
        // Not while waiting for the first joint state (feedback state): the
        // first command a driver sees is the posture it measured.
        if out.publish {
            let core = &mut self.core;
            let _ = in_transport(|| {
                self.ports.commands.loan_uninit().map(|sample| {
                    // Stamped after the loan, as close to the send as it gets.
                    let command = *core.stamp_publish(rt::now());
                    sample.write_payload(command).send()
                })
            });
        }
        self.stats.compute.record(rt::now().saturating_sub(woke));
        Processed {
            wake_up,
            changed: out.changed,
            rejected,
            stopping,
        }
    }

    /// Bookkeeping after the publish: events, the Status when due.
    fn postprocess(&mut self, done: &Processed, events: &mut rtrb::Producer<Event>) {
        if done.changed || done.stopping {
            let command = self.core.command();
            let _ = events.push(Event::State {
                deadline: done.wake_up.deadline,
                state: self.core.state(),
                target: command.target_sequence,
                position_error: command.position_error,
                orientation_error: command.orientation_error,
            });
        }
        let stalls = self.core.counters().stalls;
        if stalls > self.stalls_told {
            self.stalls_told = stalls;
            let _ = events.push(Event::Stall {
                deadline: done.wake_up.deadline,
                gap: self.core.last_stall(),
                feedback: self.core.config().feedback.mode == rtik_shared_types::Feedback::State,
            });
        }
        let counters = self.core.counters();
        if let Some(refusal) = self.core.last_state_refusal() {
            let bit = 1 << refusal.kind();
            if self.refusals_told & bit == 0 {
                self.refusals_told |= bit;
                let _ = events.push(Event::StateRefused {
                    deadline: done.wake_up.deadline,
                    refusal,
                });
            }
        }
        let faults = counters.faults;
        if faults > self.faults_told {
            self.faults_told = faults;
            if let Some(reason) = self.core.fault_reason() {
                let refused = self.core.refusal_since_valid();
                let _ = events.push(Event::Fault {
                    deadline: done.wake_up.deadline,
                    reason,
                    resynced: self.core.state() != ControllerState::Fault,
                    refused,
                });
            }
        }
        let now = rt::now();
        if done.changed || done.rejected || done.stopping || now >= self.next_status {
            let (ticks, overruns) = self.ticks_and_overruns();
            let shell = ShellFigures {
                pid: self.pid,
                rate_hz: self.settings.rate_hz,
                ticks,
                overruns,
                loop_allocations: own_allocations(),
                transport_allocations: transport_allocations(),
                system_allocations: system_calls(),
                pool_high_water_bytes: pool_high_water(),
                clock: self.settings.clock,
                targets_lost: self.intake.lost,
                halts_recovered: self.intake.recovered,
                wakeups_ignored: self.robot_clock.ignored(),
            };
            let status = *self.core.status(now, &shell, &mut self.stats);
            let _ = in_transport(|| {
                self.ports
                    .status
                    .loan_uninit()
                    .map(|l| l.write_payload(status).send())
            });
            // The next multiple of the status period after now.
            let period = self.settings.status_period;
            if self.next_status <= now {
                let behind = (now - self.next_status) / period + 1;
                self.next_status += period * behind;
            }
        }
    }

    /// The last Status sent (for the final summary).
    pub fn last_status(&mut self) -> rtik_shared_types::Status {
        *self.core.peek_status(rt::now())
    }
}
