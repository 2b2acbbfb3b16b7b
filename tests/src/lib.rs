//! Helpers for rtik's cross-process integration tests: start the real
//! `rtik-controller` and `rtik-client` binaries (every one through [`Proc`]),
//! the controller on an instance of its own, talk to it over real iceoryx2
//! shared memory, and never leave a process behind (a hung one is killed
//! when its handle drops, or when a wait on it runs out of patience).
//!
//! Timeouts here only guard against hangs; no test asserts a speed.

use std::io::{BufRead, Read};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use rtik_shared_types::{ClientPorts, JointCommand, ModelInfo, Status, Target};

pub mod driver;
pub mod limits;
pub mod scenario;

/// Tests that run busy-polling client processes take turns: on two cores,
/// several at once would starve the controllers they measure. Poison is
/// ignored (a failed test must not fail the next).
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// A generous bound for anything to happen: only a hang guard.
pub const PATIENCE: Duration = Duration::from_secs(60);

/// The workspace's build output folder (`target/<profile>`), found from the
/// test executable (`target/<profile>/deps/<test>`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent()
        .and_then(|deps| deps.parent())
        .expect("target/<profile>/deps")
        .to_path_buf()
}

/// Path of a workspace binary; cargo builds them before running tests.
pub fn binary(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    assert!(
        p.exists(),
        "{} not built: run the suite with `cargo test --workspace --release`",
        p.display()
    );
    p
}

/// An instance name of this test alone.
pub fn instance(test: &str) -> String {
    format!("t{}-{test}", std::process::id())
}

/// What a finished process left: its exit code (None if a signal ended it)
/// and all it printed.
#[derive(Debug)]
pub struct Finished {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

/// One output stream of a [`Proc`], read by a thread of its own as it
/// comes, so a chatty process never blocks on a full pipe.
struct Drained {
    text: Arc<Mutex<String>>,
    reader: JoinHandle<()>,
}

impl Drained {
    fn new(stream: impl Read + Send + 'static) -> Drained {
        let text = Arc::new(Mutex::new(String::new()));
        let into = Arc::clone(&text);
        let reader = std::thread::spawn(move || {
            let mut r = std::io::BufReader::new(stream);
            let mut line = Vec::new();
            while r
                .read_until(b'\n', &mut line)
                .map(|n| n > 0)
                .unwrap_or(false)
            {
                into.lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push_str(&String::from_utf8_lossy(&line));
                line.clear();
            }
        });
        Drained { text, reader }
    }

    fn text(&self) -> String {
        self.text.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

/// A process of ours (a workspace binary), killed (SIGKILL) and reaped if
/// still running when its handle drops. Every wait on it is hang-guarded:
/// after [`PATIENCE`] (plus what the caller adds) it is killed and the test
/// panics, naming the binary and its arguments.
pub struct Proc {
    child: Child,
    /// The binary's name and its arguments, for messages.
    what: String,
    out: Drained,
    err: Drained,
}

impl Proc {
    /// Starts the workspace binary `binary_name` with `args`.
    pub fn start(binary_name: &str, args: &[&str]) -> Proc {
        Proc::start_with(binary(binary_name), args, &[], None)
    }

    /// Starts `exe` with `args`, extra environment variables, and, if given,
    /// as another user (`(uid, gid)`).
    pub fn start_with(
        exe: impl AsRef<Path>,
        args: &[&str],
        env: &[(&str, &str)],
        user: Option<(u32, u32)>,
    ) -> Proc {
        let exe = exe.as_ref();
        let mut what = exe.file_name().map_or_else(
            || exe.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        for a in args {
            what.push(' ');
            what.push_str(a);
        }
        let mut cmd = Command::new(exe);
        cmd.args(args)
            .envs(env.iter().copied())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        if let Some((uid, gid)) = user {
            cmd.uid(uid).gid(gid);
            what.push_str(&format!(" (as uid {uid}, gid {gid})"));
        }
        let mut child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("could not start `{what}`: {e}"));
        let out = Drained::new(child.stdout.take().expect("piped stdout"));
        let err = Drained::new(child.stderr.take().expect("piped stderr"));
        Proc {
            child,
            what,
            out,
            err,
        }
    }

    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(self.pid(), sig) };
    }

    /// SIGSTOP, returning once every thread is stopped: the signal is
    /// delivered asynchronously, so a thread may run on after kill(2).
    pub fn pause(&self) {
        self.signal(libc::SIGSTOP);
        let tasks = format!("/proc/{}/task", self.pid());
        let guard = std::time::Instant::now();
        loop {
            let states: Vec<String> = std::fs::read_dir(&tasks)
                .map(|d| {
                    d.flatten()
                        .filter_map(|t| std::fs::read_to_string(t.path().join("stat")).ok())
                        .filter_map(|s| s.rsplit_once(')').map(|(_, r)| r.trim().to_string()))
                        .filter_map(|r| r.split_whitespace().next().map(str::to_string))
                        .collect()
                })
                .unwrap_or_default();
            if !states.is_empty() && states.iter().all(|s| s == "T" || s == "t") {
                return;
            }
            assert!(
                guard.elapsed() < Duration::from_secs(60),
                "`{}` did not stop after SIGSTOP: thread states {states:?}",
                self.what
            );
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Whether the process has not exited.
    pub fn is_running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// What it has printed to stdout so far.
    pub fn stdout(&self) -> String {
        self.out.text()
    }

    /// What it has printed to stderr so far.
    pub fn stderr(&self) -> String {
        self.err.text()
    }

    /// Waits for exit and for the end of its output; returns the exit code
    /// (None if a signal ended it). After `PATIENCE + extra` it is killed
    /// and this panics: only a hang guard.
    pub fn wait_within(&mut self, extra: Duration) -> Option<i32> {
        let patience = PATIENCE + extra;
        let t0 = Instant::now();
        let status = loop {
            match self.child.try_wait() {
                Ok(Some(status)) => break status,
                Ok(None) => {}
                Err(e) => panic!("waiting for `{}`: {e}", self.what),
            }
            if t0.elapsed() > patience {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!(
                    "`{}` did not exit within {patience:?}; killed it\n{}",
                    self.what,
                    self.tails()
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        // The readers end at the end of the pipes, having read every line.
        let exited = Instant::now();
        while !(self.out.reader.is_finished() && self.err.reader.is_finished()) {
            assert!(
                exited.elapsed() < PATIENCE,
                "`{}` exited but its output did not end within {PATIENCE:?} \
                 (does a process it started hold the pipes?)\n{}",
                self.what,
                self.tails()
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        status.code()
    }

    /// [`Proc::wait_within`], then all it printed.
    pub fn finish_within(mut self, extra: Duration) -> Finished {
        let code = self.wait_within(extra);
        Finished {
            code,
            stdout: self.stdout(),
            stderr: self.stderr(),
        }
    }

    /// [`Proc::finish_within`] with no more than `PATIENCE`.
    pub fn finish(self) -> Finished {
        self.finish_within(Duration::ZERO)
    }

    /// The last lines of both outputs, for a panic message.
    fn tails(&self) -> String {
        fn tail(text: &str) -> String {
            let lines: Vec<&str> = text.lines().collect();
            lines[lines.len().saturating_sub(20)..].join("\n")
        }
        format!(
            "--- stdout (end) ---\n{}\n--- stderr (end) ---\n{}",
            tail(&self.stdout()),
            tail(&self.stderr())
        )
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Runs the workspace binary `binary_name` with `args` to its end
/// (hang-guarded: killed, and a panic, after `PATIENCE`).
pub fn run(binary_name: &str, args: &[&str]) -> Finished {
    Proc::start(binary_name, args).finish()
}

/// A running controller (a [`Proc`]): killed if still alive on drop.
pub struct Controller {
    proc: Proc,
    pub instance: String,
}

impl Controller {
    /// Starts `rtik-controller run --instance <instance> <args>`.
    pub fn start(instance: &str, args: &[&str]) -> Controller {
        Controller::start_with_env(instance, args, &[])
    }

    /// [`Controller::start`] with extra environment variables.
    pub fn start_with_env(instance: &str, args: &[&str], env: &[(&str, &str)]) -> Controller {
        let mut all = vec!["run", "--instance", instance];
        all.extend_from_slice(args);
        Controller {
            proc: Proc::start_with(binary("rtik-controller"), &all, env, None),
            instance: instance.to_string(),
        }
    }

    pub fn pid(&self) -> i32 {
        self.proc.pid()
    }

    pub fn signal(&self, sig: i32) {
        self.proc.signal(sig);
    }

    /// SIGSTOP, returning once every thread of the controller is stopped.
    pub fn pause(&self) {
        self.proc.pause();
    }

    /// Whether the process has not exited.
    pub fn is_running(&mut self) -> bool {
        self.proc.is_running()
    }

    pub fn stdout(&self) -> String {
        self.proc.stdout()
    }

    pub fn stderr(&self) -> String {
        self.proc.stderr()
    }

    /// Waits for exit (killing it after `PATIENCE`); returns the exit code
    /// (None if killed by a signal).
    pub fn wait(&mut self) -> Option<i32> {
        self.proc.wait_within(Duration::ZERO)
    }
}

/// A test client: publishes targets, receives commands and status.
pub struct Client {
    pub node: Node<ipc::Service>,
    pub targets: Publisher<ipc::Service, Target, ()>,
    pub halts: Publisher<ipc::Service, Target, ()>,
    pub commands: Subscriber<ipc::Service, JointCommand, ()>,
    pub status: Subscriber<ipc::Service, Status, ()>,
    pub model: Subscriber<ipc::Service, ModelInfo, ()>,
}

impl Client {
    pub fn new(instance: &str) -> Client {
        set_log_level(LogLevel::Error);
        let node = rtik_shared_types::node(None).expect("node");
        let ports = ClientPorts::open(&node, instance).expect("client ports");
        Client {
            node,
            targets: ports.targets,
            halts: ports.halts,
            commands: ports.commands,
            status: ports.status,
            model: ports.model,
        }
    }

    pub fn send(&self, t: Target) {
        rtik_shared_types::send_target(&self.targets, &self.halts, &t).expect("send target");
    }

    /// Receives commands until one satisfies `pred` (panics after PATIENCE).
    pub fn command_until(
        &self,
        what: &str,
        mut pred: impl FnMut(&JointCommand) -> bool,
    ) -> JointCommand {
        let t0 = Instant::now();
        loop {
            while let Ok(Some(s)) = self.commands.receive() {
                if pred(s.payload()) {
                    return *s.payload();
                }
            }
            assert!(
                t0.elapsed() < PATIENCE,
                "no command {what} within {PATIENCE:?}"
            );
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// The newest command: drains what is buffered (waiting for one if none).
    pub fn latest_command(&self) -> JointCommand {
        let mut newest = self.command_until("at all", |_| true);
        while let Ok(Some(s)) = self.commands.receive() {
            newest = *s.payload();
        }
        newest
    }

    /// Receives status messages until one satisfies `pred`.
    pub fn status_until(&self, what: &str, mut pred: impl FnMut(&Status) -> bool) -> Status {
        let t0 = Instant::now();
        loop {
            while let Ok(Some(s)) = self.status.receive() {
                if pred(s.payload()) {
                    return *s.payload();
                }
            }
            assert!(
                t0.elapsed() < PATIENCE,
                "no status {what} within {PATIENCE:?}"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}
