//! A robot driver for the tests, in a thread of the test process: it
//! follows the newest `JointCommand` exactly (position and velocity), as
//! an ideal arm would, publishes a `JointState` every millisecond on
//! absolute deadlines and notifies `I/joint_state_ready`. Without commands
//! it holds where it is, at rest (a position-controlled arm holds its last
//! setpoint). It can be paused (it publishes nothing, as a stopped driver).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use rtik_shared_types::{monotonic_ns, JointState, MAX_JOINTS, STATE_POSITION, STATE_VELOCITY};

const PERIOD_NS: u64 = 1_000_000;

#[derive(Default)]
struct Control {
    stop: AtomicBool,
    paused: AtomicBool,
    published: AtomicU64,
}

/// A running test driver; stopped when dropped.
pub struct Driver {
    control: Arc<Control>,
    thread: Option<JoinHandle<()>>,
}

impl Driver {
    /// Starts driving `instance`'s arm, at rest at `q` until commands come.
    pub fn start(instance: &str, q: &[f64]) -> Driver {
        let control = Arc::new(Control::default());
        let (c, instance, start) = (Arc::clone(&control), instance.to_string(), q.to_vec());
        let thread = std::thread::spawn(move || drive(&instance, &start, &c));
        Driver {
            control,
            thread: Some(thread),
        }
    }

    /// Stops (or resumes) publishing: the driver goes silent, its arm
    /// holds where it is.
    pub fn pause(&self, paused: bool) {
        self.control.paused.store(paused, Ordering::SeqCst);
    }

    /// States published so far.
    pub fn published(&self) -> u64 {
        self.control.published.load(Ordering::SeqCst)
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        self.control.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn drive(instance: &str, start: &[f64], control: &Control) {
    let node = rtik_shared_types::node(None).expect("driver node");
    let states = rtik_shared_types::open_joint_state_service(&node, instance)
        .expect("joint_state service")
        .publisher_builder()
        .create()
        .expect("joint_state publisher");
    let ready = rtik_shared_types::open_joint_state_ready_service(&node, instance)
        .expect("joint_state_ready service")
        .notifier_builder()
        .create()
        .expect("joint_state_ready notifier");
    let commands = rtik_shared_types::open_command_service(&node, instance)
        .expect("command service")
        .subscriber_builder()
        .buffer_size(rtik_shared_types::COMMAND_QOS.subscriber_buffer)
        .create()
        .expect("command subscriber");
    let n = start.len();
    let (mut q, mut qd) = ([0.0; MAX_JOINTS], [0.0; MAX_JOINTS]);
    q[..n].copy_from_slice(start);
    let (mut sequence, mut next) = (0u64, monotonic_ns());
    while !control.stop.load(Ordering::SeqCst) {
        next += PERIOD_NS;
        let now = monotonic_ns();
        if next > now {
            std::thread::sleep(Duration::from_nanos(next - now));
        } else {
            next = now;
        }
        let mut commanded = false;
        while let Ok(Some(c)) = commands.receive() {
            let c = c.payload();
            q[..n].copy_from_slice(&c.q[..n]);
            qd[..n].copy_from_slice(&c.qdot[..n]);
            commanded = true;
        }
        if !commanded {
            // No new command this period: the arm holds its last setpoint.
            qd = [0.0; MAX_JOINTS];
        }
        if control.paused.load(Ordering::SeqCst) {
            continue;
        }
        sequence += 1;
        let s = JointState {
            joint_count: n as u32,
            sequence,
            stamp_ns: monotonic_ns(),
            valid: STATE_POSITION | STATE_VELOCITY,
            position: q,
            velocity: qd,
            ..JointState::default()
        };
        let _ = states.send_copy(s);
        let _ = ready.notify();
        control.published.fetch_add(1, Ordering::SeqCst);
    }
}
