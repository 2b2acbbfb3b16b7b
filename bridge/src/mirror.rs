//! The bridge on the far side: a local instance made of a bridged one. The
//! commands, status and model from Zenoh are published on the local
//! instance's services as a controller would; the local targets go out to
//! Zenoh. Any rtik client connects to the local instance unchanged.

use std::time::Duration;

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use rtik_shared_types::{
    monotonic_ns, node, ControllerPorts, JointCommand, ModelInfo, RejectReason, Status, Target,
    WireBytes,
};
use zenoh::handlers::FifoChannel;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

use crate::key;
use crate::loops::{self, Role};
use crate::net::{check_prefix, BridgeError, Link, Security};
use crate::payload::decode;
use crate::watch::{Change, Refusals};
use rtik_shared_types::TickGaps;

/// Flags of `rtik-bridge mirror`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The Zenoh key prefix of the bridged instance (its serving bridge's
    /// `--prefix`, by default `rtik/<its instance>`).
    #[arg(long)]
    pub prefix: String,
    /// The local instance to make (no controller may serve it).
    #[arg(long)]
    pub instance: String,
    /// The serving bridge's identity (its certificate's common name): the
    /// one peer whose commands, status and model are taken, and the one
    /// the targets go to. Needed with mutual TLS.
    #[arg(long, value_name = "CN")]
    pub serving_bridge: Option<String>,
    #[command(flatten)]
    pub link: Link,
}

/// What a mirroring bridge forwarded and refused.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Counts {
    /// Commands from Zenoh published on the local instance.
    pub commands: u64,
    /// Ticks missing from the command stream as it came over Zenoh.
    pub missed_ticks: u64,
    /// Status published locally.
    pub status: u64,
    /// Models published locally.
    pub models: u64,
    /// Samples from Zenoh refused: of the wrong size or layout, or not
    /// stamped by the serving bridge (crate::stamp).
    pub refused: u64,
    /// Models refused: another hash than the first one taken.
    pub models_refused: u64,
    /// Local targets put on Zenoh.
    pub targets: u64,
    /// Local targets refused (another layout).
    pub targets_refused: u64,
    /// Local targets (halts too) not sent: no serving bridge was reachable.
    /// Each is told to its sender in a Status of the mirror's own.
    pub targets_unreachable: u64,
    /// Puts Zenoh failed.
    pub put_errors: u64,
    /// Messages Zenoh's access list refused, from and to every peer.
    pub access_refused: u64,
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} command(s) ({} tick(s) missed), {} status, {} model(s) in, {} refused, {} model(s) of another hash refused; {} target(s) out, {} refused, {} not sent (no serving bridge); {} put error(s); {} message(s) refused by the access list",
            self.commands, self.missed_ticks, self.status, self.models, self.refused, self.models_refused, self.targets, self.targets_refused, self.targets_unreachable, self.put_errors, self.access_refused
        )
    }
}

/// The access list of a mirror: none under `--insecure`, else only the
/// serving bridge it names.
fn access(args: &Args) -> Result<Option<serde_json::Value>, BridgeError> {
    match (args.link.net.security()?, &args.serving_bridge) {
        (Security::Insecure, None) => Ok(None),
        (Security::Insecure, Some(_)) => Err(BridgeError::Config(
            "--serving-bridge names a certificate identity: it needs mutual TLS (--ca, --cert, --key), not --insecure".into(),
        )),
        (Security::MutualTls { .. }, None) => Err(BridgeError::Config(
            "no --serving-bridge: name the serving bridge's identity (the common name of its certificate), the one peer this mirror takes the arm from".into(),
        )),
        (Security::MutualTls { .. }, Some(cn)) => {
            crate::access::mirror(&args.prefix, cn).map(Some)
        }
    }
}

/// How often the model is asked for until one comes.
const MODEL_QUERY_EVERY_NS: u64 = 1_000_000_000;

/// Runs until `stop()` says so; what was forwarded. Logs to stderr.
pub fn run(args: &Args, stop: &dyn Fn() -> bool) -> Result<Counts, BridgeError> {
    let prefix = args.prefix.as_str();
    check_prefix(prefix)?;
    rtik_shared_types::check_instance(&args.instance)
        .map_err(|e| BridgeError::Config(e.to_string()))?;
    // The links' flags, certificates and access, before anything is opened.
    let access = access(args)?;
    args.link.net.config(access.as_ref())?;
    set_log_level_from_env_or(LogLevel::Error);
    let instance = args.instance.as_str();
    let node = node(Some(&loops::node_name(Role::Mirror, instance)))?;
    loops::refuse_a_loop(&node, Role::Mirror, instance)?;
    // The controller's side of the local instance: the sole publisher of
    // commands, status and model, the subscriber of targets.
    let local = ControllerPorts::open(&node, instance)?;

    if let Some(w) = args.link.net.warning() {
        eprintln!("rtik-bridge mirror: {w}");
    }
    let session = args.link.net.open(access.as_ref())?;
    eprintln!("rtik-bridge mirror: {}", args.link.net.describe());
    if let Some(cn) = &args.serving_bridge {
        eprintln!(
            "rtik-bridge mirror: takes the arm only from serving bridge `{cn}`, and sends targets only to it"
        );
    }
    let z = |e: zenoh::Error| BridgeError::Zenoh(format!("Zenoh, on `{prefix}`: {e}"));
    // Once running, a Zenoh failure is a failure while running (exit 1).
    let lost = |e: zenoh::Error| BridgeError::Transport(format!("Zenoh, on `{prefix}`: {e}"));
    let (k_target, k_command, k_status, k_model) = (
        key(prefix, "target"),
        key(prefix, "command"),
        key(prefix, "status"),
        key(prefix, "model"),
    );
    let commands_in = session
        .declare_subscriber(&k_command)
        .with(FifoChannel::new(2048))
        .wait()
        .map_err(z)?;
    let status_in = session
        .declare_subscriber(&k_status)
        .with(FifoChannel::new(256))
        .wait()
        .map_err(z)?;
    let model_in = session
        .declare_subscriber(&k_model)
        .with(FifoChannel::new(16))
        .wait()
        .map_err(z)?;
    // A goal must not be lost: targets block on a congested link (this
    // process waits, the controller does not).
    let targets_out = session
        .declare_publisher(k_target.clone())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(z)?;
    eprintln!(
        "rtik-bridge mirror: Zenoh `{prefix}` as local instance `{instance}` (zid {}); asking for its model",
        session.zid()
    );

    let poll = args.link.poll();
    let own = session.zid().to_string();
    let stamp = crate::stamp::of(&own);
    let mut peers = crate::peers::Watcher::new(&session, &args.link.net.mode);
    let watch_peers = access.is_some();
    let mut trust = crate::stamp::Trust::new(&own, args.serving_bridge.as_deref());
    let mut counts = Counts::default();
    let mut refusals = Refusals::default();
    let mut local_refusals = Refusals::default();
    let mut intake = rtik_shared_types::Intake::default();
    let mut silence = args.link.silence();
    let mut gaps = TickGaps::default();
    let mut model: Option<ModelInfo> = None;
    // The last Status from the serving bridge: what a refusal of the
    // mirror's own is told on top of.
    let mut last_status: Option<Status> = None;
    let mut unreachable: Vec<Target> = Vec::new();
    let mut query: Option<zenoh::handlers::FifoChannelHandler<zenoh::query::Reply>> = None;
    let (mut last_query_ns, mut said_no_model) = (0u64, false);
    let send = |what: &str, e: iceoryx2::port::SendError| {
        BridgeError::Transport(format!(
            "iceoryx2: publish {what} on local instance `{instance}`: {e:?}"
        ))
    };
    let refuse = |refusals: &mut Refusals, r: crate::payload::Refused| {
        if let Some(line) = refusals.refuse(&r) {
            eprintln!("rtik-bridge mirror: {line}");
        }
    };
    while !stop() {
        // Commands, at the controller's rate: wait for one up to `poll`.
        let mut next = commands_in.recv_timeout(poll).map_err(lost)?;
        while let Some(sample) = next {
            let taken = trusted(&mut trust, &k_command, &sample, &mut peers, &session)
                .and_then(|()| decode::<JointCommand>(&k_command, &sample.payload().to_bytes()));
            match taken {
                Ok(c) => {
                    gaps.see(c.tick);
                    match silence.seen(monotonic_ns()) {
                        Some(Change::First) => eprintln!(
                            "rtik-bridge mirror: commands come from `{prefix}`; local instance `{instance}` is served"
                        ),
                        Some(Change::Resumed) => eprintln!(
                            "rtik-bridge mirror: commands come from `{prefix}` again"
                        ),
                        _ => {}
                    }
                    local
                        .commands
                        .send_copy(c)
                        .map_err(|e| send("a command", e))?;
                    counts.commands += 1;
                }
                Err(r) => refuse(&mut refusals, r),
            }
            next = commands_in.try_recv().map_err(lost)?;
        }
        counts.missed_ticks = gaps.missed;
        while let Some(sample) = status_in.try_recv().map_err(lost)? {
            let taken = trusted(&mut trust, &k_status, &sample, &mut peers, &session)
                .and_then(|()| decode::<Status>(&k_status, &sample.payload().to_bytes()));
            match taken {
                Ok(s) => {
                    local.status.send_copy(s).map_err(|e| send("a status", e))?;
                    last_status = Some(s);
                    counts.status += 1;
                }
                Err(r) => refuse(&mut refusals, r),
            }
        }
        // The model: as put when it changes, or as answered to a query
        // (asked once a second until one comes).
        let mut models = Vec::new();
        while let Some(sample) = model_in.try_recv().map_err(lost)? {
            models.push(
                trusted(&mut trust, &k_model, &sample, &mut peers, &session)
                    .map(|()| sample.payload().to_bytes().into_owned()),
            );
        }
        if let Some(q) = &query {
            match q.try_recv() {
                Ok(Some(reply)) => match reply.result() {
                    Ok(sample) => models.push(
                        trusted(&mut trust, &k_model, sample, &mut peers, &session)
                            .map(|()| sample.payload().to_bytes().into_owned()),
                    ),
                    Err(e) => {
                        if !said_no_model {
                            eprintln!(
                                "rtik-bridge mirror: the bridge on `{prefix}` has no model yet ({}): is its controller running? waiting",
                                String::from_utf8_lossy(&e.payload().to_bytes())
                            );
                            said_no_model = true;
                        }
                    }
                },
                Ok(None) => {}
                // The query's replies are all in (or it timed out).
                Err(_) => query = None,
            }
        }
        for bytes in models {
            match bytes.and_then(|b| decode::<ModelInfo>(&k_model, &b)) {
                Ok(m) => match model {
                    None => {
                        local.model.send_copy(m).map_err(|e| send("the model", e))?;
                        counts.models += 1;
                        eprintln!(
                            "rtik-bridge mirror: model `{}` ({} joints, hash {:016x}) from `{prefix}` published on `{instance}/model`",
                            m.name(),
                            m.joint_count,
                            m.hash
                        );
                        model = Some(m);
                    }
                    Some(old) if old.hash == m.hash => {}
                    // The clients of this instance were told the first
                    // model; another would move the arm by other joints.
                    Some(old) => {
                        counts.models_refused += 1;
                        if counts.models_refused.is_power_of_two() {
                            eprintln!(
                                "rtik-bridge mirror: refused a model `{}` ({} joints, hash {:016x}) on `{k_model}`: this mirror serves model `{}` (hash {:016x}), the first it took; restart the mirror to take another ({} refused so far)",
                                m.name(),
                                m.joint_count,
                                m.hash,
                                old.name(),
                                old.hash,
                                counts.models_refused
                            );
                        }
                    }
                },
                Err(r) => refuse(&mut refusals, r),
            }
        }
        let now = monotonic_ns();
        if model.is_none() && query.is_none() && now - last_query_ns > MODEL_QUERY_EVERY_NS {
            if last_query_ns != 0 && !said_no_model {
                eprintln!(
                    "rtik-bridge mirror: no bridge answers for `{prefix}` yet: start `rtik-bridge serve` beside the controller (same --prefix), and check --listen/--connect; waiting"
                );
                said_no_model = true;
            }
            last_query_ns = now;
            query = Some(
                session
                    .get(&k_model)
                    .timeout(Duration::from_millis(500))
                    .with(FifoChannel::new(8))
                    .wait()
                    .map_err(lost)?,
            );
        }
        counts.refused = refusals.count;
        // The model publisher sends once: a client that came since gets it
        // from the history here (as in the controller's loop).
        let _ = local.model.update_connections();
        // Local targets out, each sender's in order, with the copies on
        // `I/halt` standing in for halts a flood overwrote (as the
        // controller does).
        let receive_error = |e: iceoryx2::port::ReceiveError| {
            BridgeError::Transport(format!(
                "iceoryx2: receive on local instance `{instance}`: {e:?}"
            ))
        };
        while let Some(s) = local.halts.receive().map_err(receive_error)? {
            intake.hold(s.payload());
        }
        // A target goes out only when a serving bridge's subscription is
        // there to take it (it is down, out of reach, or its access list
        // does not let this mirror drive: the target is not sent).
        let mut forward = |t: &Target| {
            let reachable = targets_out
                .matching_status()
                .wait()
                .is_ok_and(|m| m.matching());
            if !reachable {
                unreachable.push(*t);
                return;
            }
            match targets_out
                .put(t.as_bytes())
                .attachment(stamp.as_str())
                .wait()
            {
                Ok(()) => counts.targets += 1,
                Err(e) => {
                    counts.put_errors += 1;
                    eprintln!("rtik-bridge mirror: put a target on `{k_target}`: {e}");
                }
            }
        };
        while let Some(s) = local.targets.receive().map_err(receive_error)? {
            let t: &Target = s.payload();
            match decode::<Target>(&format!("{instance}/target"), t.as_bytes()) {
                Ok(t) => intake.target(&t, &mut forward),
                Err(r) => refuse(&mut local_refusals, r),
            }
        }
        intake.end_tick(&mut forward);
        counts.targets_refused = local_refusals.count;
        // Each target not sent is told to its sender as a rejection, in a
        // Status of the mirror's own on top of the last true one.
        for t in unreachable.drain(..) {
            counts.targets_unreachable += 1;
            if counts.targets_unreachable.is_power_of_two() {
                eprintln!(
                    "rtik-bridge mirror: no serving bridge reachable on `{k_target}`: a target of client {:#x} (sequence {}) was not sent, and its sender is told `unreachable` ({} so far): check the serving bridge, the network and its --allow-drive",
                    t.client_id, t.sequence, counts.targets_unreachable
                );
            }
            let mut st = last_status.unwrap_or_default();
            st.targets_rejected += 1;
            st.last_reject_reason = RejectReason::Unreachable as u32;
            st.rejected_client_id = t.client_id;
            st.rejected_sequence = t.sequence;
            st.time_ns = monotonic_ns();
            local
                .status
                .send_copy(st)
                .map_err(|e| send("a status", e))?;
            last_status = Some(st);
        }
        if watch_peers {
            for line in peers.poll(&session) {
                eprintln!("rtik-bridge mirror: {line}");
            }
            counts.access_refused = peers.watch.refused_total;
        }
        if silence.check(monotonic_ns()) == Some(Change::Stopped) {
            eprintln!(
                "rtik-bridge mirror: no command from `{prefix}` for {} ms: its controller, its bridge or the network is down; clients of `{instance}` see a silent controller; waiting",
                args.link.silence_ms
            );
        }
    }
    // The last word on what the access list refused.
    if watch_peers {
        for line in peers.last_word(&session) {
            eprintln!("rtik-bridge mirror: {line}");
        }
        counts.access_refused = peers.watch.refused_total;
    }
    Ok(counts)
}

/// Whether `sample` on `from` was put by the serving bridge this mirror
/// trusts ([`crate::stamp::Trust`]); what the peers' metrics say on the way
/// is logged.
fn trusted(
    trust: &mut crate::stamp::Trust,
    from: &str,
    sample: &zenoh::sample::Sample,
    peers: &mut crate::peers::Watcher,
    session: &zenoh::Session,
) -> Result<(), crate::payload::Refused> {
    let attachment = sample.attachment().map(|a| a.to_bytes());
    trust.check(from, attachment.as_deref(), peers, session, &mut |line| {
        eprintln!("rtik-bridge mirror: {line}")
    })
}
