//! The Zenoh floor under the bridge: a ping-pong of a command-sized payload
//! between two processes, Zenoh peers over TCP, with the bridge's QoS
//! (express, `Block`). Half the round trip is printed as percentiles, the
//! way `rtik-client latency` prints its iceoryx2 baseline.
//!
//! ```sh
//! cargo build --release -p rtik-bridge --example zenoh_pingpong
//! E=target/release/examples/zenoh_pingpong
//! $E echo --listen tcp/127.0.0.1:17700 &
//! $E ping --connect tcp/127.0.0.1:17700 --n 20000
//! ```

use std::time::{Duration, Instant};

use zenoh::handlers::FifoChannel;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

/// A JointCommand's size.
const SIZE: usize = size_of::<rtik_shared_types::JointCommand>();

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: zenoh_pingpong ping|echo [--listen EP] [--connect EP] [--n N]";
    let role = args.get(1).map(String::as_str).unwrap_or_else(|| {
        eprintln!("{usage}");
        std::process::exit(2)
    });
    let flag = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    if let Some(e) = flag("--listen") {
        c.insert_json5("listen/endpoints", &format!("[\"{e}\"]"))
            .unwrap();
    }
    if let Some(e) = flag("--connect") {
        c.insert_json5("connect/endpoints", &format!("[\"{e}\"]"))
            .unwrap();
    }
    let n: usize = flag("--n").and_then(|v| v.parse().ok()).unwrap_or(20_000);
    let s = zenoh::open(c).wait().expect("a Zenoh session");
    let (ping_key, pong_key) = ("rtik-pingpong/ping", "rtik-pingpong/pong");
    let (sub_key, pub_key) = match role {
        "ping" => (pong_key, ping_key),
        "echo" => (ping_key, pong_key),
        _ => {
            eprintln!("{usage}");
            std::process::exit(2)
        }
    };
    let sub = s
        .declare_subscriber(sub_key)
        .with(FifoChannel::new(16))
        .wait()
        .unwrap();
    let publ = s
        .declare_publisher(pub_key)
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .unwrap();
    if role == "echo" {
        while let Ok(sample) = sub.recv() {
            publ.put(sample.payload().to_bytes().into_owned())
                .wait()
                .unwrap();
        }
        return;
    }
    // Ping: wait for the echo's subscription, warm up, then measure.
    let mut buf = vec![0u8; SIZE];
    let t0 = Instant::now();
    loop {
        publ.put(buf.clone()).wait().unwrap();
        if sub
            .recv_timeout(Duration::from_millis(100))
            .unwrap()
            .is_some()
        {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "no echo");
    }
    let mut half = Vec::with_capacity(n);
    for i in 0..(n + 1000) {
        let start = Instant::now();
        buf[..8].copy_from_slice(&(i as u64).to_le_bytes());
        publ.put(buf.clone()).wait().unwrap();
        let _ = sub.recv().unwrap();
        if i >= 1000 {
            half.push(start.elapsed().as_nanos() as f64 / 2.0 / 1000.0);
        }
    }
    half.sort_by(f64::total_cmp);
    let q = |p: f64| half[((half.len() - 1) as f64 * p) as usize];
    println!(
        "zenoh ping-pong, {SIZE}-byte payload, one way (half the round trip), n = {n}: p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} us",
        q(0.5),
        q(0.99),
        q(0.999),
        half[half.len() - 1]
    );
}
