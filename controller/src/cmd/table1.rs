//! `rtik-controller table1`: the seed paper's Table I rerun from home, with
//! the chosen method beside the paper's published method (`seed`).

use std::path::PathBuf;
use std::process::ExitCode;

use rtik_kinematics::table1::{run_all, Run};
use rtik_kinematics::{Method, Model, Solution, SolveOptions};

use super::{load_model, parse_method, solution_json};

#[derive(clap::Args)]
pub struct Args {
    /// Our method (the `seed` column always uses the paper's method).
    #[arg(long, default_value = "lm", value_parser = parse_method)]
    method: Method,
    #[arg(long)]
    model: Option<PathBuf>,
    #[command(flatten)]
    chain: super::ChainArgs,
    /// One JSON object per run on stdout.
    #[arg(long)]
    json: bool,
}

fn row_json(
    model: &Model,
    run: &Run,
    ours: &Solution,
    seed: &Solution,
    method: Method,
) -> serde_json::Value {
    serde_json::json!({
        "run": run.number,
        "target": run.target,
        "inside": run.inside(),
        "paper": run.paper,
        "method": method.name(),
        "ours": solution_json(model, run.target, ours),
        "seed": solution_json(model, run.target, seed),
    })
}

fn fmt3(v: [f64; 3]) -> String {
    format!("({:7.2}, {:7.2}, {:7.2})", v[0], v[1], v[2])
}

pub fn run(args: Args) -> Result<ExitCode, String> {
    let model = load_model(args.model.as_deref(), &args.chain.chain())?;
    let ours = run_all(&model, &SolveOptions::with_method(args.method));
    let seed = run_all(&model, &SolveOptions::with_method(Method::Seed));
    if args.json {
        for ((run, o), (_, s)) in ours.iter().zip(&seed) {
            println!("{}", row_json(&model, run, o, s, args.method));
        }
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "Table I of the seed paper, rerun from home on model `{}`: ours = {}, seed = the paper's method (K = 10000, gamma 0.1, tau 1)",
        model.name, args.method
    );
    println!(
        "{:>3}  {:<27} {:<27} | {:<27} {:>9} {:<13} {:>5} | {:<27} {:>9} {:<13}",
        "run",
        "target",
        "paper's result",
        "ours",
        "error",
        "status",
        "iter",
        "seed (rerun)",
        "error",
        "status"
    );
    for ((run, o), (_, s)) in ours.iter().zip(&seed) {
        let p = |sol: &Solution| [sol.tip.p.x, sol.tip.p.y, sol.tip.p.z];
        println!(
            "{:>3}  {:<27} {:<27} | {:<27} {:>9.2e} {:<13} {:>5} | {:<27} {:>9.2e} {:<13}",
            run.number,
            fmt3(run.target),
            fmt3(run.paper),
            fmt3(p(o)),
            o.position_error,
            o.status.name(),
            o.iterations,
            fmt3(p(s)),
            s.position_error,
            s.status.name()
        );
    }
    let identical = ours[11].1 == ours[12].1 && seed[11].1 == seed[12].1;
    println!(
        "runs 12 and 13 (same input): {}",
        if identical { "bit-identical" } else { "DIFFER" }
    );
    println!("unreachable = outside the 56-ball: the arm stops at the nearest point and the residual is the distance left.");
    Ok(ExitCode::SUCCESS)
}
