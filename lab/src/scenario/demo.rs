//! The main job: starts a controller if none serves the instance, runs
//! table1, a short latency run and a short tracking run, writes the report
//! folder, stops the controller it started.

use super::processes::{prepare_sim, sim_dir, start_controller, RunError, STARTUP};
use super::{latency, pin, robot, table1, track, Common};
use crate::report::{Report, Verdict};
use rtik_client::{ClientError, Connection};

/// The scenario's name: its subcommand and report folder.
pub const NAME: &str = "demo";

/// Flags of `demo`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub common: Common,
    /// The folder of rtik_sim.py, setup.sh and .venv for the robot part
    /// [default: sim/ of the workspace this binary was built in, else ./sim].
    #[arg(long)]
    pub sim_dir: Option<std::path::PathBuf>,
}

/// A part's outcome: its verdict, why (unless it passed), and its limit
/// checks (`limit_violations`, `limit_checks`).
type Part = (Verdict, String, (u64, serde_json::Value));

/// Writes a part's report; its outcome.
fn finish(mut r: Report) -> Result<Part, RunError> {
    let why = r.why();
    let limits = (
        r.value_of("limit_violations")
            .and_then(serde_json::Value::as_u64)
            .unwrap_or(0),
        r.value_of("limit_checks")
            .cloned()
            .unwrap_or(serde_json::Value::Null),
    );
    let v = write(&mut r)?;
    Ok((v, why, limits))
}

fn write(r: &mut Report) -> Result<Verdict, RunError> {
    r.finish(false).map_err(|error| RunError::Io {
        path: r.dir.clone(),
        error,
    })
}

/// Connects to the controller serving `--instance`, or starts one; runs
/// table1, a 5 s latency run and a 3 s circle, each into its own folder
/// under the demo's; stops the controller it started. The report returned
/// is the demo's summary, failing where a part failed.
pub fn run(args: &Args) -> Result<Report, RunError> {
    let c = &args.common;
    let base = c.out_dir(NAME);
    let (mut conn, started) = match Connection::open(&c.instance, c.heartbeat()) {
        Ok(conn) => {
            println!(
                "using the controller already serving instance `{}`",
                c.instance
            );
            (conn, None)
        }
        Err(ClientError::Wait(rtik_shared_types::WaitError::NoController { .. })) => {
            let mut started = start_controller(&c.instance, c.controller_cpu, &base)?;
            match Connection::open(&c.instance, STARTUP) {
                Ok(conn) => (conn, Some(started)),
                // Its reason, not "no controller is running".
                Err(e) => return Err(started.exited(&base).unwrap_or(e.into())),
            }
        }
        Err(e) => return Err(e.into()),
    };
    pin(c.cpu);
    println!();
    let cores = c.cores();
    let t1 = table1::run(
        &mut conn,
        &table1::Params { cores },
        &base.join(table1::NAME),
    )?;
    let t1_pass = finish(t1)?;
    println!();
    let lat_params = latency::Params {
        duration: 5.0,
        via: None,
        cores,
        heartbeat: c.heartbeat(),
    };
    let lat = latency::run(&mut conn, &lat_params, &base.join(latency::NAME))?;
    let lat_pass = finish(lat)?;
    println!();
    let trk_params = track::Params {
        shape: track::Shape::Circle,
        speed: Some(20.0),
        rate: 100.0,
        duration: 3.0,
        max_error: Some(1.0),
        cores,
    };
    let trk = track::run(&mut conn, &trk_params, &base.join(track::NAME))?;
    let trk_pass = finish(trk)?;
    drop(conn);
    drop(started);
    // The robot in the loop: a 3 s circle through a --feedback state
    // controller and the MuJoCo arm, on each clock mode (the controllers
    // and simulators it starts itself). The simulator's venv is made here
    // when missing; the part is skipped only where that cannot work.
    println!();
    let sim_dir = sim_dir(args.sim_dir.as_deref());
    let mut skipped = None;
    let robot_pass = match prepare_sim(&sim_dir) {
        Ok(_) => {
            let p = robot::Params {
                instance: format!("{}-robot", c.instance),
                out: base.join(robot::NAME),
                cores,
                heartbeat: c.heartbeat(),
                sim: true,
                clock: None,
                model: "seed".into(),
                tip_link: None,
                sim_dir: Some(sim_dir),
                sim_cpu: None,
                duration: 3.0,
                speed: None,
                skip_goals: true,
                max_joint_error: robot::JOINT_ERROR_BOUND,
                max_tip_error: None,
            };
            Some(finish(robot::run(&p)?)?)
        }
        Err(why) => {
            println!(
                "robot: skipped: {why} (with the venv the demo also runs a circle through the MuJoCo arm on both clock modes)"
            );
            skipped = Some(why);
            None
        }
    };
    let mut summary = Report::new(&base, NAME, &c.instance);
    let shown = |(v, _, _): &Part| match v {
        Verdict::Pass => "pass",
        Verdict::Fail => "FAIL",
        Verdict::Inconclusive => "INCONCLUSIVE (the machine stalled)",
    };
    println!();
    summary.line("demo summary:");
    summary.line(format!(
        "  table1: {} (every target inside the 56-ball reached, every one outside reported unreachable at the nearest point)",
        shown(&t1_pass)
    ));
    summary.line(format!(
        "  latency: {} (every command tick received; figures in {}/latency)",
        shown(&lat_pass),
        base.display()
    ));
    summary.line(format!(
        "  track: {} (a 10-unit circle at 20 units/s streamed at 100 Hz; error over time in {}/track/tracking_error.svg, each joint's motion against its limits in joint_*.svg)",
        shown(&trk_pass),
        base.display()
    ));
    match &robot_pass {
        Some(p) => summary.line(format!(
            "  robot: {} (the circle through a --feedback state controller and the MuJoCo arm, clock own and robot; measured tip and joints in {}/robot)",
            shown(p),
            base.display()
        )),
        None => summary.line(format!(
            "  robot: skipped ({})",
            skipped.as_deref().unwrap_or("")
        )),
    }
    summary.value("robot_skipped", serde_json::json!(skipped));
    // Every command each part saw, against the announced limits (a
    // violation already fails its part).
    let parts = [
        ("table1", &t1_pass),
        ("latency", &lat_pass),
        ("track", &trk_pass),
    ];
    let violations: u64 = parts.iter().map(|(_, p)| p.2 .0).sum();
    let commands: u64 = parts
        .iter()
        .map(|(_, p)| p.2 .1["commands"].as_u64().unwrap_or(0))
        .sum();
    summary.line(format!(
        "  joint limits: {commands} commands of the three parts checked against the announced position, velocity, acceleration and jerk limits, {violations} violation(s)"
    ));
    summary.value("limit_violations", serde_json::json!(violations));
    summary.value(
        "limit_checks",
        parts
            .iter()
            .map(|(name, p)| (name.to_string(), p.2 .1.clone()))
            .collect::<serde_json::Map<_, _>>()
            .into(),
    );
    // The demo passes only when every part passes; it says which part
    // failed or could not be judged, and why.
    for (part, (v, why, _)) in [
        ("track", &trk_pass),
        ("table1", &t1_pass),
        ("latency", &lat_pass),
    ]
    .into_iter()
    .chain(robot_pass.as_ref().map(|p| ("robot", p)))
    {
        match v {
            Verdict::Pass => {}
            Verdict::Fail => summary.fail(format!("{part} failed: {why}")),
            Verdict::Inconclusive => summary.inconclusive(format!("{part}: {why}")),
        }
    }
    Ok(summary)
}
