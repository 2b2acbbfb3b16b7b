//! `rtik-controller`: the rtik controller binary.
//!
//! Subcommands: `run` (the default: the real-time controller process),
//! `solve` (IK for given targets), `ik-bench` (the standard IK benchmark
//! protocol), `table1` (the seed paper's experiment).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;

/// Counts heap allocations on the loop thread (reported in Status).
#[global_allocator]
static ALLOCATOR: rtik_controller::alloc_count::CountingAllocator =
    rtik_controller::alloc_count::CountingAllocator;

#[derive(Parser)]
#[command(
    name = "rtik-controller",
    version,
    about = "rtik: real-time inverse-kinematics controller"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run the controller: a fixed-rate IK loop serving targets over iceoryx2 (the default).
    Run(Box<rtik_controller::config::RunArgs>),
    /// Solve IK for one target (X Y Z) or a file of targets.
    Solve(cmd::solve::Args),
    /// The standard IK benchmark: random reachable targets, solve from ready.
    IkBench(cmd::bench::Args),
    /// The seed paper's Table I: 13 runs from home, ours beside the paper's.
    Table1(cmd::table1::Args),
    /// Loop wake-up lateness and compute time beside cyclictest, as ratios.
    LoopTiming(cmd::timing::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command.unwrap_or(Command::Run(Default::default())) {
        Command::Run(a) => cmd::run::run(*a),
        Command::Solve(a) => cmd::solve::run(a),
        Command::IkBench(a) => cmd::bench::run(a),
        Command::Table1(a) => cmd::table1::run(a),
        Command::LoopTiming(a) => cmd::timing::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("rtik-controller: error: {e}");
            ExitCode::from(2)
        }
    }
}
