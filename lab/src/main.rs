//! `rtik-client`: drives scenarios against a running rtik controller and
//! writes latency reports. Exit code 0 = pass, 1 = fail, 2 = could not run.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use rtik_client::Connection;
use rtik_lab::report::{Report, Verdict};
use rtik_lab::scenario::{
    demo, faults, jog, latency, monitor, pin, pingpong, random, record, replay, robot, soak,
    table1, track, twist, Common, Run,
};

#[derive(Parser)]
#[command(
    name = "rtik-client",
    version,
    about = "rtik scenario driver and latency reports"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The paper's 13 runs over IPC, with the seed method's offline result.
    Table1(table1::Args),
    /// IPC, reaction and settle latency, controller timing, ping-pong baseline.
    Latency(latency::Args),
    /// Random reachable targets: success rate and settle-time histogram.
    Random(random::Args),
    /// A streamed trajectory: tracking-error histogram, largest joint step per tick.
    Track(track::Args),
    /// A mix for as long as asked, with interval logs, RSS sampling and a verdict.
    Soak(soak::Args),
    /// A live terminal view of the controller's Status.
    Monitor(monitor::Args),
    /// Every target, command, status, model and joint state into an MCAP file.
    Record(record::Args),
    /// A recording's targets sent to a controller at their recorded times.
    Replay(replay::Args),
    /// Bad inputs: each must get its rejection while commands go on.
    Faults(faults::Args),
    /// A streamed twist from the ready posture: tip velocity against the
    /// one asked, the stop after the stream, every command within the limits.
    Twist(twist::Args),
    /// A streamed jog from the ready posture: joint velocities against the
    /// jog, the stop after the stream, every command within the limits.
    Jog(jog::Args),
    /// The main job: starts a controller if none serves the instance, runs
    /// table1, a short latency run and a short tracking run, writes the
    /// report folder, stops the controller it started.
    Demo(demo::Args),
    /// The robot in the loop: Table I and a circle through a controller run
    /// with --feedback state and a robot driver (--sim starts the MuJoCo
    /// arm and the controller, per clock mode): measured tip and joints
    /// against the reference and the commands, saturation, step timing.
    Robot(robot::Args),
    /// The echo side of the ping-pong baseline (started by `latency`).
    #[command(hide = true)]
    PingpongEcho {
        #[arg(long)]
        service: String,
        #[arg(long)]
        cpu: Option<usize>,
    },
}

/// Connects to `--instance`, pins the receive loop to `--cpu`.
fn connect(c: &Common) -> Result<Connection, String> {
    let conn = Connection::open(&c.instance, c.heartbeat()).map_err(|e| e.to_string())?;
    pin(c.cpu);
    Ok(conn)
}

/// Connects, runs one scenario into `--out` (or `rtik-report/<name>`),
/// writes its report; whether it passed.
fn report<A>(c: &Common, name: &str, run: Run<A>, args: &A) -> Result<Verdict, String> {
    let mut conn = connect(c)?;
    let r = run(&mut conn, args, &c.out_dir(name)).map_err(|e| e.to_string())?;
    finish(r, c)
}

/// Writes the report; its verdict.
fn finish(mut r: Report, c: &Common) -> Result<Verdict, String> {
    r.finish(c.json)
        .map_err(|e| format!("cannot write the report to {}: {e}", r.dir.display()))
}

fn main() -> ExitCode {
    let result: Result<Verdict, String> = match Cli::parse().command {
        Cmd::PingpongEcho { service, cpu } => pingpong::echo(&service, cpu).map(|_| Verdict::Pass),
        Cmd::Monitor(a) => Connection::observe(&a.common.instance, a.common.heartbeat())
            .map_err(|e| e.to_string())
            .and_then(|mut conn| {
                pin(a.common.cpu);
                monitor::run(&mut conn, &a).map_err(|e| e.to_string())
            })
            .map(|()| Verdict::Pass),
        Cmd::Record(a) => record::run(&a).map_err(|e| e.to_string()).map(|rec| {
            let counts: Vec<String> = rtik_lab::recording::TOPICS
                .iter()
                .zip(rec.counts)
                .map(|(t, n)| format!("{t} {n}"))
                .collect();
            println!(
                "recorded {} into {}; commands missing by tick number: {}",
                counts.join(", "),
                a.file.display(),
                rec.commands_missed
            );
            if rec.commands_missed == 0 {
                Verdict::Pass
            } else {
                println!("the recording is not whole: the recorder fell behind (give it its own core: --cpu)");
                Verdict::Fail
            }
        }),
        Cmd::Replay(a) => report(&a.common, replay::NAME, replay::run, &a),
        Cmd::Demo(a) => demo::run(&a)
            .map_err(|e| e.to_string())
            .and_then(|r| finish(r, &a.common)),
        Cmd::Robot(a) => robot::run(&a.params())
            .map_err(|e| e.to_string())
            .and_then(|r| finish(r, &a.common)),
        Cmd::Table1(a) => report(&a.common, table1::NAME, table1::run, &a.params()),
        Cmd::Latency(a) => report(&a.common, latency::NAME, latency::run, &a.params()),
        Cmd::Random(a) => report(&a.common, random::NAME, random::run, &a.params()),
        Cmd::Track(a) => report(&a.common, track::NAME, track::run, &a.params()),
        Cmd::Soak(a) => report(&a.common, soak::NAME, soak::run, &a),
        Cmd::Faults(a) => report(&a.common, faults::NAME, faults::run, &a),
        Cmd::Twist(a) => report(&a.common, twist::NAME, twist::run, &a),
        Cmd::Jog(a) => report(&a.common, jog::NAME, jog::run, &a),
    };
    match result {
        Ok(v) => ExitCode::from(v.exit_code()),
        Err(e) => {
            eprintln!("rtik-client: {e}");
            ExitCode::from(2)
        }
    }
}
