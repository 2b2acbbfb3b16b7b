//! Starting the processes of `robot --sim`: the simulator's venv and script,
//! and a controller (`--feedback state`) plus the simulator per clock mode,
//! each told to die with this client.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::demo::{DemoError, Started};
use super::robot::{Args, STARTUP};
use crate::connection::ClientError;
use rtik_shared_types::Clock;

/// The simulator's folder: `--sim-dir`, else `sim/` two levels above this
/// binary (`target/release/rtik-client`), else `./sim`.
pub fn sim_dir(given: Option<&Path>) -> PathBuf {
    if let Some(d) = given {
        return d.to_path_buf();
    }
    let beside = std::env::current_exe().ok().and_then(|exe| {
        let d = exe.parent()?.parent()?.parent()?.join("sim");
        d.join("rtik_sim.py").exists().then_some(d)
    });
    beside.unwrap_or_else(|| PathBuf::from("sim"))
}

/// The simulator's Python, or what to do when its venv is missing.
pub fn sim_python(dir: &Path) -> Result<PathBuf, String> {
    let py = dir.join(".venv/bin/python");
    if !dir.join("rtik_sim.py").exists() {
        return Err(format!(
            "no simulator at {}: give --sim-dir (the folder of rtik_sim.py)",
            dir.display()
        ));
    }
    if !py.exists() {
        return Err(format!(
            "the simulator's venv {} is missing: run bash sim/setup.sh first",
            dir.join(".venv").display()
        ));
    }
    Ok(py)
}

pub(super) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> DemoError {
    let path = path.to_path_buf();
    move |error| DemoError::Io { path, error }
}

pub(super) fn usage(msg: String) -> DemoError {
    DemoError::Client(ClientError::Unsupported(msg))
}

/// Starts `exe args`, output into `log`, SIGTERM when this process dies,
/// on the cores of `cpus` (None: every core, not this thread's pinning).
fn spawn(
    exe: &Path,
    args: &[String],
    log: &Path,
    cpu: Option<usize>,
) -> Result<Started, DemoError> {
    let out = std::fs::File::create(log).map_err(io_err(log))?;
    let mut command = Command::new(exe);
    command
        .args(args)
        .stdout(out.try_clone().map_err(io_err(log))?)
        .stderr(out);
    // SAFETY: prctl and sched_setaffinity are async-signal-safe and touch
    // only the child.
    unsafe {
        use std::os::unix::process::CommandExt;
        command.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            match cpu {
                Some(c) => libc::CPU_SET(c, &mut set),
                None => (0..libc::CPU_SETSIZE as usize).for_each(|c| libc::CPU_SET(c, &mut set)),
            }
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
            Ok(())
        });
    }
    let child = command.spawn().map_err(|error| DemoError::Start {
        controller: exe.to_path_buf(),
        error,
    })?;
    Ok(Started(child))
}

/// Starts a controller (`--feedback state --clock <clock>`) and then the
/// simulator on `instance`, logs and the simulator's JSON in `dir`.
pub(super) fn start(
    args: &Args,
    clock: Clock,
    instance: &str,
    dir: &Path,
) -> Result<(Started, Started), DemoError> {
    let py = sim_python(&sim_dir(args.sim_dir.as_deref())).map_err(usage)?;
    let sim = sim_dir(args.sim_dir.as_deref());
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let exe = std::env::current_exe().map_err(io_err(Path::new("/proc/self/exe")))?;
    let controller = exe.with_file_name("rtik-controller");
    let c = &args.common;
    let mut ca: Vec<String> = ["run", "--instance", instance, "--feedback", "state"]
        .map(String::from)
        .into();
    ca.extend(["--clock".into(), clock.name().into()]);
    ca.extend(["--cpu".into(), c.controller_cpu.to_string()]);
    let mut sa: Vec<String> = vec![
        sim.join("rtik_sim.py").display().to_string(),
        "--instance".into(),
        instance.into(),
        "--model".into(),
        args.model.clone(),
        "--json-out".into(),
        dir.join("sim.json").display().to_string(),
        "--require-controller".into(),
        STARTUP.as_secs().to_string(),
    ];
    if args.model != "seed" {
        ca.extend(["--model".into(), args.model.clone()]);
    }
    if let Some(t) = &args.tip_link {
        ca.extend(["--tip-link".into(), t.clone()]);
        sa.extend(["--tip-link".into(), t.clone()]);
    }
    // Table I starts at home (the seed arm); another arm at its ready
    // posture (its home may stand at a limit). The controller starts from
    // what the simulator measures.
    let posture = if args.model == "seed" {
        "home"
    } else {
        "ready"
    };
    sa.extend(["--start".into(), posture.into()]);
    println!(
        "starting {} {} and the simulator (logs in {})",
        controller.display(),
        ca.join(" "),
        dir.display()
    );
    let ctl = spawn(&controller, &ca, &dir.join("controller.log"), None)?;
    let sim = spawn(
        &py,
        &sa,
        &dir.join("sim.log"),
        Some(args.sim_cpu.unwrap_or(c.cpu)),
    )?;
    Ok((ctl, sim))
}
