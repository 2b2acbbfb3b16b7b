//! What a client connecting or leaving costs the controller's tick.
//!
//! iceoryx2 updates a port's connections inside the next `receive` or
//! `loan` after a peer appears or goes (mapping or unmapping its shared
//! memory), on the thread that calls it: for the controller, the loop
//! thread. This bench times the transport part of a tick (drain the target
//! subscriber, loan and send one command) in three cases, on the real
//! services of an instance of its own: steady ticks, the first tick after a
//! client (a node with a target publisher and a command subscriber, as
//! `rtik-client` has) appeared, and the first tick after it went. It also
//! counts the allocations those ticks make inside iceoryx2.
//!
//! `taskset -c 1 cargo bench -p rtik-controller --bench transport`

use std::time::Instant;

use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use rtik::alloc_count::{
    in_transport, transport_allocations, watch_this_thread, CountingAllocator,
};
use rtik_shared_types::{open_command_service, open_target_service, COMMAND_QOS, TARGET_QOS};
use rtik_shared_types::{JointCommand, Target};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

const CYCLES: usize = 300;
const STEADY_PER_CYCLE: usize = 20;

fn main() {
    set_log_level(LogLevel::Error);
    let instance = format!("rtik-bench-transport-{}", std::process::id());
    let node = NodeBuilder::new().create::<ipc::Service>().expect("node");
    let targets = open_target_service(&node, &instance)
        .expect("target service")
        .subscriber_builder()
        .buffer_size(TARGET_QOS.subscriber_buffer)
        .create()
        .expect("target subscriber");
    let commands = open_command_service(&node, &instance)
        .expect("command service")
        .publisher_builder()
        .max_loaned_samples(2)
        .create()
        .expect("command publisher");
    watch_this_thread();
    // The transport part of one tick; returns (ns, allocations inside iceoryx2).
    let tick = || {
        let a0 = transport_allocations();
        let t0 = Instant::now();
        while let Ok(Some(_)) = in_transport(|| targets.receive()) {}
        let _ = in_transport(|| {
            commands
                .loan_uninit()
                .map(|s| s.write_payload(JointCommand::default()).send())
        });
        (t0.elapsed().as_nanos() as u64, transport_allocations() - a0)
    };
    let new_hist = || Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).unwrap();
    let (mut steady, mut joined, mut left) = (new_hist(), new_hist(), new_hist());
    let (mut steady_allocs, mut joined_allocs, mut left_allocs) = (0u64, 0u64, 0u64);
    for _ in 0..50 {
        tick(); // warm up
    }
    for _ in 0..CYCLES {
        for _ in 0..STEADY_PER_CYCLE {
            let (ns, a) = tick();
            steady.record(ns.max(1)).unwrap();
            steady_allocs += a;
        }
        // A client appears: its own node, a target publisher, a command subscriber.
        let peer = NodeBuilder::new()
            .create::<ipc::Service>()
            .expect("peer node");
        let publisher = open_target_service(&peer, &instance)
            .unwrap()
            .publisher_builder()
            .create()
            .unwrap();
        let subscriber = open_command_service(&peer, &instance)
            .unwrap()
            .subscriber_builder()
            .buffer_size(COMMAND_QOS.subscriber_buffer)
            .create()
            .unwrap();
        publisher
            .send_copy(Target::position(1, 0, [0.0; 3]))
            .unwrap();
        let (ns, a) = tick();
        joined.record(ns.max(1)).unwrap();
        joined_allocs += a;
        // ... and goes.
        drop((subscriber, publisher, peer));
        let (ns, a) = tick();
        left.record(ns.max(1)).unwrap();
        left_allocs += a;
    }
    let row = |name: &str, h: &Histogram<u64>, allocs: u64| {
        let us = |q: f64| h.value_at_quantile(q) as f64 / 1e3;
        println!(
            "{name:<28} n {:>6}  p50 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  max {:>8.2} us   allocations/tick {:.1}",
            h.len(),
            us(0.5),
            us(0.99),
            us(0.999),
            h.max() as f64 / 1e3,
            allocs as f64 / h.len() as f64
        );
    };
    println!(
        "transport part of a tick (drain targets, loan + send a command), instance `{instance}`:"
    );
    row("steady", &steady, steady_allocs);
    row("first tick after a client came", &joined, joined_allocs);
    row("first tick after it went", &left, left_allocs);
    println!(
        "joined / steady p50 = {:.1}x, left / steady p50 = {:.1}x",
        joined.value_at_quantile(0.5) as f64 / steady.value_at_quantile(0.5).max(1) as f64,
        left.value_at_quantile(0.5) as f64 / steady.value_at_quantile(0.5).max(1) as f64
    );
}
