//! The baseline every latency report carries: a raw iceoryx2 ping-pong of
//! the command payload's size between two pinned processes, busy-polling,
//! so the report shows the transport's own floor measured in the same run.

use std::time::Duration;

use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use rtik_shared_types::{monotonic_ns, JointCommand};

use crate::measure::{latency_histogram, record};

/// Payload of the command's size.
#[repr(C)]
#[derive(Clone, Copy, Debug, ZeroCopySend)]
#[type_name("rtik::PingPong")]
pub struct PingPong {
    pub sequence: u64,
    pub send_ns: u64,
    pub pad: [u8; std::mem::size_of::<JointCommand>() - 16],
}

const _: () = assert!(std::mem::size_of::<PingPong>() == std::mem::size_of::<JointCommand>());

/// The last sequence number: tells the echo side to stop.
const STOP: u64 = u64::MAX;

fn node() -> Result<Node<ipc::Service>, String> {
    set_log_level_from_env_or(LogLevel::Error);
    rtik_shared_types::node(None).map_err(|e| format!("ping-pong node: {e}"))
}

type Ports = (
    iceoryx2::port::publisher::Publisher<ipc::Service, PingPong, ()>,
    iceoryx2::port::subscriber::Subscriber<ipc::Service, PingPong, ()>,
);

fn ports(
    node: &Node<ipc::Service>,
    base: &str,
    send: &str,
    receive: &str,
) -> Result<Ports, String> {
    let open = |leaf: &str| {
        let name = format!("{base}/{leaf}");
        let sn: ServiceName = name
            .as_str()
            .try_into()
            .map_err(|e| format!("{name}: {e:?}"))?;
        node.service_builder(&sn)
            .publish_subscribe::<PingPong>()
            .max_publishers(1)
            .max_subscribers(1)
            .subscriber_max_buffer_size(4)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| format!("{name}: {e:?}"))
    };
    let p = open(send)?
        .publisher_builder()
        .create()
        .map_err(|e| format!("{e:?}"))?;
    let s = open(receive)?
        .subscriber_builder()
        .buffer_size(4)
        .create()
        .map_err(|e| format!("{e:?}"))?;
    Ok((p, s))
}

/// The echo side (`rtik-client pingpong-echo`): returns every ping until the
/// stop ping, or after 10 s without one.
pub fn echo(base: &str, cpu: Option<usize>) -> Result<(), String> {
    if let Some(c) = cpu {
        core_affinity::set_for_current(core_affinity::CoreId { id: c });
    }
    let n = node()?;
    let (pong, ping) = ports(&n, base, "pong", "ping")?;
    let mut last = monotonic_ns();
    loop {
        match ping.receive() {
            Ok(Some(s)) => {
                let p = *s.payload();
                let _ = pong.send_copy(p);
                if p.sequence == STOP {
                    return Ok(());
                }
                last = monotonic_ns();
            }
            Ok(None) => std::hint::spin_loop(),
            Err(e) => return Err(format!("{e:?}")),
        }
        if monotonic_ns() - last > 10_000_000_000 {
            return Ok(());
        }
    }
}

/// Runs `rounds` ping-pongs against an echo process started on `echo_cpu`;
/// returns the one-way latency (round trip / 2) histogram.
pub fn measure(base: &str, echo_cpu: usize, rounds: u64) -> Result<Histogram<u64>, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut child = std::process::Command::new(exe)
        .args([
            "pingpong-echo",
            "--service",
            base,
            "--cpu",
            &echo_cpu.to_string(),
        ])
        .spawn()
        .map_err(|e| format!("cannot start the ping-pong echo process: {e}"))?;
    let result = (|| {
        let n = node()?;
        let (ping, pong) = ports(&n, base, "ping", "pong")?;
        let mut h = latency_histogram();
        let pad = [0u8; std::mem::size_of::<JointCommand>() - 16];
        // Wait for the echo side to connect, then measure.
        let t0 = monotonic_ns();
        let mut seq = 0u64;
        let mut warm = 0;
        while warm < 100 {
            seq += 1;
            let _ = ping.send_copy(PingPong {
                sequence: seq,
                send_ns: monotonic_ns(),
                pad,
            });
            let sent = monotonic_ns();
            loop {
                if let Ok(Some(s)) = pong.receive() {
                    if s.sequence == seq {
                        warm += 1;
                        break;
                    }
                }
                if monotonic_ns() - sent > 2_000_000 {
                    break; // not connected yet; ping again
                }
            }
            if monotonic_ns() - t0 > 10_000_000_000 {
                return Err("the ping-pong echo process did not answer within 10 s".into());
            }
        }
        for _ in 0..rounds {
            seq += 1;
            let sent = monotonic_ns();
            let _ = ping.send_copy(PingPong {
                sequence: seq,
                send_ns: sent,
                pad,
            });
            loop {
                match pong.receive() {
                    Ok(Some(s)) if s.sequence == seq => {
                        record(&mut h, (monotonic_ns() - sent) / 2);
                        break;
                    }
                    Ok(_) => std::hint::spin_loop(),
                    Err(e) => return Err(format!("{e:?}")),
                }
                if monotonic_ns() - sent > 1_000_000_000 {
                    return Err("the ping-pong echo process stopped answering".into());
                }
            }
        }
        let _ = ping.send_copy(PingPong {
            sequence: STOP,
            send_ns: 0,
            pad,
        });
        std::thread::sleep(Duration::from_millis(20));
        Ok(h)
    })();
    let _ = child.kill();
    let _ = child.wait();
    result
}
