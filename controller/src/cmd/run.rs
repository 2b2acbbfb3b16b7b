//! `rtik-controller run`: the controller process.

use std::process::ExitCode;

use rtik::config::{RunArgs, RunConfig};
use rtik::runtime;

use super::load_model;

pub fn run(args: RunArgs) -> Result<ExitCode, String> {
    let cfg = RunConfig::resolve(&args).map_err(|e| e.to_string())?;
    let model = load_model(cfg.model_path.as_deref())?;
    match runtime::run(cfg, model) {
        Ok(summary) => {
            let s = summary.status.unwrap_or_default();
            println!(
                "stopped after {} ticks: {} overruns, {} deadlines skipped after them; wake-up lateness p50 {} us, p99 {} us, p99.9 {} us, max {} us; compute p50 {} us, p99 {} us, max {} us; loop-thread allocations: {} own, {} in iceoryx2",
                summary.ticks,
                summary.overruns,
                summary.skipped,
                us(s.lateness.p50_ns),
                us(s.lateness.p99_ns),
                us(s.lateness.p999_ns),
                us(s.lateness.max_ns),
                us(s.compute.p50_ns),
                us(s.compute.p99_ns),
                us(s.compute.max_ns),
                summary.own_allocations,
                summary.transport_allocations,
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("rtik-controller: {e}");
            Ok(ExitCode::from(1))
        }
    }
}

fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1000.0)
}
