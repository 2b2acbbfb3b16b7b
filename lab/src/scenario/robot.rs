//! The robot in the loop: client -> controller -> robot driver (the MuJoCo
//! arm of `sim/`) -> controller, against a controller run with `--feedback
//! state`. Part (a) is the paper's Table I on the seed arm (13 random
//! reachable targets on another arm), part (b) `track`'s circle; both
//! run as those scenarios do (their own reports, limit checks and
//! verdicts), while this one records every command and, as an observer (a
//! subscriber), every joint state the driver publishes. From that: the
//! measured tip (FK of the measured joints) against the circle's reference
//! path, the measured joints against the commanded ones at the same
//! instant, the driver's step timing and torque saturation (the
//! simulator's report, when this scenario started it) and the controller's
//! lateness (its Status). With `--sim` it starts the simulator and a
//! controller itself, once per clock mode (`--clock own|robot|both`).

use std::path::{Path, PathBuf};
use std::time::Duration;

use rtik_shared_types::{Clock, ControllerState, FaultReason, Feedback, Percentiles, Status};
use serde_json::{json, Value};

use super::processes::{io_err, start_robot, usage, RobotProcesses, RunError, STARTUP};
use super::robot_analysis::{joint_errors, sequence_gaps, state_stalls, tip_errors, Setpoints};
use super::{pin, random, table1, track, Common, Cores};
use crate::measure::{latency_histogram, record};
use crate::report::{Report, Verdict};
use crate::scenario::ScenarioError;
use crate::stall::{judge, split, CatchUp, Figure, Judgement, StallLog};
use crate::starved::{blame, Blame, Evidence, Held, Watch, Watchdog};
use rtik_client::{Capture, ClientError, Connection};

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "robot";

/// The default bound on the measured joints' error against the commanded
/// ones (p99 over the undisturbed samples), rad; docs/client.md says why.
pub const JOINT_ERROR_BOUND: f64 = 0.02;
/// The default bound on the measured tip's error against the circle's
/// reference (p99 over the undisturbed samples), on the seed arm, length
/// units (scaled by reach on others); docs/client.md says why.
pub const TIP_ERROR_BOUND: f64 = 1.5;
/// Once a part has ended and the arm has held for [`SETTLE_COMMANDS`]
/// periods, every measured joint within this of the command, rad (as
/// `sim/tests/test_e2e.py`).
pub const SETTLED_BOUND: f64 = 1e-3;
/// Periods the arm holds after each part before the settled error is taken.
const SETTLE_COMMANDS: u64 = 500;

/// The SCHED_FIFO priority of the simulator and of the controller's loop
/// with `--sim`, as a robot's driver and controller run (and as the
/// controller's `--priority` is measured at): above every normally
/// scheduled task, the client's busy-polled receive loop and another
/// user's build among them; below the kernel's own at 99. Refused, each
/// says so and runs normally scheduled.
pub const SIM_PRIORITY: u32 = 80;

/// The watchdog limits `--sim` starts the controller with (its defaults,
/// stated so that a fault can be weighed against them), in periods.
pub const WATCHDOG: Watchdog = Watchdog {
    period_ns: 0,
    state_timeout_periods: 50,
    max_state_age_periods: 50,
    max_missed_states: 10,
};

/// A watchdog fault in a clock mode's run: its reason (from Status), when
/// the first command in fault was published (None: not seen), and the
/// counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Fault {
    reason: FaultReason,
    at_ns: Option<u64>,
    faults: u64,
    fault_commands: usize,
}

/// The first command in fault among `commands`: when it was published.
fn first_fault_ns(commands: &[rtik_shared_types::JointCommand]) -> Option<u64> {
    commands
        .iter()
        .find(|c| c.state == ControllerState::Fault as u32)
        .map(|c| c.publish_ns)
}

/// The core the simulator runs on with `--sim` and no `--sim-cpu`: one of
/// its own, the first of `allowed` that is neither the client's nor the
/// controller's, when there is one (3 or more cores); else the client's,
/// whose receive loop it then preempts at its real-time priority (on 2
/// cores the controller keeps its own).
pub fn sim_core(allowed: &[usize], client: usize, controller: usize) -> usize {
    allowed
        .iter()
        .copied()
        .find(|&c| c != client && c != controller)
        .unwrap_or(client)
}

/// Which clock modes to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Clocks {
    Own,
    Robot,
    Both,
}

impl Clocks {
    fn parse(s: &str) -> Result<Clocks, String> {
        match s {
            "own" => Ok(Clocks::Own),
            "robot" => Ok(Clocks::Robot),
            "both" => Ok(Clocks::Both),
            _ => Err("expected own, robot or both".into()),
        }
    }

    fn list(self) -> Vec<Clock> {
        match self {
            Clocks::Own => vec![Clock::Own],
            Clocks::Robot => vec![Clock::Robot],
            Clocks::Both => vec![Clock::Own, Clock::Robot],
        }
    }
}

/// Flags of `robot`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    /// Start the simulator (sim/rtik_sim.py, on --cpu) and a controller
    /// (`--feedback state`, on --controller-cpu) on instance
    /// `<instance>-<clock>`, once per clock mode; without it, use the
    /// controller (run with --feedback state) and robot driver serving
    /// --instance.
    #[arg(long)]
    pub sim: bool,
    /// own, robot or both (both needs --sim: the controller runs twice)
    /// [default: both with --sim, else the controller's own mode].
    #[arg(long, value_parser = Clocks::parse)]
    pub clock: Option<Clocks>,
    /// With --sim: the arm, `seed` or a URDF file (as both the
    /// controller's --model and the simulator's).
    #[arg(long, default_value = "seed")]
    pub model: String,
    /// With --sim and a URDF: its tip link (as the controller's --tip-link).
    #[arg(long)]
    pub tip_link: Option<String>,
    /// With --sim: the folder of rtik_sim.py and its .venv [default: sim/
    /// of the workspace this binary was built in, else ./sim].
    #[arg(long)]
    pub sim_dir: Option<PathBuf>,
    /// With --sim: the simulator's core [default: one of its own where 3
    /// or more cores are allowed, else --cpu, the client's].
    #[arg(long)]
    pub sim_cpu: Option<usize>,
    /// Seconds of the circle.
    #[arg(long, default_value_t = 5.0, value_parser = super::seconds)]
    pub duration: f64,
    /// The circle's speed, length units/s [default: track's, 20 on the
    /// seed arm, scaled by reach on others].
    #[arg(long)]
    pub speed: Option<f64>,
    /// Leave out part (a), the goals (Table I, or random targets).
    #[arg(long)]
    pub skip_goals: bool,
    /// Fail when the measured joints' error against the commanded ones
    /// (p99, undisturbed) exceeds this, rad.
    #[arg(long, default_value_t = JOINT_ERROR_BOUND)]
    pub max_joint_error: f64,
    /// Fail when the measured tip's error against the circle's reference
    /// (p99, undisturbed) exceeds this, length units [default: 1.5 on the
    /// seed arm, scaled by reach on others].
    #[arg(long)]
    pub max_tip_error: Option<f64>,
}

impl Args {
    /// What [`run`] takes from these flags.
    pub fn params(&self) -> Params {
        let c = &self.common;
        Params {
            instance: c.instance.clone(),
            out: c.out_dir(NAME),
            cores: c.cores(),
            heartbeat: c.heartbeat(),
            sim: self.sim,
            clock: self.clock,
            model: self.model.clone(),
            tip_link: self.tip_link.clone(),
            sim_dir: self.sim_dir.clone(),
            sim_cpu: self.sim_cpu,
            duration: self.duration,
            speed: self.speed,
            skip_goals: self.skip_goals,
            max_joint_error: self.max_joint_error,
            max_tip_error: self.max_tip_error,
        }
    }
}

/// What a run of `robot` takes: where it runs and reports (it opens its
/// own connections), and what the flags of [`Args`] say.
#[derive(Clone, Debug)]
pub struct Params {
    /// The controller's instance; with `sim`, the stem of one per clock
    /// mode (`<instance>-<clock>`).
    pub instance: String,
    /// The report folder.
    pub out: PathBuf,
    /// The client's receive loop and the controller's core (and the
    /// simulator's, unless `sim_cpu`).
    pub cores: Cores,
    /// The heartbeat timeout of the connection to a controller this run
    /// did not start.
    pub heartbeat: Duration,
    /// Start the simulator and a controller per clock mode.
    pub sim: bool,
    /// The clock modes to run; `None`: both with `sim`, else the
    /// controller's own.
    pub clock: Option<Clocks>,
    /// With `sim`: the arm, `seed` or a URDF file.
    pub model: String,
    /// With `sim` and a URDF: its tip link.
    pub tip_link: Option<String>,
    /// With `sim`: the folder of rtik_sim.py and its .venv; `None`: the
    /// workspace's sim/, else ./sim.
    pub sim_dir: Option<PathBuf>,
    /// With `sim`: the simulator's core; `None`: [`sim_core`]'s.
    pub sim_cpu: Option<usize>,
    /// Seconds of the circle.
    pub duration: f64,
    /// The circle's speed; `None`: track's.
    pub speed: Option<f64>,
    /// Leave out part (a), the goals.
    pub skip_goals: bool,
    /// The bound on the measured joints' error against the commanded
    /// ones, rad.
    pub max_joint_error: f64,
    /// The bound on the measured tip's error against the circle's
    /// reference; `None`: [`TIP_ERROR_BOUND`] scaled by reach.
    pub max_tip_error: Option<f64>,
}

/// Waits until the arm is at rest on the last motion's end (converged,
/// unreachable or holding, every qdot 0), then `n` commands more (the
/// measured arm settling on it).
fn hold(conn: &mut Connection, n: u64) -> Result<(), ScenarioError> {
    conn.wait_command(|c| {
        let k = c.command.joint_count as usize;
        matches!(
            c.state,
            ControllerState::Converged | ControllerState::Unreachable | ControllerState::Holding
        ) && c.command.qdot[..k].iter().all(|v| *v == 0.0)
    })?;
    let mut k = 0;
    conn.wait_command(|_| {
        k += 1;
        k >= n
    })?;
    Ok(())
}

/// Waits (up to `within`) for the controller's first command: a controller
/// under `--feedback state` sends none before the driver's first joint
/// state, and refuses every target until then (`no_state`), so a run that
/// starts sooner loses its first goal. Why not, if none comes.
fn first_command(conn: &mut Connection, within: Duration) -> Result<(), RunError> {
    let t0 = rtik_shared_types::monotonic_ns();
    loop {
        if conn.poll_command()?.is_some() {
            return Ok(());
        }
        if rtik_shared_types::monotonic_ns() - t0 > within.as_nanos() as u64 {
            return Err(usage(format!(
                "the controller on `{}` sent no command within {} s: it waits for the robot driver's first joint state, and none came (is the driver running on that instance?)",
                conn.instance,
                within.as_secs()
            )));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The controller must run with `--feedback state`; with `want`, on that clock.
fn check_controller(conn: &mut Connection, want: Option<Clock>) -> Result<Status, ScenarioError> {
    let st = conn.poll_status().unwrap_or_default();
    let feedback = Feedback::try_from(st.feedback)?;
    if feedback != Feedback::State {
        return Err(ScenarioError::Unsupported(format!(
            "the controller on `{i}` runs with feedback `{}` (open loop): robot needs one run with --feedback state (rtik-controller run --instance {i} --feedback state [--clock robot]) and a robot driver (sim/rtik_sim.py --instance {i}), or give robot --sim to start both",
            feedback.name(),
            i = conn.instance
        )));
    }
    let clock = Clock::try_from(st.clock)?;
    if let Some(w) = want.filter(|w| *w != clock) {
        return Err(ScenarioError::Unsupported(format!(
            "--clock {} asked, but the controller on `{}` runs with --clock {}: drop --clock, or restart the controller with --clock {}",
            w.name(),
            conn.instance,
            clock.name(),
            w.name()
        )));
    }
    Ok(st)
}

fn percentiles_json(p: &Percentiles) -> Value {
    json!({"p50_ns": p.p50_ns, "p99_ns": p.p99_ns, "p999_ns": p.p999_ns, "max_ns": p.max_ns})
}

fn us(ns: u64) -> f64 {
    ns as f64 * 1e-3
}

/// A part's name, verdict and why.
type Part = (String, Verdict, String);

/// One clock mode's run: both parts, their figures into `sum` (keys and
/// histograms suffixed with the clock), their reports under `dir`. The
/// parts' verdicts, and the watchdog's fault if it tripped (the caller
/// weighs it against the machine's evidence).
fn run_clock(
    conn: &mut Connection,
    params: &Params,
    clock: Clock,
    dir: &Path,
    sum: &mut Report,
) -> Result<(Vec<Part>, Option<Fault>), RunError> {
    let cores = params.cores;
    let tag = clock.name();
    let period_ns = super::period_ns(conn);
    let model = conn.model().clone();
    let n = model.dof();
    let scale = super::workspace_scale(&model);
    let tip_bound = params.max_tip_error.unwrap_or(TIP_ERROR_BOUND * scale);
    let mut parts = Vec::new();
    let status0 = conn.poll_status().unwrap_or_default();
    conn.capture()?;
    let mut joint_samples: Vec<(u64, f64)> = Vec::new();
    let mut stalls = StallLog::new(period_ns);
    let mut observed_gaps = 0u64;
    let mut all = Capture::default();
    let mut settled = Vec::new();
    let mut take = |conn: &mut Connection, stalls: &mut StallLog, all: &mut Capture| {
        let rec = conn.take_capture();
        for cm in &rec.commands {
            stalls.command(cm.deadline_ns, cm.publish_ns);
        }
        state_stalls(&rec.states, stalls, period_ns);
        observed_gaps += sequence_gaps(&rec.states);
        all.commands.extend_from_slice(&rec.commands);
        all.states.extend_from_slice(&rec.states);
        rec
    };
    let settled_error = |rec: &Capture| -> f64 {
        let sp = Setpoints::new(&rec.commands, n, period_ns);
        let tail = &rec.states[rec.states.len().saturating_sub(100)..];
        joint_errors(&sp, tail)
            .iter()
            .map(|e| e.1)
            .fold(0.0, f64::max)
    };
    // (a) the goals.
    if !params.skip_goals {
        let r = if super::table1::is_seed_arm(&model) {
            let p = table1::Params { cores };
            table1::run(conn, &p, &dir.join(table1::NAME))?
        } else {
            let p = random::Params {
                n: 13,
                seed: 1,
                min_success: 1.0,
                task: random::Task::Position,
                cores,
            };
            random::run(conn, &p, &dir.join(random::NAME))?
        };
        let name = format!("{tag}/{}", r.scenario);
        let (v, why) = write_part(r)?;
        parts.push((name, v, why));
        hold(conn, SETTLE_COMMANDS)?;
        let rec = take(conn, &mut stalls, &mut all);
        settled.push(("goals", settled_error(&rec)));
    }
    // (b) the circle, on track's time base, from the ready posture as
    // `track` is measured (after Table I the seed arm stands near home,
    // where the circle passes close to singular postures and is paced down
    // by the joint limits: p99 1.6 units against 0.55 from ready, measured).
    let ready: Vec<f64> = conn.model().ready().as_slice()[..conn.model().dof()].to_vec();
    conn.go_to_joints(&ready, 30_000_000_000, |_| {})?;
    hold(conn, SETTLE_COMMANDS)?;
    let circle = track::Params {
        shape: track::Shape::Circle,
        speed: params.speed,
        rate: 100.0,
        duration: params.duration,
        max_error: None,
        cores,
    };
    let tr = track::run(conn, &circle, &dir.join(track::NAME))?;
    let start_ns = tr
        .value_of("stream_start_ns")
        .and_then(Value::as_u64)
        .unwrap_or(0);
    let commanded_tip = tr.value_of("tracking_error").cloned();
    let (v, why) = write_part(tr)?;
    parts.push((format!("{tag}/{}", track::NAME), v, why));
    let end_ns = start_ns + (params.duration * 1e9) as u64;
    hold(conn, SETTLE_COMMANDS)?;
    let rec = take(conn, &mut stalls, &mut all);
    settled.push(("circle", settled_error(&rec)));
    let status = conn.poll_status().unwrap_or_default();

    // The figures over the whole run.
    let sp = Setpoints::new(&all.commands, n, period_ns);
    let errs = joint_errors(&sp, &all.states);
    let mut jh = latency_histogram();
    for &(t, e, _) in &errs {
        record(&mut jh, (e * 1e9) as u64);
        joint_samples.push((t, e));
    }
    let reference = track::Reference {
        shape: track::Shape::Circle,
        speed: params.speed.unwrap_or(20.0 * scale),
        scale,
    };
    let tips = tip_errors(&model, &reference, &all.states, start_ns, end_ns);
    let mut th = latency_histogram();
    for t in &tips {
        record(&mut th, (t.3 * 1e9) as u64);
    }
    let catch_up = CatchUp::default();
    sum.line(format!(
        "clock {tag}: {} commands and {} joint states recorded ({observed_gaps} states this observer missed)",
        all.commands.len(),
        all.states.len()
    ));
    sum.line("  measured joints against the setpoint for the same instant (max over the joints, each joint state):");
    let jf = split(&joint_samples, stalls.stalls(), catch_up);
    let name = format!("joint error {tag}");
    sum.figure(&name, "rad", &jf, None);
    sum.judge(&name, judge_all_first(&jf, params.max_joint_error));
    sum.line(format!(
        "  measured tip (FK of the measured joints) against the circle's reference at the state's stamp, bound {tip_bound}:"
    ));
    let tip_pts: Vec<(u64, f64)> = tips.iter().map(|t| (t.0, t.3)).collect();
    let tf = split(&tip_pts, stalls.stalls(), catch_up);
    let name = format!("measured tip error {tag}");
    sum.figure(&name, "units", &tf, None);
    sum.judge(&name, judge_all_first(&tf, tip_bound));
    if tips.is_empty() {
        sum.fail(format!("clock {tag}: no joint state during the circle"));
    }
    let fit: Vec<(f64, [f64; 3])> = tips.iter().map(|t| (t.1, t.2)).collect();
    let lag = track::fit_lag(&fit, &reference, (0.25 * reference.lap_s()).min(1.0));
    let comp: Vec<f64> = fit
        .iter()
        .map(|(t, p)| reference.error(t - lag, p))
        .collect();
    let comp_max = comp.iter().copied().fold(0.0, f64::max);
    sum.line(format!(
        "  measured tip lag {:.1} ms; with it removed the tip is at most {comp_max:.4} units off the circle (reported)",
        lag * 1e3
    ));
    for (part, e) in &settled {
        sum.line(format!(
            "  settled after {part}: measured within {e:.2e} rad of the command (bound {SETTLED_BOUND:e})"
        ));
        if *e > SETTLED_BOUND {
            sum.fail(format!(
                "clock {tag}: {e:.2e} rad between measured and commanded {SETTLE_COMMANDS} periods after {part}, above {SETTLED_BOUND:e}"
            ));
        }
    }
    let faults = status.faults.saturating_sub(status0.faults);
    let fault_state = all
        .commands
        .iter()
        .filter(|cm| cm.state == ControllerState::Fault as u32)
        .count();
    sum.line(format!(
        "  controller: {faults} fault(s) during the run (last reason {}), {fault_state} command(s) in fault; states missed {} (since start), last state {} us old on arrival; {} overruns in {} ticks",
        rtik_shared_types::FaultReason::try_from(status.fault_reason).map_or("?", |f| f.name()),
        status.states_missed,
        us(status.state_delay_ns),
        status.overruns,
        status.ticks
    ));
    let fault = (faults > 0 || fault_state > 0).then(|| Fault {
        reason: FaultReason::try_from(status.fault_reason).unwrap_or(FaultReason::None),
        at_ns: first_fault_ns(&all.commands),
        faults,
        fault_commands: fault_state,
    });
    let (l, cpt) = (&status.lateness, &status.compute);
    sum.line(format!(
        "  controller lateness p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} us; compute p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} us (its Status, since start; reported)",
        us(l.p50_ns), us(l.p99_ns), us(l.p999_ns), us(l.max_ns),
        us(cpt.p50_ns), us(cpt.p99_ns), us(cpt.p999_ns), us(cpt.max_ns)
    ));
    sum.histogram_in(&format!("joint_error_{tag}"), jh, "1e-9 rad");
    sum.histogram_in(
        &format!("measured_tip_error_{tag}"),
        th,
        "1e-9 length units",
    );
    sum.value(
        &format!("run_{tag}"),
        json!({
            "clock": tag,
            "instance": conn.instance,
            "commands": all.commands.len(),
            "joint_states": all.states.len(),
            "states_observer_missed": observed_gaps,
            "settled_error_rad": settled.iter().map(|(p, e)| (p.to_string(), json!(e))).collect::<serde_json::Map<_, _>>(),
            "measured_tip_lag_ms": lag * 1e3,
            "measured_tip_error_lag_removed_max": comp_max,
            "commanded_tip_error": commanded_tip,
            "tip_error_bound": tip_bound,
            "joint_error_bound": params.max_joint_error,
            "faults": faults,
            "fault_commands": fault_state,
            "states_missed": status.states_missed,
            "state_delay_ns": status.state_delay_ns,
            "overruns": status.overruns,
            "ticks": status.ticks,
            "controller_lateness_ns": percentiles_json(&status.lateness),
            "controller_compute_ns": percentiles_json(&status.compute),
            "stalls": stalls.stalls().len(),
            "longest_stall_ms": stalls.longest_ns() as f64 * 1e-6,
        }),
    );
    Ok((parts, fault))
}

/// A figure within its bound over all samples passes, however many
/// stalls the machine had (they could only have made it worse); above it,
/// the undisturbed samples are judged as every scenario does
/// ([`crate::stall::judge`]: at least 100 and half of all).
pub fn judge_all_first(f: &Figure, bound: f64) -> Judgement {
    if f.all.n > 0 && f.all.p99 <= bound {
        Judgement::Pass
    } else {
        judge(f, bound, 100)
    }
}

/// Writes a part's report; its verdict and why.
fn write_part(mut r: Report) -> Result<(Verdict, String), RunError> {
    let why = r.why();
    let v = r.finish(false).map_err(io_err(&r.dir.clone()))?;
    Ok((v, why))
}

/// The simulator's report (its `--json-out`) into `sum`: step timing,
/// saturation, commands received, its own tracking error. The report, if
/// there was one.
fn sim_report(sum: &mut Report, tag: &str, path: &Path) -> Option<Value> {
    let Some(rep) = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
    else {
        sum.line(format!(
            "  simulator (clock {tag}): no report at {} (see sim.log beside it)",
            path.display()
        ));
        sum.fail(format!("clock {tag}: the simulator wrote no report"));
        return None;
    };
    let p = |k: &str, q: &str| rep[k][q].as_f64().map_or(f64::NAN, |v| v * 1e-3);
    let sat: Vec<String> = rep["saturated_steps"]
        .as_object()
        .map(|m| m.iter().map(|(k, v)| format!("{k} {v}")).collect())
        .unwrap_or_default();
    sum.line(format!(
        "  simulator: {} steps, {} deadlines caught up late; wake-up lateness p50 {:.1} p99 {:.1} max {:.1} us; step cost p50 {:.1} p99 {:.1} max {:.1} us; {} commands received",
        rep["steps"], rep["missed_deadlines"],
        p("lateness", "p50_ns"), p("lateness", "p99_ns"), p("lateness", "max_ns"),
        p("step_cost", "p50_ns"), p("step_cost", "p99_ns"), p("step_cost", "max_ns"),
        rep["commands_received"]
    ));
    sum.line(format!(
        "  simulator: torque saturation (steps at the limit per joint): {}",
        sat.join(", ")
    ));
    sum.value(&format!("sim_{tag}"), rep.clone());
    Some(rep)
}

/// The machine's evidence of a clock mode's run into `sum` (a line, and
/// `machine_<clock>`): what the looks at the simulator and the
/// controller's loop showed, and the simulator's own lateness.
fn machine_evidence(sum: &mut Report, tag: &str, evidence: &Evidence) {
    sum.line(format!("  machine: {}", evidence.describe()));
    let held = |h: &Option<Held>| {
        h.as_ref().map(|h| {
            json!({
                "looks": h.looks,
                "span_ms": h.span_ns as f64 * 1e-6,
                "run_queue_wait_ms": h.wait_ns as f64 * 1e-6,
                "steal_ms": h.steal_ns as f64 * 1e-6,
                "stopped_ms": h.stopped_ns as f64 * 1e-6,
                "longest_held_ms": h.longest().map_or(0.0, |s| s.held_ns as f64 * 1e-6),
            })
        })
    };
    sum.value(
        &format!("machine_{tag}"),
        json!({
            "simulator": held(&evidence.simulator),
            "controller_loop": held(&evidence.controller),
            "sim_lateness_max_ns": evidence.sim_lateness_max_ns,
            "sim_missed_deadlines": evidence.sim_missed_deadlines,
            "sim_step_max_ns": evidence.sim_step_max_ns,
        }),
    );
}

/// [`judge_fault`] into `sum`: a line, and the reason as a failure or as
/// what left the run inconclusive.
fn weigh_fault(sum: &mut Report, tag: &str, fault: &Fault, period_ns: u64, evidence: &Evidence) {
    let (v, why) = judge_fault(tag, fault, period_ns, evidence);
    match v {
        Verdict::Inconclusive => {
            sum.line(format!(
                "  watchdog: INCONCLUSIVE, the machine's doing: {why}"
            ));
            sum.inconclusive(why);
        }
        _ => {
            sum.line(format!("  watchdog: FAIL: {why}"));
            sum.fail(why);
        }
    }
}

/// Weighs a clock mode's watchdog fault against the machine's evidence:
/// the machine's doing makes the run inconclusive, with the evidence;
/// anything else fails it. The verdict, and the reason it gives.
fn judge_fault(tag: &str, fault: &Fault, period_ns: u64, evidence: &Evidence) -> (Verdict, String) {
    let watchdog = Watchdog {
        period_ns,
        ..WATCHDOG
    };
    let what = format!(
        "clock {tag}: the controller's watchdog tripped (`{}`; {} fault(s), {} command(s) in fault)",
        fault.reason.name(),
        fault.faults,
        fault.fault_commands
    );
    match blame(fault.reason, fault.at_ns, &watchdog, evidence) {
        Blame::Machine(why) => (Verdict::Inconclusive, format!("{what}, and {why}")),
        Blame::Software(why) => (Verdict::Fail, format!("{what}: {why}")),
    }
}

/// Runs the scenario: with `--sim` once per clock mode asked, starting a
/// controller and the simulator each time; without, against the
/// controller and driver serving `--instance`.
pub fn run(params: &Params) -> Result<Report, RunError> {
    let cores = params.cores;
    let base = &params.out;
    let mut sum = Report::new(base, NAME, &params.instance);
    let mut parts = Vec::new();
    if params.sim {
        for clock in params.clock.unwrap_or(Clocks::Both).list() {
            let instance = format!("{}-{}", params.instance, clock.name());
            let dir = base.join(clock.name());
            let procs = RobotProcesses {
                sim_dir: params.sim_dir.clone(),
                model: params.model.clone(),
                tip_link: params.tip_link.clone(),
                controller_cpu: cores.controller,
                sim_cpu: params.sim_cpu.unwrap_or_else(|| {
                    sim_core(super::allowed_cpus(), cores.client, cores.controller)
                }),
                sim_priority: SIM_PRIORITY,
                watchdog: WATCHDOG,
            };
            let (ctl, sim) = start_robot(&procs, clock, &instance, &dir)?;
            let mut conn = Connection::open(&instance, STARTUP).map_err(|e| {
                usage(format!(
                    "{e}; the controller or the simulator did not come up: see {}/controller.log and sim.log",
                    dir.display()
                ))
            })?;
            pin(cores.client);
            check_controller(&mut conn, Some(clock))?;
            first_command(&mut conn, STARTUP)
                .map_err(|e| usage(format!("{e}; see {}/sim.log", dir.display())))?;
            let period_ns = super::period_ns(&mut conn);
            // The simulator's step loop (its main thread) and the
            // controller's loop thread, watched for the machine holding
            // them off their CPUs.
            let loop_tid = crate::procfs::thread_named(ctl.pid(), "rtik-loop");
            let watch = Watch::start(
                vec![
                    (sim.pid(), sim.pid()),
                    (ctl.pid(), loop_tid.unwrap_or(ctl.pid())),
                ],
                cores.client,
            );
            let fault = match run_clock(&mut conn, params, clock, &dir, &mut sum) {
                Ok((p, fault)) => {
                    parts.extend(p);
                    fault
                }
                // The watchdog tripped mid-run: the controller holds until
                // a reset, so this clock's run ends here (the next clock
                // mode still runs); the fault is weighed below.
                Err(RunError::Client(e @ ScenarioError::Client(ClientError::Faulted { .. }))) => {
                    println!("clock {}: {e}", clock.name());
                    // This controller started for this run: its counts
                    // since start are the run's.
                    let st = conn.poll_status().unwrap_or_default();
                    let seen = conn.take_capture().commands;
                    Some(Fault {
                        reason: FaultReason::try_from(st.fault_reason).unwrap_or(FaultReason::None),
                        at_ns: first_fault_ns(&seen),
                        faults: st.faults.max(1),
                        fault_commands: seen
                            .iter()
                            .filter(|c| c.state == ControllerState::Fault as u32)
                            .count(),
                    })
                }
                Err(e) => return Err(e),
            };
            // A look or two past the fault, so that a stretch under way at
            // it is seen to reach it.
            if let Some(at) = fault.and_then(|f| f.at_ns) {
                let until = at + 2 * crate::starved::LOOK_EVERY.as_nanos() as u64;
                let now = rtik_shared_types::monotonic_ns();
                if until > now {
                    std::thread::sleep(Duration::from_nanos(until - now));
                }
            }
            let held = watch.stop();
            drop(conn);
            drop(ctl);
            drop(sim);
            let rep = sim_report(&mut sum, clock.name(), &dir.join("sim.json"));
            let rep_u64 = |k: &str, q: Option<&str>| {
                rep.as_ref().and_then(|r| {
                    let v = &r[k];
                    q.map_or(v, |q| &v[q]).as_u64()
                })
            };
            let mut held = held.unwrap_or_default().into_iter();
            let evidence = Evidence {
                simulator: held.next(),
                controller: held.next().filter(|_| loop_tid.is_some()),
                sim_lateness_max_ns: rep_u64("lateness", Some("max_ns")),
                sim_missed_deadlines: rep_u64("missed_deadlines", None),
                sim_step_max_ns: rep_u64("step_cost", Some("max_ns")),
            };
            machine_evidence(&mut sum, clock.name(), &evidence);
            if let Some(f) = fault {
                weigh_fault(&mut sum, clock.name(), &f, period_ns, &evidence);
            }
            println!();
        }
    } else {
        if params.clock == Some(Clocks::Both) {
            return Err(usage(
                "--clock both needs --sim: the scenario runs the controller once per clock mode"
                    .into(),
            ));
        }
        let mut conn = Connection::open(&params.instance, params.heartbeat).map_err(|e| match e {
            ClientError::Wait(rtik_shared_types::WaitError::NoController { .. }) => usage(format!(
                "{e}; a controller run with --feedback state publishes no command until the robot driver's first joint state: start the driver (sim/.venv/bin/python sim/rtik_sim.py --instance {}), or give robot --sim to start both",
                params.instance
            )),
            e => e.into(),
        })?;
        pin(cores.client);
        let want = params.clock.map(|k| k.list()[0]);
        let st = check_controller(&mut conn, want)?;
        first_command(&mut conn, STARTUP)?;
        let clock = Clock::try_from(st.clock).map_err(ScenarioError::from)?;
        let dir = base.join(clock.name());
        let period_ns = super::period_ns(&mut conn);
        let (p, fault) = run_clock(&mut conn, params, clock, &dir, &mut sum)?;
        parts.extend(p);
        sum.line("  simulator: n/a (not started by this scenario: its step timing and torque saturation are in the driver's own report)");
        if let Some(f) = fault {
            // Processes this run did not start were not watched.
            weigh_fault(&mut sum, clock.name(), &f, period_ns, &Evidence::default());
        }
    }
    for (name, v, why) in &parts {
        match v {
            Verdict::Pass => sum.line(format!("  part {name}: pass")),
            Verdict::Fail => {
                sum.line(format!("  part {name}: FAIL"));
                sum.fail(format!("{name} failed: {why}"));
            }
            Verdict::Inconclusive => {
                sum.line(format!("  part {name}: INCONCLUSIVE"));
                sum.inconclusive(format!("{name}: {why}"));
            }
        }
    }
    Ok(sum)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantiles::Quantiles;
    use crate::scenario::processes::sim_python;

    fn fig(all: (usize, f64), undisturbed: (usize, f64)) -> Figure {
        let s = |(n, p99): (usize, f64)| Quantiles {
            n,
            p50: p99 / 2.0,
            p90: p99,
            p99,
            max: p99,
        };
        Figure {
            all: s(all),
            undisturbed: s(undisturbed),
        }
    }

    #[test]
    fn within_the_bound_over_all_samples_passes_whatever_the_stalls() {
        // Nothing undisturbed, but every sample within the bound.
        assert_eq!(
            judge_all_first(&fig((1000, 0.5), (0, 0.0)), 1.0),
            Judgement::Pass
        );
        // Above it over all: the undisturbed decide, or too few of them.
        assert_eq!(
            judge_all_first(&fig((1000, 2.0), (900, 0.5)), 1.0),
            Judgement::Pass
        );
        assert!(matches!(
            judge_all_first(&fig((1000, 2.0), (900, 1.5)), 1.0),
            Judgement::Fail(_)
        ));
        assert!(matches!(
            judge_all_first(&fig((1000, 2.0), (10, 0.5)), 1.0),
            Judgement::Inconclusive(_)
        ));
        // No sample at all is not a pass.
        assert!(!matches!(
            judge_all_first(&fig((0, 0.0), (0, 0.0)), 1.0),
            Judgement::Pass
        ));
    }

    #[test]
    fn the_simulator_gets_a_core_of_its_own_where_there_are_three() {
        assert_eq!(sim_core(&[0, 1], 0, 1), 0, "2 cores: the client's");
        assert_eq!(sim_core(&[0, 1, 2, 3], 0, 1), 2);
        assert_eq!(sim_core(&[0, 1, 2], 2, 0), 1);
        // Allowed cores need not start at 0, nor include the client's.
        assert_eq!(sim_core(&[4, 5, 6], 4, 5), 6);
        assert_eq!(sim_core(&[1], 0, 1), 0);
        assert_eq!(sim_core(&[], 0, 1), 0);
    }

    #[test]
    fn clock_modes_parse_and_a_missing_venv_says_to_run_setup() {
        assert_eq!(
            Clocks::parse("both").unwrap().list(),
            vec![Clock::Own, Clock::Robot]
        );
        assert!(Clocks::parse("wall")
            .unwrap_err()
            .contains("own, robot or both"));
        let dir = std::env::temp_dir().join(format!("rtik-sim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert!(sim_python(&dir).unwrap_err().contains("--sim-dir"));
        std::fs::write(dir.join("rtik_sim.py"), "").unwrap();
        assert!(sim_python(&dir)
            .unwrap_err()
            .contains("run bash sim/setup.sh"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
