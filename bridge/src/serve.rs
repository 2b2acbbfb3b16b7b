//! The bridge beside the controller: Zenoh targets into the instance, the
//! instance's commands, status and model out to Zenoh.

use iceoryx2::prelude::*;
use rtik_shared_types::{
    monotonic_ns, node, open_halt_service, open_target_service, send_target, JointCommand,
    ModelInfo, ObserverPorts, PortsError, Status, Target, WireBytes,
};
use zenoh::handlers::FifoChannel;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

use crate::loops::{self, Role};
use crate::net::{check_prefix, BridgeError, Link, Security};
use crate::payload::decode;
use crate::watch::{Change, Refusals};
use crate::{default_prefix, key};
use rtik_shared_types::TickGaps;

/// Flags of `rtik-bridge serve`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The controller's instance on this host.
    #[arg(long, default_value = rtik_shared_types::DEFAULT_INSTANCE)]
    pub instance: String,
    /// The Zenoh key prefix [default: rtik/<instance>].
    #[arg(long)]
    pub prefix: Option<String>,
    /// An identity (a peer certificate's common name) that may send
    /// targets, and watch (repeatable).
    #[arg(long, value_name = "CN")]
    pub allow_drive: Vec<String>,
    /// An identity that may only watch: commands, status and the model
    /// (repeatable).
    #[arg(long, value_name = "CN")]
    pub allow_watch: Vec<String>,
    #[command(flatten)]
    pub link: Link,
}

/// The access list of a serving bridge: none under `--insecure` (no
/// identities), else who may drive and who may watch.
fn access(args: &Args, prefix: &str) -> Result<Option<serde_json::Value>, BridgeError> {
    let named = !args.allow_drive.is_empty() || !args.allow_watch.is_empty();
    match args.link.net.security()? {
        Security::Insecure if named => Err(BridgeError::Config(
            "--allow-drive and --allow-watch name certificate identities: they need mutual TLS (--ca, --cert, --key), not --insecure".into(),
        )),
        Security::Insecure => Ok(None),
        Security::MutualTls { .. } if !named => Err(BridgeError::Config(
            "nobody may use this bridge: name who may send targets (--allow-drive CN) and who may only watch (--allow-watch CN), CN being the common name of the peer's certificate".into(),
        )),
        Security::MutualTls { .. } => {
            crate::access::serve(prefix, &args.allow_drive, &args.allow_watch).map(Some)
        }
    }
}

/// What a serving bridge forwarded and refused.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Counts {
    /// Targets from Zenoh sent to the instance.
    pub targets: u64,
    /// Payloads from Zenoh refused (wrong size or layout).
    pub refused: u64,
    /// Commands put on Zenoh.
    pub commands: u64,
    /// Ticks missing from the instance's command stream as this bridge
    /// received it (its subscriber buffer overflowed: it fell behind).
    pub missed_ticks: u64,
    /// Status put on Zenoh.
    pub status: u64,
    /// Models put on Zenoh or answered to a query.
    pub models: u64,
    /// Puts Zenoh failed (a closed session).
    pub put_errors: u64,
    /// Messages Zenoh's access list refused, from and to every peer.
    pub access_refused: u64,
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} target(s) in, {} refused; {} command(s), {} status, {} model(s) out; {} tick(s) missed, {} put error(s); {} message(s) refused by the access list",
            self.targets, self.refused, self.commands, self.status, self.models, self.missed_ticks, self.put_errors, self.access_refused
        )
    }
}

/// Runs until `stop()` says so; what was forwarded. Logs to stderr.
pub fn run(args: &Args, stop: &dyn Fn() -> bool) -> Result<Counts, BridgeError> {
    let prefix = args
        .prefix
        .clone()
        .unwrap_or_else(|| default_prefix(&args.instance));
    check_prefix(&prefix)?;
    rtik_shared_types::check_instance(&args.instance)
        .map_err(|e| BridgeError::Config(e.to_string()))?;
    // The links' flags, certificates and access, before anything is opened.
    let access = access(args, &prefix)?;
    args.link.net.config(access.as_ref())?;
    set_log_level_from_env_or(LogLevel::Error);
    let instance = args.instance.as_str();
    let node = node(Some(&loops::node_name(Role::Serve, instance)))?;
    loops::refuse_a_loop(&node, Role::Serve, instance)?;
    let targets_out = open_target_service(&node, instance)
        .map_err(PortsError::from)?
        .publisher_builder()
        .create()
        .map_err(|error| PortsError::Publisher {
            service: rtik_shared_types::target_service_name(instance),
            error,
        })?;
    // Halts and resumes go out twice, as every sender's do.
    let halts_out = open_halt_service(&node, instance)
        .map_err(PortsError::from)?
        .publisher_builder()
        .create()
        .map_err(|error| PortsError::Publisher {
            service: rtik_shared_types::halt_service_name(instance),
            error,
        })?;
    let ports = ObserverPorts::open(&node, instance)?;

    if let Some(w) = args.link.net.warning() {
        eprintln!("rtik-bridge serve: {w}");
    }
    let session = args.link.net.open(access.as_ref())?;
    eprintln!("rtik-bridge serve: {}", args.link.net.describe());
    if access.is_some() {
        let list = |l: &[String]| {
            if l.is_empty() {
                "nobody".to_string()
            } else {
                l.join(", ")
            }
        };
        eprintln!(
            "rtik-bridge serve: may send targets: {}; may only watch: {}; everyone else is refused",
            list(&args.allow_drive),
            list(&args.allow_watch)
        );
    }
    let z = |e: zenoh::Error| BridgeError::Zenoh(format!("Zenoh, on `{prefix}`: {e}"));
    // Once running, a Zenoh failure is a failure while running (exit 1).
    let lost = |e: zenoh::Error| BridgeError::Transport(format!("Zenoh, on `{prefix}`: {e}"));
    let (k_target, k_command, k_status, k_model) = (
        key(&prefix, "target"),
        key(&prefix, "command"),
        key(&prefix, "status"),
        key(&prefix, "model"),
    );
    let targets_in = session
        .declare_subscriber(&k_target)
        .with(FifoChannel::new(1024))
        .wait()
        .map_err(z)?;
    // Nothing is dropped: on a congested link a put waits (this process,
    // never the controller), and the instance's commands wait meanwhile in
    // this bridge's subscriber buffer (a second of them at 1 kHz); the far
    // side counts any tick that still goes missing. Express: no batching.
    let commands_out = session
        .declare_publisher(k_command.clone())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(z)?;
    let status_out = session
        .declare_publisher(k_status.clone())
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(z)?;
    let model_out = session
        .declare_publisher(k_model.clone())
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(z)?;
    let model_queries = session
        .declare_queryable(&k_model)
        .with(FifoChannel::new(64))
        .wait()
        .map_err(z)?;
    eprintln!(
        "rtik-bridge serve: instance `{instance}` on Zenoh `{prefix}/{{target,command,status,model}}` (zid {}); waiting for its controller",
        session.zid()
    );

    let poll = args.link.poll();
    let own = session.zid().to_string();
    let stamp = crate::stamp::of(&own);
    let mut peers = access
        .is_some()
        .then(|| crate::peers::Watcher::new(&session, &args.link.net.mode));
    let mut counts = Counts::default();
    let mut refusals = Refusals::default();
    let mut silence = args.link.silence();
    let mut gaps = TickGaps::default();
    let mut model: Option<ModelInfo> = None;
    let put_err = |counts: &mut Counts, what: &str, e: zenoh::Error| {
        counts.put_errors += 1;
        if counts.put_errors.is_power_of_two() {
            eprintln!(
                "rtik-bridge serve: put {what} on `{prefix}`: {e} ({} so far)",
                counts.put_errors
            );
        }
    };
    while !stop() {
        // Zenoh to the instance: wait for a target up to `poll`, then
        // take the rest at once.
        let mut next = targets_in.recv_timeout(poll).map_err(lost)?;
        while let Some(sample) = next {
            let echo =
                crate::stamp::origin(sample.attachment().map(|a| a.to_bytes()).as_deref(), &own)
                    == crate::stamp::Origin::Itself;
            let target = if echo {
                Err(crate::payload::Refused::Echo {
                    from: k_target.clone(),
                })
            } else {
                decode::<Target>(&k_target, &sample.payload().to_bytes())
            };
            match target {
                Ok(t) => {
                    send_target(&targets_out, &halts_out, &t).map_err(|e| {
                        BridgeError::Transport(format!(
                            "iceoryx2: send a target on `{instance}/target`: {e:?}"
                        ))
                    })?;
                    counts.targets += 1;
                }
                Err(r) => {
                    if let Some(line) = refusals.refuse(&r) {
                        eprintln!("rtik-bridge serve: {line}");
                    }
                }
            }
            next = targets_in.try_recv().map_err(lost)?;
        }
        counts.refused = refusals.count;
        // The instance to Zenoh.
        let recv = |e: iceoryx2::port::ReceiveError| {
            BridgeError::Transport(format!("iceoryx2: receive on instance `{instance}`: {e:?}"))
        };
        while let Some(s) = ports.commands.receive().map_err(recv)? {
            let c: &JointCommand = s.payload();
            gaps.see(c.tick);
            match silence.seen(monotonic_ns()) {
                Some(Change::First) => eprintln!(
                    "rtik-bridge serve: the controller on `{instance}` publishes; forwarding"
                ),
                Some(Change::Resumed) => eprintln!(
                    "rtik-bridge serve: the controller on `{instance}` publishes again; forwarding"
                ),
                _ => {}
            }
            match commands_out
                .put(c.as_bytes())
                .attachment(stamp.as_str())
                .wait()
            {
                Ok(()) => counts.commands += 1,
                Err(e) => put_err(&mut counts, "a command", e),
            }
        }
        counts.missed_ticks = gaps.missed;
        while let Some(s) = ports.status.receive().map_err(recv)? {
            let st: &Status = s.payload();
            match status_out
                .put(st.as_bytes())
                .attachment(stamp.as_str())
                .wait()
            {
                Ok(()) => counts.status += 1,
                Err(e) => put_err(&mut counts, "a status", e),
            }
        }
        while let Some(s) = ports.model.receive().map_err(recv)? {
            let m: ModelInfo = *s.payload();
            if model.is_none_or(|old| old.hash != m.hash) {
                match model_out
                    .put(m.as_bytes())
                    .attachment(stamp.as_str())
                    .wait()
                {
                    Ok(()) => counts.models += 1,
                    Err(e) => put_err(&mut counts, "the model", e),
                }
            }
            model = Some(m);
        }
        while let Some(q) = model_queries.try_recv().map_err(lost)? {
            let answer = match &model {
                Some(m) => q
                    .reply(&k_model, m.as_bytes())
                    .attachment(stamp.as_str())
                    .wait(),
                None => q
                    .reply_err(format!(
                        "no controller has announced a model on instance `{instance}` yet"
                    ))
                    .wait(),
            };
            match answer {
                Ok(()) if model.is_some() => counts.models += 1,
                Ok(()) => {}
                Err(e) => put_err(&mut counts, "a model reply", e),
            }
        }
        if let Some(w) = &mut peers {
            for line in w.poll(&session) {
                eprintln!("rtik-bridge serve: {line}");
            }
            counts.access_refused = w.watch.refused_total;
        }
        if silence.check(monotonic_ns()) == Some(Change::Stopped) {
            eprintln!(
                "rtik-bridge serve: no command from the controller on `{instance}` for {} ms: it stopped or stalls; the bridge waits and forwards again when it publishes",
                args.link.silence_ms
            );
        }
    }
    // The last word on what the access list refused.
    if let Some(w) = &mut peers {
        for line in w.last_word(&session) {
            eprintln!("rtik-bridge serve: {line}");
        }
        counts.access_refused = w.watch.refused_total;
    }
    Ok(counts)
}
