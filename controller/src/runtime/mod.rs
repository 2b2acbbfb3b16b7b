//! The shell around the control core: a pinned loop thread over iceoryx2
//! and a main thread that reports and keeps house.
//!
//! - [`rt`]: the real-time thread set-up and its clock (every `unsafe` of
//!   the shell).
//! - [`tick`]: the loop thread's tick in phases (`process`: drain, offer,
//!   tick, publish; `postprocess`: status, events, connection changes).
//! - [`housekeeping`]: the main thread's work while the loop runs (events
//!   to the [`Output`], dead nodes removed about once a second).
//! - [`StartError`]: why it could not start; [`Output`]: where reports go
//!   (the library never prints).
//!
//! The loop thread owns its node and ports (iceoryx2's `ipc` ports are not
//! `Send`), sets affinity and priority once at start, and then per tick
//! only reads the clock, drains targets, steps the core and publishes.

mod error;
mod housekeeping;
mod output;
pub mod rt;
pub mod tick;

use std::sync::mpsc;

use iceoryx2::prelude::*;
use rtik_control::{ControlCore, Nanos};
use rtik_kinematics::{JointVector, Model};
use rtik_shared_types::{controller_node_name, node, remove_dead_nodes, ControllerPorts, Status};

pub use error::StartError;
pub use output::{Output, Report, Silent};
pub use tick::Event;

use crate::config::RunConfig;
use tick::{LoopSettings, LoopThread};

/// The longest lead of `preprocess` before a deadline.
const PREPROCESS_LEAD_MAX: Nanos = Nanos::from_micros(300);
/// The longest status period, whatever a hand-built config says.
const STATUS_PERIOD_MAX: Nanos = Nanos::from_secs(10);

/// The loop's final tally, returned when it stops.
#[derive(Clone, Copy, Debug, Default)]
pub struct Summary {
    pub ticks: u64,
    pub overruns: u64,
    /// Deadlines passed over after overruns (no tick, no command).
    pub skipped: u64,
    pub own_allocations: u64,
    pub transport_allocations: u64,
    /// Calls into the system allocator from the loop thread after start.
    pub system_allocations: u64,
    /// The most bytes of the loop thread's pool in use at once.
    pub pool_high_water_bytes: u64,
    pub status: Option<Status>,
}

/// What the loop thread reports once its ports exist.
struct Started {
    warnings: Vec<String>,
    cleaned_dead_nodes: u64,
    /// The first deadline: event times are reported from it.
    start: Nanos,
}

/// Runs the controller until SIGINT/SIGTERM (or the configured duration).
/// Reports the configuration in force, then events, to `out`; returns the
/// summary.
pub fn run(cfg: RunConfig, model: Model, out: &mut dyn Output) -> Result<Summary, StartError> {
    let start = cfg
        .start_posture(&model)
        .map_err(|e| StartError::Config(e.to_string()))?;
    out.report(Report::Config(&cfg.dump(&model)));
    // iceoryx2 talks only about errors unless asked (IOX2_LOG_LEVEL), and
    // through a queue: it logs on the loop thread too, which must not block.
    crate::iox_log::install();
    set_log_level_from_env_or(LogLevel::Error);
    let result = serve(cfg, model, start, out);
    output::report_transport_log(out);
    result
}

fn serve(
    cfg: RunConfig,
    model: Model,
    start: JointVector,
    out: &mut dyn Output,
) -> Result<Summary, StartError> {
    rt::install_signal_handlers();
    let (mut events_tx, events_rx) = rtrb::RingBuffer::<Event>::new(4096);
    let (started_tx, started_rx) = mpsc::channel::<Result<Started, StartError>>();
    let loop_cfg = cfg.clone();
    let handle = std::thread::Builder::new()
        .name("rtik-loop".into())
        .spawn(move || loop_thread(loop_cfg, model, start, &mut events_tx, started_tx))?;
    let t0 = match started_rx.recv() {
        Ok(Ok(s)) => {
            for w in &s.warnings {
                out.report(Report::Warning(w));
            }
            out.report(Report::Serving {
                instance: &cfg.instance,
                cleaned_dead_nodes: s.cleaned_dead_nodes,
            });
            s.start
        }
        Ok(Err(e)) => {
            let _ = handle.join();
            return Err(e);
        }
        Err(_) => {
            let _ = handle.join();
            return Err(StartError::Vanished);
        }
    };
    housekeeping::while_running(&handle, events_rx, t0, out);
    match handle.join() {
        Ok(result) => result,
        Err(_) => Err(StartError::Panicked),
    }
}

/// The loop thread's body: set-up once, then the loop.
fn loop_thread(
    cfg: RunConfig,
    model: Model,
    start: JointVector,
    events: &mut rtrb::Producer<Event>,
    started: mpsc::Sender<Result<Started, StartError>>,
) -> Result<Summary, StartError> {
    // The pool first: the node and ports this thread owns live in it.
    crate::alloc_count::reserve_pool();
    match set_up(&cfg, model, start) {
        Ok((mut lt, s)) => {
            let _ = started.send(Ok(s));
            // ---- the loop: no allocation from the system, no lock, no
            // blocking I/O of our own ----
            crate::alloc_count::watch_this_thread();
            let mut summary = lt.run(events);
            crate::alloc_count::unwatch_this_thread();
            summary.status = Some(lt.last_status());
            Ok(summary)
        }
        Err(e) => {
            let message = e.to_string();
            let _ = started.send(Err(e));
            Err(StartError::Config(message))
        }
    }
}

fn set_up(
    cfg: &RunConfig,
    model: Model,
    start: JointVector,
) -> Result<(LoopThread, Started), StartError> {
    let mut warnings = Vec::new();
    // The limits every command will keep are the core's own; ones it
    // cannot keep are refused before anything is opened.
    let n = model.dof();
    let mut announcement = model.to_wire();
    if cfg.collision {
        if model.collision().is_empty() {
            warnings.push(format!(
                "the model `{}` has no collision shapes: nothing is checked for contact (give it capsules: docs/model-files.md)",
                model.name
            ));
        } else if !model.collision().unread().is_empty() {
            warnings.push(format!(
                "links {} have collision meshes, which rtik does not read: they are not checked for contact (give them capsules: docs/model-files.md)",
                model.collision().unread().join(", ")
            ));
        }
    }
    let mut core = ControlCore::new(model, cfg.core_config(), start);
    if let Some(path) = &cfg.scene {
        let scene = rtik_kinematics::Scene::from_toml_file(path)
            .map_err(|e| StartError::Config(e.to_string()))?;
        core.set_scene(&scene)
            .map_err(|e| StartError::Config(format!("scene file {}: {e}", path.display())))?;
    }
    let limits = *core.smoother().limits();
    limits
        .check(n)
        .map_err(|e| StartError::Config(e.to_string()))?;
    rt::minimal_timer_slack();
    // Affinity and priority: once, here, never per tick.
    if let Some(cpu) = cfg.cpu {
        if let Err(w) = rt::pin_to(cpu) {
            warnings.push(w);
        }
    }
    if cfg.priority > 0 {
        if let Err(w) = rt::fifo_priority(cfg.priority) {
            warnings.push(w);
        }
    }
    // Dead nodes (a crashed controller or client): removed before our node
    // exists, so the operator sees how many were cleaned.
    // Room for the services first: a mapping in a full /dev/shm succeeds,
    // and the first write kills the process (SIGBUS).
    rtik_shared_types::check_shm_room(rtik_shared_types::CONTROLLER_SHM_BYTES, "a controller")?;
    let cleaned = remove_dead_nodes();
    let node = node(Some(&controller_node_name(&cfg.instance)))?;
    let ports = ControllerPorts::open(&node, &cfg.instance)?;
    // The model, once: a client that connects later gets it from the
    // history (the loop's preprocess keeps the publisher's connections up).
    // With the limits every command will keep, so clients can check them.
    announcement.set_command_limits(
        &limits.velocity.as_slice()[..n],
        &limits.acceleration.as_slice()[..n],
        &limits.jerk.as_slice()[..n],
        true,
    );
    ports
        .model
        .send_copy(announcement)
        .map_err(|e| {
            StartError::Transport(format!(
                "cannot publish the model on `{}` ({e:?}): check the room in /dev/shm (df /dev/shm), then retry",
                rtik_shared_types::model_service_name(&cfg.instance)
            ))
        })?;
    if cfg.lock_memory {
        if let Err(w) = rt::lock_memory() {
            warnings.push(w);
        }
    }
    let period = cfg.period();
    let start = rt::now() + period;
    let spin = Nanos::from_micros_f64(cfg.spin_us);
    let settings = LoopSettings {
        wait: cfg.wait,
        spin,
        // Connection changes cost 0.05-0.3 ms (the transport bench): a
        // quarter period ahead, at most 0.3 ms, takes most of them; never
        // inside the hybrid wait's spin window.
        preprocess_lead: (period / 4).min(PREPROCESS_LEAD_MAX).max(spin),
        start,
        period,
        // At least every 10 s, whatever a hand-built config says.
        status_period: Nanos::from_hz(cfg.status_hz).clamp(Nanos::from_nanos(1), STATUS_PERIOD_MAX),
        stop_at: cfg
            .duration_s
            .map(|d| start.saturating_add(Nanos::from_secs_f64(d))),
        rate_hz: cfg.rate_hz,
        clock: cfg.clock.wire(),
    };
    // The robot's clock: the driver's event after each joint state.
    let ready = if cfg.clock == crate::config::ClockMode::Robot {
        let service = rtik_shared_types::open_joint_state_ready_service(&node, &cfg.instance)
            .map_err(|e| StartError::Transport(e.to_string()))?;
        Some(service.listener_builder().create().map_err(|e| {
            StartError::Transport(format!(
                "cannot listen on `{}` ({e:?}): another controller with clock = robot may use this instance; stop it or use another --instance",
                rtik_shared_types::joint_state_ready_service_name(&cfg.instance)
            ))
        })?)
    } else {
        None
    };
    let lt = LoopThread::new(node, ports, core, settings, ready);
    Ok((
        lt,
        Started {
            warnings,
            cleaned_dead_nodes: cleaned,
            start,
        },
    ))
}
