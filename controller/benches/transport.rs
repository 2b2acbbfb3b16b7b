//! What a client connecting or leaving costs the controller's tick, and how
//! much of it `update_connections` before the tick moves out of it.
//!
//! iceoryx2 updates a port's connections inside the next `receive` or
//! `loan` after a peer appears or goes (mapping or unmapping its shared
//! memory), on the thread that calls it: for the controller, the loop
//! thread. This bench times the transport part of a tick (drain the target
//! subscriber, loan and send one command) on the real ports of an instance
//! of its own (`ControllerPorts`, as the controller opens them): steady
//! ticks, the first tick after a client (`ClientPorts`, as `rtik-client`
//! opens them) appeared, and the first tick after it went. Each of the two
//! connection cases is measured twice, alternating: as the loop ran before
//! the phase split (the tick pays for the change), and as it runs now
//! (`update_connections` on every port first, timed separately, as the
//! loop does in the spin window before its deadline). It also counts the
//! allocations inside iceoryx2 and the calls into the system allocator (the
//! bench thread is served by the controller's pool).
//!
//! `taskset -c 1 cargo bench -p rtik-controller --bench transport`

use std::sync::mpsc;
use std::time::Instant;

use hdrhistogram::Histogram;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use rtik_controller::alloc_count::{
    in_transport, pool_high_water, system_calls, transport_allocations, watch_this_thread,
    CountingAllocator,
};
use rtik_shared_types::{node, ClientPorts, ControllerPorts, JointCommand, Target};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

const CYCLES: usize = 300;
const STEADY_PER_CYCLE: usize = 20;

enum Peer {
    Come,
    Go,
    End,
}

struct Case {
    name: &'static str,
    h: Histogram<u64>,
    allocations: u64,
}

impl Case {
    fn new(name: &'static str) -> Case {
        Case {
            name,
            h: Histogram::new_with_bounds(1, 10_000_000_000, 3).unwrap(),
            allocations: 0,
        }
    }

    fn add(&mut self, (ns, allocations): (u64, u64)) {
        self.h.record(ns.max(1)).unwrap();
        self.allocations += allocations;
    }

    fn row(&self) {
        let us = |q: f64| self.h.value_at_quantile(q) as f64 / 1e3;
        println!(
            "{:<44} n {:>6}  p50 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  max {:>8.2} us   allocations/tick {:.1}",
            self.name,
            self.h.len(),
            us(0.5),
            us(0.99),
            us(0.999),
            self.h.max() as f64 / 1e3,
            self.allocations as f64 / self.h.len() as f64
        );
    }
}

fn main() {
    set_log_level(LogLevel::Error);
    let instance = format!("rtik-bench-transport-{}", std::process::id());
    let controller = node(None).expect("node");
    let ports = ControllerPorts::open(&controller, &instance).expect("controller ports");
    // The clients live on a thread of their own (as another process would),
    // driven over bounded channels allocated here, before the watch.
    let (to_peer, from_bench) = mpsc::sync_channel::<Peer>(1);
    let (to_bench, from_peer) = mpsc::sync_channel::<()>(1);
    let name = instance.clone();
    let peer = std::thread::spawn(move || {
        // The client alive now, if any (held, then dropped on `Go`).
        let mut _alive = None;
        while let Ok(what) = from_bench.recv() {
            match what {
                Peer::Come => {
                    let n = node(None).expect("peer node");
                    let client = ClientPorts::open(&n, &name).expect("client ports");
                    client
                        .targets
                        .send_copy(Target::position(1, 0, [0.0; 3]))
                        .unwrap();
                    _alive = Some((client, n));
                }
                Peer::Go => _alive = None,
                Peer::End => break,
            }
            to_bench.send(()).unwrap();
        }
    });
    let timed = |f: &dyn Fn()| {
        let a0 = transport_allocations();
        let t0 = Instant::now();
        f();
        (t0.elapsed().as_nanos() as u64, transport_allocations() - a0)
    };
    // The transport part of one tick.
    let tick = || {
        timed(&|| {
            while let Ok(Some(_)) = in_transport(|| ports.targets.receive()) {}
            let _ = in_transport(|| {
                ports
                    .commands
                    .loan_uninit()
                    .map(|s| s.write_payload(JointCommand::default()).send())
            });
        })
    };
    let update = || {
        timed(&|| {
            let _ = in_transport(|| {
                (
                    ports.targets.update_connections(),
                    ports.commands.update_connections(),
                    ports.status.update_connections(),
                )
            });
        })
    };
    let mut steady = Case::new("steady");
    let mut joined = Case::new("first tick after a client came");
    let mut left = Case::new("first tick after it went");
    let mut joined_split = Case::new("  the same after update_connections");
    let mut left_split = Case::new("  the same after update_connections ");
    let mut update_joined = Case::new("  update_connections itself (came)");
    let mut update_left = Case::new("  update_connections itself (went)");
    // Watched from here: the histograms above are allocated already.
    watch_this_thread();
    for _ in 0..50 {
        tick(); // warm up
    }
    for cycle in 0..CYCLES {
        for _ in 0..STEADY_PER_CYCLE {
            steady.add(tick());
        }
        let split = cycle % 2 == 1;
        // A client appears (on a thread of its own, as another process
        // would be), with the ports rtik-client opens ...
        to_peer.send(Peer::Come).unwrap();
        from_peer.recv().unwrap();
        if split {
            update_joined.add(update());
            joined_split.add(tick());
        } else {
            joined.add(tick());
        }
        // ... and goes.
        to_peer.send(Peer::Go).unwrap();
        from_peer.recv().unwrap();
        if split {
            update_left.add(update());
            left_split.add(tick());
        } else {
            left.add(tick());
        }
    }
    let system = system_calls();
    to_peer.send(Peer::End).unwrap();
    peer.join().unwrap();
    println!(
        "transport part of a tick (drain targets, loan + send a command), instance `{instance}`:"
    );
    for case in [
        &steady,
        &joined,
        &joined_split,
        &update_joined,
        &left,
        &left_split,
        &update_left,
    ] {
        case.row();
    }
    let p50 = |c: &Case| c.h.value_at_quantile(0.5) as f64;
    println!(
        "came / steady p50 = {:.1}x, {:.1}x after update_connections; went / steady p50 = {:.1}x, {:.1}x after update_connections",
        p50(&joined) / p50(&steady).max(1.0),
        p50(&joined_split) / p50(&steady).max(1.0),
        p50(&left) / p50(&steady).max(1.0),
        p50(&left_split) / p50(&steady).max(1.0),
    );
    println!(
        "the ticking thread: {} system-allocator calls after start, pool high-water {} bytes",
        system,
        pool_high_water()
    );
}
