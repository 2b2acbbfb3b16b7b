//! `rtik-controller loop-timing`: the loop's wake-up lateness and compute
//! time at each rate, beside `cyclictest` (rt-tests) at the same interval on
//! the same core in the same run, printed as ratios.
//!
//! For each rate: first cyclictest alone for the duration, then the real
//! controller loop (its own instance) for the duration while a feeder thread
//! on another core streams a circular target at 100 Hz over iceoryx2, so
//! every tick does real IK work.

use std::process::{Command, ExitCode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use rtik_control::Nanos;
use rtik_controller::config::{RunConfig, Source, Sources, WaitStrategy};
use rtik_controller::runtime::{self, rt};
use rtik_shared_types::{monotonic_ns, node, ClientPorts, Percentiles, Target};

#[derive(clap::Args)]
pub struct Args {
    /// Seconds per measurement (each rate runs cyclictest, then the loop).
    #[arg(long, default_value_t = 30.0)]
    duration: f64,
    /// Loop rates to measure, Hz.
    #[arg(long, value_delimiter = ',', default_value = "1000,10000")]
    rates: Vec<f64>,
    /// Core for the loop thread (and cyclictest's thread).
    #[arg(long, default_value_t = 1)]
    cpu: usize,
    /// Core for the target feeder.
    #[arg(long, default_value_t = 0)]
    feeder_cpu: usize,
    /// How the loop thread waits for each deadline.
    #[arg(long, value_enum, default_value_t = RunConfig::default().wait)]
    wait: WaitStrategy,
    /// SCHED_FIFO priority for both the loop and cyclictest (0: normal).
    #[arg(long, default_value_t = 0)]
    priority: i32,
    /// One JSON object per rate on stdout.
    #[arg(long)]
    json: bool,
}

/// Percentiles (ns) from cyclictest's `-h` histogram (1 us buckets).
fn cyclictest(rate: f64, args: &Args) -> Result<(Percentiles, u64), String> {
    let interval_us = (1e6 / rate).round() as u64;
    let hist_us = 20_000;
    let mut cmd = Command::new("cyclictest");
    cmd.args(["-m", "-q", "-t1", "-a"])
        .arg(args.cpu.to_string())
        .arg(format!("-i{interval_us}"))
        .arg(format!("-h{hist_us}"))
        .arg(format!("--duration={}", args.duration.ceil() as u64));
    if args.priority > 0 {
        cmd.arg(format!("-p{}", args.priority));
    }
    let out = cmd.output().map_err(|e| {
        format!("cannot run cyclictest ({e}): install it with `apt-get install -y rt-tests`")
    })?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut buckets: Vec<(u64, u64)> = Vec::new();
    let (mut overflows, mut max_us) = (0u64, 0u64);
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# Histogram Overflows:") {
            overflows = rest.trim().parse().unwrap_or(0);
        } else if let Some(rest) = line.strip_prefix("# Max Latencies:") {
            max_us = rest.trim().parse().unwrap_or(0);
        } else if !line.starts_with('#') {
            let mut f = line.split_whitespace();
            if let (Some(v), Some(c)) = (f.next(), f.next()) {
                if let (Ok(v), Ok(c)) = (v.parse::<u64>(), c.parse::<u64>()) {
                    buckets.push((v, c));
                }
            }
        }
    }
    let total: u64 = buckets.iter().map(|b| b.1).sum::<u64>() + overflows;
    if total == 0 {
        return Err(format!(
            "cyclictest printed no histogram (exit {:?}): {}",
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let at = |q: f64| {
        let want = ((q * total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for &(v, c) in &buckets {
            seen += c;
            if seen >= want {
                return Nanos::from_micros(v).as_nanos();
            }
        }
        Nanos::from_micros(max_us).as_nanos() // in the overflow
    };
    Ok((
        Percentiles {
            p50_ns: at(0.5),
            p99_ns: at(0.99),
            p999_ns: at(0.999),
            max_ns: Nanos::from_micros(max_us).as_nanos(),
        },
        total,
    ))
}

/// Streams a circle (radius 10 around (20, 0, 30), 0.5 Hz) at 100 Hz.
fn feeder(instance: String, cpu: usize, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        core_affinity::set_for_current(core_affinity::CoreId { id: cpu });
        let node = node(None).expect("feeder node");
        let ports = ClientPorts::open(&node, &instance).expect("feeder ports");
        let t0 = rt::now();
        let mut seq = 0;
        while !stop.load(Ordering::Relaxed) {
            seq += 1;
            let t = (rt::now() - t0).as_secs_f64();
            let a = std::f64::consts::TAU * 0.5 * t;
            let p = [20.0 + 10.0 * a.cos(), 10.0 * a.sin(), 30.0];
            let _ = ports
                .targets
                .send_copy(Target::position(seq, monotonic_ns(), p));
            std::thread::sleep(Duration::from_millis(10));
        }
    })
}

/// A percentile (ns on the wire), in us.
fn us(ns: u64) -> f64 {
    Nanos::from_nanos(ns).as_micros_f64()
}

fn ratio(a: u64, b: u64) -> String {
    if b == 0 {
        "-".into()
    } else {
        format!("{:.2}", a as f64 / b as f64)
    }
}

pub fn run(args: Args) -> Result<ExitCode, String> {
    // Every flag checked before the first measurement, naming the flag.
    let cores = rtik_controller::config::allowed_cores();
    for (flag, cpu) in [("--cpu", args.cpu), ("--feeder-cpu", args.feeder_cpu)] {
        if !cores.contains(&cpu) {
            return Err(format!(
                "{flag} {cpu}: not a core this process may run on ({}): choose one of them",
                cores
                    .iter()
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    if let Some(r) = args
        .rates
        .iter()
        .find(|r| !(r.is_finite() && (1.0..=100_000.0).contains(*r)))
    {
        return Err(format!("--rates {r}: each rate must be 1 to 100000 Hz"));
    }
    if !(args.duration.is_finite() && args.duration > 0.0 && args.duration <= 3600.0) {
        return Err(format!(
            "--duration {}: must be above 0 and at most 3600 s",
            args.duration
        ));
    }
    for &rate in &args.rates {
        let (floor, samples) = cyclictest(rate, &args)?;
        let instance = format!("timing-{}-{}", std::process::id(), rate as u64);
        let cfg = RunConfig {
            instance: instance.clone(),
            rate_hz: rate,
            cpu: Some(args.cpu),
            wait: args.wait,
            spin_us: (50.0f64).min(0.5e6 / rate),
            priority: args.priority,
            duration_s: Some(args.duration),
            start: rtik_controller::config::StartPosture::Ready,
            quiet: true,
            sources: Sources::all(Source::Program("loop-timing".into())),
            ..RunConfig::default()
        };
        cfg.check().map_err(|e| e.to_string())?;
        let stop = Arc::new(AtomicBool::new(false));
        let feed = feeder(instance, args.feeder_cpu, Arc::clone(&stop));
        let summary = runtime::run(
            cfg,
            rtik_kinematics::Model::seed_arm(),
            &mut runtime::Silent,
        )
        .map_err(|e| e.to_string());
        stop.store(true, Ordering::Relaxed);
        let _ = feed.join();
        let summary = summary?;
        let s = summary.status.unwrap_or_default();
        if args.json {
            let p = |p: &Percentiles| serde_json::json!({"p50_ns": p.p50_ns, "p99_ns": p.p99_ns, "p999_ns": p.p999_ns, "max_ns": p.max_ns});
            println!(
                "{}",
                serde_json::json!({
                    "rate_hz": rate, "duration_s": args.duration, "cpu": args.cpu, "wait": args.wait,
                    "priority": args.priority, "ticks": summary.ticks, "overruns": summary.overruns,
                    "lateness": p(&s.lateness), "compute": p(&s.compute), "cyclictest": p(&floor),
                    "cyclictest_samples": samples,
                    "loop_allocations": summary.own_allocations,
                    "transport_allocations": summary.transport_allocations,
                })
            );
            continue;
        }
        println!(
            "\nloop timing at {rate} Hz, {} s each, loop and cyclictest on cpu {}, wait {}, {}",
            args.duration,
            args.cpu,
            args.wait,
            if args.priority > 0 {
                format!("SCHED_FIFO {}", args.priority)
            } else {
                "SCHED_OTHER".into()
            }
        );
        println!(
            "{:<28} {:>10} {:>10} {:>10} {:>10}",
            "(us)", "p50", "p99", "p99.9", "max"
        );
        let row = |name: &str, p: &Percentiles| {
            println!(
                "{:<28} {:>10.1} {:>10.1} {:>10.1} {:>10.1}",
                name,
                us(p.p50_ns),
                us(p.p99_ns),
                us(p.p999_ns),
                us(p.max_ns)
            )
        };
        row(&format!("cyclictest ({samples} wake-ups)"), &floor);
        row(
            &format!("rtik lateness ({} ticks)", summary.ticks),
            &s.lateness,
        );
        println!(
            "{:<28} {:>10} {:>10} {:>10} {:>10}",
            "ratio rtik / cyclictest",
            ratio(s.lateness.p50_ns, floor.p50_ns),
            ratio(s.lateness.p99_ns, floor.p99_ns),
            ratio(s.lateness.p999_ns, floor.p999_ns),
            ratio(s.lateness.max_ns, floor.max_ns)
        );
        row("rtik compute (wake->publish)", &s.compute);
        println!(
            "overruns: {} of {} ticks; loop-thread allocations: {} own, {} in iceoryx2",
            summary.overruns, summary.ticks, summary.own_allocations, summary.transport_allocations
        );
    }
    Ok(ExitCode::SUCCESS)
}
