//! A client's connection to one controller instance.

use std::time::Duration;

use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::ClientError;
use crate::limits::CommandLimits;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use rtik_shared_types::{
    monotonic_ns, node, open_joint_state_service, wait_for_controller, wait_for_model,
    ControllerState, Frame, JointCommand, JointState, Kind, ObserverPorts, PortsError, Status,
    Target, Task, JOINT_STATE_QOS,
};

/// Connections made by this process (the low half of each client id).
static CONNECTIONS: AtomicU64 = AtomicU64::new(0);

/// A received command with the client's receive time.
#[derive(Clone, Copy, Debug)]
pub struct Received {
    pub command: JointCommand,
    /// `command.state`, decoded (an unknown value is refused on receipt).
    pub state: ControllerState,
    pub receive_ns: u64,
}

/// A publisher of targets (on `I/target` or `I/halt`).
type TargetPublisher = Publisher<ipc::Service, Target, ()>;

/// Ports to one instance, with a heartbeat on the command stream.
pub struct Connection {
    pub instance: String,
    pub heartbeat: Duration,
    /// The controller's model, rebuilt from its announcement.
    model: rtik_kinematics::Model,
    /// The announcement's hash (equal models, equal hashes).
    model_hash: u64,
    /// The limits every command keeps, from the same announcement.
    limits: CommandLimits,
    ports: ObserverPorts,
    /// `<instance>/target`: none for an observer ([`Connection::observe`]).
    /// `I/target` and `I/halt` (none for an observer).
    targets: Option<(TargetPublisher, TargetPublisher)>,
    /// Set on every target sent: this process's id times 2^32 plus the
    /// connection's number in it.
    client_id: u64,
    _node: Node<ipc::Service>,
    last_heard_ns: u64,
    last_status: Option<Status>,
    next_sequence: u64,
    capturer: Option<Capturer>,
}

/// What [`Connection::capture`] keeps: every command received and every
/// joint state the robot driver published, observed on `<instance>/joint_state`
/// by a subscriber (no publisher slot taken).
struct Capturer {
    states: iceoryx2::port::subscriber::Subscriber<ipc::Service, JointState, ()>,
    commands: Vec<JointCommand>,
    joint_states: Vec<JointState>,
}

/// What was captured since [`Connection::capture`] (or the last take).
#[derive(Clone, Debug, Default)]
pub struct Capture {
    /// Every command received, in order.
    pub commands: Vec<JointCommand>,
    /// Every joint state received, in order.
    pub states: Vec<JointState>,
}

impl Connection {
    /// Opens the services and waits (up to `heartbeat`) for a running
    /// controller: its first Status after a command, or one that says
    /// `waiting` (a controller with feedback `state` before its first joint
    /// state publishes no command).
    pub fn open(instance: &str, heartbeat: Duration) -> Result<Connection, ClientError> {
        Connection::connect(instance, heartbeat, true)
    }

    /// As [`Connection::open`], but subscribers only: it cannot send, and
    /// takes none of the instance's target publisher slots (a monitor, a
    /// recorder).
    pub fn observe(instance: &str, heartbeat: Duration) -> Result<Connection, ClientError> {
        Connection::connect(instance, heartbeat, false)
    }

    fn connect(
        instance: &str,
        heartbeat: Duration,
        publish: bool,
    ) -> Result<Connection, ClientError> {
        set_log_level_from_env_or(LogLevel::Error);
        let node = node(None).map_err(ClientError::Ports)?;
        let ports = ObserverPorts::open(&node, instance).map_err(ClientError::Ports)?;
        let publisher = |service: Result<rtik_shared_types::TargetService, _>, name: String| {
            service
                .map_err(|e: rtik_shared_types::ServiceError| ClientError::Ports(e.into()))?
                .publisher_builder()
                .create()
                .map_err(|error| {
                    ClientError::Ports(PortsError::Publisher {
                        service: name,
                        error,
                    })
                })
        };
        let targets = if publish {
            let targets = publisher(
                rtik_shared_types::open_target_service(&node, instance),
                rtik_shared_types::target_service_name(instance),
            )?;
            let halts = publisher(
                rtik_shared_types::open_halt_service(&node, instance),
                rtik_shared_types::halt_service_name(instance),
            )?;
            Some((targets, halts))
        } else {
            None
        };
        let first = wait_for_controller(&ports.commands, &ports.status, instance, heartbeat)
            .map_err(ClientError::Wait)?;
        let info = wait_for_model(&ports.model, instance, heartbeat).map_err(ClientError::Wait)?;
        let model = rtik_kinematics::Model::from_wire(&info).map_err(|e| ClientError::Model {
            instance: instance.to_string(),
            error: e.to_string(),
        })?;
        let limits = CommandLimits::of(&info);
        let mut c = Connection {
            instance: instance.to_string(),
            heartbeat,
            model,
            model_hash: info.hash,
            limits,
            ports,
            targets,
            client_id: (u64::from(std::process::id()) << 32)
                | (CONNECTIONS.fetch_add(1, Ordering::Relaxed) + 1),
            _node: node,
            last_heard_ns: monotonic_ns(),
            last_status: Some(first),
            next_sequence: 1,
            capturer: None,
        };
        // The newest Status says where the sequence numbers stand.
        c.next_sequence = first.target_sequence + 1;
        Ok(c)
    }

    /// The controller's model (its FK, limits and reach).
    pub fn model(&self) -> &rtik_kinematics::Model {
        &self.model
    }

    /// The hash of the controller's model announcement: two instances
    /// with equal hashes serve the same model.
    pub fn model_hash(&self) -> u64 {
        self.model_hash
    }

    /// The limits every command of the controller keeps.
    pub fn limits(&self) -> &CommandLimits {
        &self.limits
    }

    /// A fresh target sequence number.
    pub fn next_sequence(&mut self) -> u64 {
        let s = self.next_sequence;
        self.next_sequence += 1;
        s
    }

    /// This connection's client id (in every target it sends).
    pub fn client_id(&self) -> u64 {
        self.client_id
    }

    /// Sends `t` with this connection's client id.
    pub fn send(&self, mut t: Target) -> Result<(), ClientError> {
        let Some((targets, halts)) = &self.targets else {
            return Err(ClientError::Observer);
        };
        t.client_id = self.client_id;
        rtik_shared_types::send_target(targets, halts, &t)
            .map_err(|e| ClientError::Transport(format!("send target: {e:?}")))
    }

    /// Sends a tip-position goal (in the base frame, the model's units);
    /// its sequence number.
    pub fn send_position(&mut self, p: [f64; 3]) -> Result<u64, ClientError> {
        let seq = self.next_sequence();
        self.send(Target::position(seq, monotonic_ns(), p))?;
        Ok(seq)
    }

    /// Waits for the first command that has finished target `seq`:
    /// converged, or unreachable (holding at the nearest point it found).
    /// [`ClientError::Faulted`] if the controller faults meanwhile.
    pub fn wait_finished(&mut self, seq: u64) -> Result<Received, ClientError> {
        let me = self.client_id;
        self.wait_command(|c| {
            c.command.serves(me, seq)
                && matches!(
                    c.state,
                    ControllerState::Converged | ControllerState::Unreachable
                )
        })
    }

    /// Sends a joint-posture goal (one value per joint of the model); its
    /// sequence number.
    pub fn send_joints(&mut self, q: &[f64]) -> Result<u64, ClientError> {
        let seq = self.next_sequence();
        self.send(Target::joints(seq, monotonic_ns(), q))?;
        Ok(seq)
    }

    /// Sends one sample of a twist stream (`[vx, vy, vz, wx, wy, wz]` in
    /// `frame`; `timeout_ns` 0: the controller's default); its sequence
    /// number. Send the next within the timeout or the arm ramps to rest.
    pub fn send_twist(
        &mut self,
        task: Task,
        frame: Frame,
        twist: [f64; 6],
        timeout_ns: u64,
    ) -> Result<u64, ClientError> {
        let seq = self.next_sequence();
        self.send(Target::twist(
            seq,
            monotonic_ns(),
            task,
            frame,
            twist,
            timeout_ns,
        ))?;
        Ok(seq)
    }

    /// Sends one sample of a jog stream (joint velocities per second, one
    /// per joint); its sequence number.
    pub fn send_jog(&mut self, qdot: &[f64], timeout_ns: u64) -> Result<u64, ClientError> {
        let seq = self.next_sequence();
        self.send(Target::jog(seq, monotonic_ns(), qdot, timeout_ns))?;
        Ok(seq)
    }

    /// Sends a halt: the arm brakes within its limits and holds until
    /// [`Connection::send_resume`].
    pub fn send_halt(&mut self) -> Result<u64, ClientError> {
        let seq = self.next_sequence();
        self.send(Target::of_kind(Kind::Halt, seq, monotonic_ns()))?;
        Ok(seq)
    }

    /// Sends a resume: ends a halt (an unfinished goal goes on).
    pub fn send_resume(&mut self) -> Result<u64, ClientError> {
        let seq = self.next_sequence();
        self.send(Target::of_kind(Kind::Resume, seq, monotonic_ns()))?;
        Ok(seq)
    }

    /// Sends a speed override (0 to 1; the controller rejects others).
    pub fn send_override(&mut self, factor: f64) -> Result<u64, ClientError> {
        let seq = self.next_sequence();
        self.send(Target::speed_override(seq, monotonic_ns(), factor))?;
        Ok(seq)
    }

    /// Sends a joints goal and waits for the command that shows it
    /// converged; `None` when none did within `patience_ns` of trajectory
    /// time (the commands' `trajectory_time_ns`, so a stalled machine does
    /// not cut it short): rejected, or not reached. `each` sees every
    /// command on the way.
    pub fn go_to_joints(
        &mut self,
        q: &[f64],
        patience_ns: u64,
        mut each: impl FnMut(&Received),
    ) -> Result<Option<Received>, ClientError> {
        let seq = self.send_joints(q)?;
        let me = self.client_id;
        let mut first = None::<u64>;
        let done = self.wait_command(|c| {
            each(c);
            let t0 = *first.get_or_insert(c.command.trajectory_time_ns);
            (c.command.serves(me, seq) && c.state == ControllerState::Converged)
                || c.command.trajectory_time_ns.saturating_sub(t0) > patience_ns
        })?;
        Ok(
            (done.command.serves(me, seq) && done.state == ControllerState::Converged)
                .then_some(done),
        )
    }

    /// From now on keeps every command received and every joint state on
    /// `<instance>/joint_state` (a subscriber of its own, drained at each
    /// poll for a command), until [`Connection::take_capture`]. Whatever
    /// scenario runs meanwhile is captured without knowing it.
    pub fn capture(&mut self) -> Result<(), ClientError> {
        if self.capturer.is_some() {
            return Ok(());
        }
        let service = open_joint_state_service(&self._node, &self.instance)
            .map_err(|e| ClientError::Ports(PortsError::from(e)))?;
        let states = service
            .subscriber_builder()
            .buffer_size(JOINT_STATE_QOS.subscriber_buffer)
            .create()
            .map_err(|error| {
                ClientError::Ports(PortsError::Subscriber {
                    service: rtik_shared_types::joint_state_service_name(&self.instance),
                    error,
                })
            })?;
        self.capturer = Some(Capturer {
            states,
            commands: Vec::with_capacity(64 * 1024),
            joint_states: Vec::with_capacity(64 * 1024),
        });
        Ok(())
    }

    /// What was captured so far; capturing goes on into empty buffers.
    pub fn take_capture(&mut self) -> Capture {
        self.drain_states();
        match &mut self.capturer {
            Some(r) => Capture {
                commands: std::mem::take(&mut r.commands),
                states: std::mem::take(&mut r.joint_states),
            },
            None => Capture::default(),
        }
    }

    fn drain_states(&mut self) {
        if let Some(r) = &mut self.capturer {
            while let Ok(Some(s)) = r.states.receive() {
                r.joint_states.push(*s.payload());
            }
        }
    }

    /// The next command, if one is waiting; `ControllerGone` once the
    /// stream has been silent for longer than the heartbeat timeout.
    pub fn poll_command(&mut self) -> Result<Option<Received>, ClientError> {
        self.drain_states();
        match self.ports.commands.receive() {
            Ok(Some(s)) => {
                let receive_ns = monotonic_ns();
                self.last_heard_ns = receive_ns;
                if let Some(r) = &mut self.capturer {
                    r.commands.push(*s.payload());
                }
                Ok(Some(Received {
                    command: *s.payload(),
                    state: s.state()?,
                    receive_ns,
                }))
            }
            Ok(None) => {
                let mut silent = monotonic_ns().saturating_sub(self.last_heard_ns);
                if silent > self.heartbeat.as_nanos() as u64 && self.status_came() {
                    // A controller waiting for its first joint state
                    // publishes Status only.
                    silent = 0;
                }
                if silent > self.heartbeat.as_nanos() as u64 {
                    Err(ClientError::ControllerGone {
                        instance: self.instance.clone(),
                        silent_for: Duration::from_nanos(silent),
                    })
                } else {
                    Ok(None)
                }
            }
            Err(e) => Err(ClientError::Transport(format!("receive: {e:?}"))),
        }
    }

    /// After [`ClientError::ControllerGone`]: waits up to `timeout` for
    /// commands to come again (a restarted controller's new publisher
    /// connects to these same ports).
    pub fn wait_return(&mut self, timeout: Duration) -> Result<Received, ClientError> {
        let t0 = monotonic_ns();
        loop {
            match self.ports.commands.receive() {
                Ok(Some(s)) => {
                    let receive_ns = monotonic_ns();
                    self.last_heard_ns = receive_ns;
                    return Ok(Received {
                        command: *s.payload(),
                        state: s.state()?,
                        receive_ns,
                    });
                }
                Ok(None) => {}
                Err(e) => return Err(ClientError::Transport(format!("receive: {e:?}"))),
            }
            let waited = monotonic_ns() - t0;
            if waited > timeout.as_nanos() as u64 {
                return Err(ClientError::ControllerGone {
                    instance: self.instance.clone(),
                    silent_for: Duration::from_nanos(waited),
                });
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// Busy-polls until a command satisfying `pred` arrives.
    /// [`ClientError::Faulted`] at the first command in `fault` that `pred`
    /// does not take: a faulted controller holds until a reset, so no
    /// other state would come.
    pub fn wait_command(
        &mut self,
        mut pred: impl FnMut(&Received) -> bool,
    ) -> Result<Received, ClientError> {
        loop {
            if let Some(r) = self.poll_command()? {
                if pred(&r) {
                    return Ok(r);
                }
                if r.state == ControllerState::Fault {
                    // The Status of the change goes out in the same tick:
                    // give it a moment to arrive, for its reason.
                    let t0 = monotonic_ns();
                    let mut st = self.poll_status();
                    while st.is_none_or(|s| s.state != ControllerState::Fault as u32)
                        && monotonic_ns() - t0 < 100_000_000
                    {
                        std::thread::sleep(Duration::from_millis(1));
                        st = self.poll_status();
                    }
                    let reason = st
                        .and_then(|s| rtik_shared_types::FaultReason::try_from(s.fault_reason).ok())
                        .map_or("?", |f| f.name());
                    return Err(ClientError::Faulted {
                        instance: self.instance.clone(),
                        reason: reason.to_string(),
                    });
                }
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// Drains status messages; returns the newest seen so far.
    pub fn poll_status(&mut self) -> Option<Status> {
        self.status_came();
        self.last_status
    }

    /// Takes the Status samples waiting; whether there was one (it counts
    /// as hearing from the controller).
    fn status_came(&mut self) -> bool {
        let mut came = false;
        while let Ok(Some(s)) = self.ports.status.receive() {
            self.last_status = Some(*s.payload());
            came = true;
        }
        if came {
            self.last_heard_ns = monotonic_ns();
        }
        came
    }
}
