//! Many observers and target provenance, real processes over iceoryx2:
//! 32 `rtik-client monitor`s watch one controller at once (none takes a
//! target publisher slot); with the command service full the next one is
//! told the instance, the service, the limit and what to do; every Status
//! names the client and sequence of the target served and of the last one
//! rejected, at once.

use std::time::{Duration, Instant};

use rtik_shared_types::{
    monotonic_ns, node, ObserverPorts, RejectReason, Target, COMMAND_QOS, MAX_OBSERVERS,
};
use rtik_tests::{instance, Client, Controller, Proc, PATIENCE};

#[test]
fn thirty_two_monitors_watch_at_once_and_one_past_the_limit_is_told_which_and_what_to_do() {
    let _turn = rtik_tests::serial();
    let name = instance("o-many");
    let _c = Controller::start(&name, &["--cpu", "1", "--duration", "300"]);
    // 32 monitors: eight times the four target publisher slots.
    let mut monitors: Vec<Proc> = (0..32)
        .map(|_| {
            Proc::start(
                "rtik-client",
                &["monitor", "--instance", &name, "--duration", "120"],
            )
        })
        .collect();
    let t0 = Instant::now();
    while !monitors
        .iter()
        .all(|m| m.stdout().contains("rtik monitor: instance"))
    {
        for m in monitors.iter_mut() {
            assert!(
                m.is_running(),
                "a monitor exited: {}\n{}",
                m.stdout(),
                m.stderr()
            );
        }
        assert!(t0.elapsed() < PATIENCE, "not every monitor showed a Status");
        std::thread::sleep(Duration::from_millis(50));
    }
    // A client that drives the controller still connects beside them.
    let driver = Client::new(&name);
    driver.send(Target::position(1, monotonic_ns(), [20.0, 20.0, 20.0]));
    driver.command_until("serving the driver's target", |c| c.target_sequence == 1);
    // Fill the command service's subscriber slots in this process...
    let n = node(None).expect("node");
    let taken = 32 + 1; // the monitors and the driver
    let mut extra = Vec::new();
    for _ in taken..MAX_OBSERVERS {
        extra.push(ObserverPorts::open(&n, &name).expect("an observer below the limit"));
    }
    // ...and one more monitor is refused, with what to do.
    let mut late = Proc::start("rtik-client", &["monitor", "--instance", &name]);
    let code = late.wait_within(Duration::ZERO);
    assert_eq!(code, Some(2), "{}\n{}", late.stdout(), late.stderr());
    let said = late.stderr();
    let want = format!(
        "`{name}/command` (instance `{name}`) has all its {} subscriber slots taken",
        COMMAND_QOS.max_subscribers
    );
    assert!(
        said.contains(&want) && said.contains("stop a monitor"),
        "{said}"
    );
    for m in monitors.iter_mut() {
        assert!(m.is_running(), "the monitors kept watching");
    }
}

#[test]
fn status_names_the_client_and_sequence_of_the_target_served_and_of_a_rejected_one_at_once() {
    let _turn = rtik_tests::serial();
    let name = instance("o-prov");
    // A slow status rate: the rejection's Status cannot be a periodic one.
    let _c = Controller::start(
        &name,
        &["--cpu", "1", "--duration", "300", "--status-hz", "0.1"],
    );
    let c = Client::new(&name);
    c.command_until("at all", |_| true);
    let mut t = Target::position(7, monotonic_ns(), [20.0, 20.0, 20.0]);
    t.client_id = 0xABCD_0000_0001;
    c.send(t);
    let s = c.status_until("serving target 7", |s| s.target_sequence == 7);
    assert_eq!(s.target_client_id, 0xABCD_0000_0001);
    // A rejected one (NaN), from another client id: its Status is written in
    // the tick that refused it. Periodic ones come every 10 s here, 10,000
    // ticks apart: the rejection's comes within a few ticks of the send
    // (counted on the controller's tick numbers, not the wall clock).
    let mut bad = Target::position(8, monotonic_ns(), [f64::NAN, 0.0, 0.0]);
    bad.client_id = 0xABCD_0000_0002;
    let before = c.latest_command().tick;
    c.send(bad);
    let s = c.status_until("naming the rejected target", |s| s.rejected_sequence == 8);
    let written_at = s.ticks - 1; // Status::ticks counts the tick that wrote it
    assert!(
        written_at - before < 100,
        "the rejection's Status came {} ticks after the send: the periodic one, not its own",
        written_at - before
    );
    assert_eq!(s.rejected_client_id, 0xABCD_0000_0002);
    assert_eq!(s.last_reject_reason, RejectReason::NonFinite as u32);
    assert_eq!(s.target_sequence, 7, "still serving 7");
    assert_eq!(s.target_client_id, 0xABCD_0000_0001);
    // Sequence 0 means "none": refused.
    c.send(Target::position(0, monotonic_ns(), [20.0, 20.0, 20.0]));
    let s = c.status_until("refusing sequence 0", |s| {
        s.last_reject_reason == RejectReason::NoSequence as u32
    });
    assert_eq!(s.rejected_sequence, 0);
}
