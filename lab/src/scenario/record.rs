//! `record`: every target, command, status, model and joint state of an
//! instance, with its receive time, into an MCAP file
//! ([`crate::recording`]). An observer: subscribers only, started before
//! or after the controller, until SIGINT/SIGTERM or `--duration`.
//!
//! Nothing is lost silently: commands are numbered by tick, so a gap (this
//! recorder descheduled past its 1024-command buffer) is counted and
//! reported, and the exit code says whether the recording is whole.

use std::path::PathBuf;
use std::time::Duration;

use iceoryx2::prelude::*;
use rtik_shared_types::{
    monotonic_ns, node, open_joint_state_service, open_target_service, ObserverPorts, PortsError,
    JOINT_STATE_QOS, TARGET_QOS,
};

use crate::recording::{Recorder, RecordingError, TOPICS};

/// Flags of `record`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Controller instance.
    #[arg(long, default_value = rtik_shared_types::DEFAULT_INSTANCE)]
    pub instance: String,
    /// The MCAP file to write.
    #[arg(long, default_value = "rtik-recording.mcap")]
    pub file: PathBuf,
    /// Stop after this many seconds (default: at SIGINT or SIGTERM).
    #[arg(long, value_parser = super::seconds)]
    pub duration: Option<f64>,
    /// Core for the recorder's loop.
    #[arg(long)]
    pub cpu: Option<usize>,
}

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{0}")]
    Ports(PortsError),
    #[error("{0}")]
    Recording(RecordingError),
}

impl From<RecordingError> for RecordError {
    fn from(e: RecordingError) -> Self {
        RecordError::Recording(e)
    }
}

/// What a recording holds, and whether it is whole.
#[derive(Clone, Copy, Debug)]
pub struct Recorded {
    pub counts: [u64; 5],
    /// Commands missing by their tick numbers (0: every tick recorded from
    /// the first one seen).
    pub commands_missed: u64,
}

/// Records until stopped; the counts.
pub fn run(args: &Args) -> Result<Recorded, RecordError> {
    rtik_shared_types::stop::install();
    set_log_level_from_env_or(LogLevel::Error);
    let inst = &args.instance;
    let n = node(None).map_err(RecordError::Ports)?;
    let o = ObserverPorts::open(&n, inst).map_err(RecordError::Ports)?;
    let sub_err = |service: String| {
        move |error| RecordError::Ports(PortsError::Subscriber { service, error })
    };
    let targets = open_target_service(&n, inst)
        .map_err(|e| RecordError::Ports(e.into()))?
        .subscriber_builder()
        .buffer_size(TARGET_QOS.subscriber_buffer)
        .create()
        .map_err(sub_err(rtik_shared_types::target_service_name(inst)))?;
    let states = open_joint_state_service(&n, inst)
        .map_err(|e| RecordError::Ports(e.into()))?
        .subscriber_builder()
        .buffer_size(JOINT_STATE_QOS.subscriber_buffer)
        .create()
        .map_err(sub_err(rtik_shared_types::joint_state_service_name(inst)))?;
    if let Some(cpu) = args.cpu {
        super::pin(cpu);
    }
    let mut rec = Recorder::create(&args.file, inst)?;
    println!(
        "recording instance `{inst}` ({}) into {}: SIGINT or SIGTERM to stop",
        TOPICS.join(", "),
        args.file.display()
    );
    let t0 = monotonic_ns();
    let end = args.duration.map(|d| t0 + (d * 1e9) as u64);
    let mut last_tick: Option<u64> = None;
    let mut missed = 0;
    while !rtik_shared_types::stop::requested() && end.is_none_or(|e| monotonic_ns() < e) {
        let mut any = false;
        while let Ok(Some(s)) = o.commands.receive() {
            let c = *s.payload();
            if let Some(last) = last_tick {
                missed += c.tick.saturating_sub(last + 1);
            }
            last_tick = Some(c.tick);
            rec.command(&c, monotonic_ns())?;
            any = true;
        }
        while let Ok(Some(s)) = targets.receive() {
            rec.target(s.payload(), monotonic_ns())?;
            any = true;
        }
        while let Ok(Some(s)) = states.receive() {
            rec.joint_state(s.payload(), monotonic_ns())?;
            any = true;
        }
        while let Ok(Some(s)) = o.status.receive() {
            rec.status(s.payload(), monotonic_ns())?;
            any = true;
        }
        while let Ok(Some(s)) = o.model.receive() {
            rec.model(s.payload(), monotonic_ns())?;
            any = true;
        }
        if !any {
            std::thread::sleep(Duration::from_micros(250));
        }
    }
    let counts = rec.finish()?;
    Ok(Recorded {
        counts,
        commands_missed: missed,
    })
}
