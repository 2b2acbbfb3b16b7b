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
//! Nothing here allocates of its own, locks, blocks or prints: events go
//! into a wait-free ring the main thread drains.

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use rtik_control::{ControlCore, LatencyStats, Schedule, ShellFigures, Tick, WakeUp};
use rtik_shared_types::{monotonic_ns, ControllerPorts, ControllerState, RejectReason};

use super::rt;
use crate::alloc_count::{
    in_transport, own_allocations, pool_high_water, system_calls, transport_allocations,
};
use crate::config::WaitStrategy;

/// Something the loop thread tells the main thread, which reports it.
#[derive(Clone, Copy, Debug)]
pub enum Event {
    State {
        /// The tick's deadline, `CLOCK_MONOTONIC` ns.
        deadline_ns: u64,
        state: ControllerState,
        target: u64,
        /// The command's errors to its target: length units, radians.
        position_error: f64,
        orientation_error: f64,
    },
    Rejected {
        deadline_ns: u64,
        sequence: u64,
        reason: RejectReason,
    },
    Overrun,
}

/// The loop's settings, fixed at start.
#[derive(Clone, Copy, Debug)]
pub struct LoopSettings {
    pub wait: WaitStrategy,
    pub spin_ns: u64,
    /// How long before the deadline `preprocess` runs.
    pub preprocess_lead_ns: u64,
    /// Ticks' first deadline.
    pub start_ns: u64,
    pub period_ns: u64,
    pub status_period_ns: u64,
    /// Stop at this time (else at a signal only).
    pub stop_at_ns: Option<u64>,
    pub rate_hz: f64,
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
    next_status_ns: u64,
    pid: u32,
}

/// What `process` hands to `postprocess`.
struct Processed {
    wake_up: WakeUp,
    changed: bool,
    stopping: bool,
}

impl LoopThread {
    pub fn new(
        node: Node<ipc::Service>,
        ports: ControllerPorts,
        core: ControlCore,
        settings: LoopSettings,
    ) -> LoopThread {
        LoopThread {
            ports,
            _node: node,
            core,
            stats: LatencyStats::default(),
            schedule: Schedule::new(settings.start_ns, settings.period_ns),
            next_status_ns: settings.start_ns,
            settings,
            pid: std::process::id(),
        }
    }

    /// Runs ticks until a signal or the configured duration; returns the
    /// loop's tally.
    pub fn run(&mut self, events: &mut rtrb::Producer<Event>) -> super::Summary {
        loop {
            let wake_up = self.schedule.next();
            self.wait(wake_up.deadline_ns);
            let done = self.process(wake_up, events);
            let stopping = done.stopping;
            self.postprocess(&done, events);
            if stopping {
                break;
            }
            if self.schedule.finish(monotonic_ns()) {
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

    /// Waits for the deadline, with `preprocess` a lead time before it: a
    /// wake-up then, the connection changes, and the usual wait.
    fn wait(&mut self, deadline_ns: u64) {
        let s = self.settings;
        if s.wait != WaitStrategy::Spin {
            rt::sleep_until(deadline_ns.saturating_sub(s.preprocess_lead_ns));
        }
        self.preprocess();
        match s.wait {
            WaitStrategy::Sleep => rt::sleep_until(deadline_ns),
            WaitStrategy::Hybrid => {
                rt::sleep_until(deadline_ns.saturating_sub(s.spin_ns));
                rt::spin_until(deadline_ns);
            }
            WaitStrategy::Spin => rt::spin_until(deadline_ns),
        }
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
    fn process(&mut self, wake_up: WakeUp, events: &mut rtrb::Producer<Event>) -> Processed {
        let woke_ns = monotonic_ns();
        self.stats
            .lateness
            .record(woke_ns.saturating_sub(wake_up.deadline_ns));
        // Every sample, in the order sent: a halt or an override is never
        // skipped (a motion replaced by a newer one counts as superseded).
        while let Ok(Some(sample)) = in_transport(|| self.ports.targets.receive()) {
            let t = *sample.payload();
            drop(sample);
            if let Err(reason) = self.core.offer(&t, 0, woke_ns) {
                let _ = events.push(Event::Rejected {
                    deadline_ns: wake_up.deadline_ns,
                    sequence: t.sequence,
                    reason,
                });
            }
        }
        // The robot driver's joint states (counted and compared with the
        // command; not acted on yet).
        while let Ok(Some(sample)) = in_transport(|| self.ports.joint_states.receive()) {
            let s = *sample.payload();
            drop(sample);
            self.core.offer_state(&s, woke_ns);
        }
        let stopping =
            rt::stop_requested() || self.settings.stop_at_ns.is_some_and(|t| woke_ns >= t);
        let out = self.core.tick(&Tick {
            tick: wake_up.tick,
            deadline_ns: wake_up.deadline_ns,
            stop: stopping,
        });
        let core = &mut self.core;
        let _ = in_transport(|| {
            self.ports.commands.loan_uninit().map(|sample| {
                // Stamped after the loan, as close to the send as it gets.
                let command = *core.stamp_publish(monotonic_ns());
                sample.write_payload(command).send()
            })
        });
        self.stats
            .compute
            .record(monotonic_ns().saturating_sub(woke_ns));
        Processed {
            wake_up,
            changed: out.changed,
            stopping,
        }
    }

    /// Bookkeeping after the publish: events, the Status when due.
    fn postprocess(&mut self, done: &Processed, events: &mut rtrb::Producer<Event>) {
        if done.changed || done.stopping {
            let command = self.core.command();
            let _ = events.push(Event::State {
                deadline_ns: done.wake_up.deadline_ns,
                state: self.core.state(),
                target: command.target_sequence,
                position_error: command.position_error,
                orientation_error: command.orientation_error,
            });
        }
        let now = monotonic_ns();
        if done.changed || done.stopping || now >= self.next_status_ns {
            let shell = ShellFigures {
                pid: self.pid,
                rate_hz: self.settings.rate_hz,
                ticks: self.schedule.ticks() + 1,
                overruns: self.schedule.overruns(),
                loop_allocations: own_allocations(),
                transport_allocations: transport_allocations(),
                system_allocations: system_calls(),
                pool_high_water_bytes: pool_high_water(),
            };
            let status = *self.core.status(now, &shell, &mut self.stats);
            let _ = in_transport(|| {
                self.ports
                    .status
                    .loan_uninit()
                    .map(|l| l.write_payload(status).send())
            });
            // The next multiple of the status period after now.
            let period = self.settings.status_period_ns;
            if self.next_status_ns <= now {
                let behind = (now - self.next_status_ns) / period + 1;
                self.next_status_ns += behind * period;
            }
        }
    }

    /// The last Status sent (for the final summary).
    pub fn last_status(&mut self) -> rtik_shared_types::Status {
        *self.core.peek_status(monotonic_ns())
    }
}
