//! Starting the processes a scenario needs: a controller (`demo`, when
//! none serves), or a controller and the simulator per clock mode
//! (`robot --sim`); each is stopped when its [`Started`] is dropped and
//! told to die with this client.

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::Duration;

use crate::scenario::ScenarioError;
use rtik_client::ClientError;
use rtik_shared_types::Clock;

/// How long a controller (and simulator) this client started may take to
/// serve.
pub const STARTUP: Duration = Duration::from_secs(20);

/// Why a scenario that starts its own processes (`demo`, `robot --sim`)
/// could not run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Talking to the controller failed.
    #[error("{0}")]
    Client(ScenarioError),
    /// A file or folder of the report could not be made or written.
    #[error("cannot write {path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The controller binary could not be started.
    #[error("cannot start {controller}: {error} (build it with `cargo build --release`)")]
    Start {
        controller: PathBuf,
        error: std::io::Error,
    },
    /// The controller the demo started exited before it served.
    #[error(
        "the controller this demo started exited ({}) before it served: {last} (its log: {log})",
        exit_status(*.code)
    )]
    Exited {
        code: Option<i32>,
        log: PathBuf,
        /// The log's last line (its reason).
        last: String,
    },
}

/// How a process ended, by its exit code (`None`: a signal).
fn exit_status(code: Option<i32>) -> String {
    code.map_or("killed by a signal".into(), |c| format!("code {c}"))
}

impl From<ScenarioError> for RunError {
    fn from(e: ScenarioError) -> Self {
        RunError::Client(e)
    }
}

impl From<ClientError> for RunError {
    fn from(e: ClientError) -> Self {
        RunError::Client(e.into())
    }
}

/// A process this client started (stopped with SIGTERM when dropped).
pub(super) struct Started(pub(super) Child);

impl Started {
    /// Its process id.
    pub(super) fn pid(&self) -> u32 {
        self.0.id()
    }

    /// Why it is gone, if it exited: its code and its log's last line.
    pub(super) fn exited(&mut self, base: &Path) -> Option<RunError> {
        let status = self.0.try_wait().ok()??;
        let log = base.join("controller.log");
        let last = std::fs::read_to_string(&log)
            .ok()
            .and_then(|t| {
                t.lines()
                    .rev()
                    .find(|l| !l.trim().is_empty())
                    .map(str::to_string)
            })
            .unwrap_or_else(|| "(its log is empty)".into());
        Some(RunError::Exited {
            code: status.code(),
            log,
            last,
        })
    }
}

impl Drop for Started {
    fn drop(&mut self) {
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
        for _ in 0..500 {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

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

/// The file `sim/setup.sh` writes last, once the venv is complete (the
/// hash of the requirements it installed).
const VENV_STAMP: &str = ".venv/.rtik-requirements.sha256";

/// The simulator's Python, making its venv first when it is missing or
/// unfinished (no [`VENV_STAMP`]: a set-up that stopped half-way): runs
/// `bash <dir>/setup.sh` (the environment's `PYTHON` picks the
/// interpreter, as the script says), printing that it does, its output
/// and how long it took. Else why the simulator cannot run here and what
/// to do: the set-up script's own reason when it fails (no Python, no
/// `venv`, PyPI out of reach, a package that does not import).
pub fn prepare_sim(dir: &Path) -> Result<PathBuf, String> {
    if !dir.join("rtik_sim.py").exists() {
        return sim_python(dir);
    }
    if dir.join(VENV_STAMP).exists() {
        return sim_python(dir);
    }
    let setup = dir.join("setup.sh");
    if !setup.exists() {
        return Err(format!(
            "the simulator's venv {} is missing, and so is {} to make it",
            dir.join(".venv").display(),
            setup.display()
        ));
    }
    println!(
        "robot: the simulator's venv {} is missing: making it with bash {} (python3 -m venv, then pinned packages from PyPI; about half a minute)",
        dir.join(".venv").display(),
        setup.display()
    );
    let t0 = std::time::Instant::now();
    let outcome = run_setup(&setup);
    let took = t0.elapsed().as_secs_f64();
    match outcome {
        Ok(()) if dir.join(VENV_STAMP).exists() => {
            println!("robot: made the simulator's venv in {took:.1} s");
            sim_python(dir)
        }
        Ok(()) => Err(format!(
            "{} ended after {took:.1} s without finishing {}",
            setup.display(),
            dir.join(VENV_STAMP).display()
        )),
        Err(why) => Err(format!(
            "{} could not make the simulator's venv ({took:.1} s): {why}; fix that, then run bash {} (or the demo again, which runs it)",
            setup.display(),
            setup.display()
        )),
    }
}

/// Runs `bash setup`, its output shown indented as it comes; its last
/// line on stderr is the reason when it fails.
fn run_setup(setup: &Path) -> Result<(), String> {
    use std::io::BufRead;
    let mut child = Command::new("bash")
        .arg(setup)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run bash: {e}"))?;
    let err = child.stderr.take().map(|e| {
        std::thread::spawn(move || {
            let mut last = String::new();
            for line in std::io::BufReader::new(e).lines().map_while(Result::ok) {
                println!("  {line}");
                if !line.trim().is_empty() {
                    last = line;
                }
            }
            last
        })
    });
    if let Some(out) = child.stdout.take() {
        for line in std::io::BufReader::new(out).lines().map_while(Result::ok) {
            println!("  {line}");
        }
    }
    let status = child.wait().map_err(|e| format!("waiting for bash: {e}"))?;
    let last = err.and_then(|t| t.join().ok()).unwrap_or_default();
    if status.success() {
        return Ok(());
    }
    let last = last.trim();
    let why = last.strip_prefix("sim/setup.sh: ").unwrap_or(last);
    Err(match (why.is_empty(), status.code()) {
        (false, _) => why.to_string(),
        (true, Some(c)) => format!("it exited {c} without saying why"),
        (true, None) => "it was killed by a signal".into(),
    })
}

pub(super) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunError {
    let path = path.to_path_buf();
    move |error| RunError::Io { path, error }
}

pub(super) fn usage(msg: String) -> RunError {
    RunError::Client(ScenarioError::Unsupported(msg))
}

/// Starts `exe args`, output into `log`, on the cores of `cpu` (None:
/// every core, not this thread's pinning). It stops with this process
/// however that ends, killed too: SIGTERM when this process dies.
fn spawn(exe: &Path, args: &[String], log: &Path, cpu: Option<usize>) -> Result<Started, RunError> {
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
    let child = command.spawn().map_err(|error| RunError::Start {
        controller: exe.to_path_buf(),
        error,
    })?;
    Ok(Started(child))
}

/// What `robot --sim` starts: a controller and the simulator, each arm.
#[derive(Clone, Debug)]
pub struct RobotProcesses {
    /// `--sim-dir` (None: [`sim_dir`]'s default).
    pub sim_dir: Option<PathBuf>,
    /// The arm (`seed` or a model file) and its tip link.
    pub model: String,
    pub tip_link: Option<String>,
    pub controller_cpu: usize,
    pub sim_cpu: usize,
    /// The SCHED_FIFO priority of the simulator (`rtik_sim.py --priority`)
    /// and of the controller's loop (`--priority`).
    pub sim_priority: u32,
    /// The controller's watchdog limits, in periods (its `period_ns` is
    /// not used here).
    pub watchdog: crate::starved::Watchdog,
}

/// Starts `rtik-controller` (beside this binary) on `instance` and
/// `controller_cpu`, at home, its output in `dir/controller.log`.
pub(super) fn start_controller(
    instance: &str,
    controller_cpu: usize,
    dir: &Path,
) -> Result<Started, RunError> {
    let exe = std::env::current_exe().map_err(io_err(Path::new("/proc/self/exe")))?;
    let controller = exe.with_file_name("rtik-controller");
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let log = dir.join("controller.log");
    println!(
        "no controller on instance `{instance}`: starting {} (log: {})",
        controller.display(),
        log.display()
    );
    let args = [
        "run",
        "--instance",
        instance,
        "--cpu",
        &controller_cpu.to_string(),
        "--start",
        "home",
    ]
    .map(String::from);
    spawn(&controller, &args, &log, None)
}

/// Starts a controller (`--feedback state --clock <clock>`) and then the
/// simulator on `instance`, logs and the simulator's JSON in `dir`.
pub(super) fn start_robot(
    args: &RobotProcesses,
    clock: Clock,
    instance: &str,
    dir: &Path,
) -> Result<(Started, Started), RunError> {
    let sim = sim_dir(args.sim_dir.as_deref());
    let py = sim_python(&sim).map_err(usage)?;
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let exe = std::env::current_exe().map_err(io_err(Path::new("/proc/self/exe")))?;
    let controller = exe.with_file_name("rtik-controller");
    let mut ca: Vec<String> = ["run", "--instance", instance, "--feedback", "state"]
        .map(String::from)
        .into();
    ca.extend(["--clock".into(), clock.name().into()]);
    ca.extend(["--cpu".into(), args.controller_cpu.to_string()]);
    // The controller of a robot runs at a real-time priority, as its driver
    // does (refused, it says so and runs normally scheduled).
    ca.extend(["--priority".into(), args.sim_priority.to_string()]);
    // The watchdog's limits, stated (they are the defaults) because the
    // scenario weighs a fault against them.
    let w = &args.watchdog;
    ca.extend([
        "--state-timeout-periods".into(),
        w.state_timeout_periods.to_string(),
        "--max-state-age-periods".into(),
        w.max_state_age_periods.to_string(),
        "--max-missed-states".into(),
        w.max_missed_states.to_string(),
    ]);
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
        // What a robot driver gets: a real-time priority, and a wake-up
        // that polls the last 200 us before each deadline (docs/sim.md
        // has the measurement that chose it).
        "--priority".into(),
        args.sim_priority.to_string(),
        "--wake".into(),
        "spin".into(),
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
        "starting {} {} and the simulator on core {} at SCHED_FIFO {} (logs in {})",
        controller.display(),
        ca.join(" "),
        args.sim_cpu,
        args.sim_priority,
        dir.display()
    );
    let ctl = spawn(&controller, &ca, &dir.join("controller.log"), None)?;
    let sim = spawn(&py, &sa, &dir.join("sim.log"), Some(args.sim_cpu))?;
    Ok((ctl, sim))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A simulator folder of this test alone, with `rtik_sim.py` and, if
    /// given, a `setup.sh` of that text.
    fn sim_folder(name: &str, setup: Option<&str>) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rtik-prepare-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("rtik_sim.py"), "").unwrap();
        if let Some(text) = setup {
            std::fs::write(d.join("setup.sh"), text).unwrap();
        }
        d
    }

    #[test]
    fn a_missing_venv_is_made_by_the_setup_script() {
        let d = sim_folder(
            "made",
            Some("mkdir -p \"$(dirname \"$0\")/.venv/bin\"; touch \"$(dirname \"$0\")/.venv/bin/python\"; echo x > \"$(dirname \"$0\")/.venv/.rtik-requirements.sha256\"\n"),
        );
        assert_eq!(prepare_sim(&d).unwrap(), d.join(".venv/bin/python"));
        // Made once, it is taken as it is: a failing script is not run.
        std::fs::write(d.join("setup.sh"), "exit 1\n").unwrap();
        assert!(prepare_sim(&d).is_ok());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_setup_that_fails_gives_its_reason_and_what_to_do() {
        let d = sim_folder(
            "fails",
            Some("echo 'sim/setup.sh: no '\"'\"'nope'\"'\"' on PATH: install Python 3.10 or newer' >&2; exit 1\n"),
        );
        let e = prepare_sim(&d).unwrap_err();
        assert!(
            e.contains("no 'nope' on PATH: install Python 3.10 or newer")
                && e.contains("could not make the simulator's venv")
                && e.contains("then run bash"),
            "{e}"
        );
        // A venv left half-made (a python, no stamp) is made again.
        std::fs::create_dir_all(d.join(".venv/bin")).unwrap();
        std::fs::write(d.join(".venv/bin/python"), "").unwrap();
        assert!(prepare_sim(&d).is_err(), "the failing script ran again");
        // A script that ends well without finishing the venv is no success.
        std::fs::write(d.join("setup.sh"), "exit 0\n").unwrap();
        assert!(prepare_sim(&d).unwrap_err().contains("without finishing"));
        // Silent failures still say something.
        std::fs::write(d.join("setup.sh"), "exit 4\n").unwrap();
        assert!(prepare_sim(&d)
            .unwrap_err()
            .contains("exited 4 without saying why"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn no_simulator_or_no_setup_script_says_so() {
        let d = sim_folder("nosetup", None);
        assert!(prepare_sim(&d).unwrap_err().contains("missing, and so is"));
        std::fs::remove_file(d.join("rtik_sim.py")).unwrap();
        assert!(prepare_sim(&d).unwrap_err().contains("--sim-dir"));
        let _ = std::fs::remove_dir_all(&d);
    }
}
