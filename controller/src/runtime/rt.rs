//! The real-time thread's set-up and its clock: affinity, SCHED_FIFO,
//! mlockall, timer slack, signals and the absolute-deadline sleep. Every
//! `unsafe` call of the runtime shell is in this file, behind a safe
//! function, each called once at start (never per tick) except
//! [`wait_until`].

use std::time::Duration;

use rtik_control::Nanos;
use rtik_shared_types::monotonic_ns;

use crate::config::WaitStrategy;

/// SIGINT and SIGTERM ask the loop to finish its tick and stop
/// ([`rtik_shared_types::stop`]); the loop polls [`stop_requested`].
pub use rtik_shared_types::stop::{
    install as install_signal_handlers, requested as stop_requested,
};

/// The time now on `CLOCK_MONOTONIC`.
pub fn now() -> Nanos {
    Nanos::from_nanos(monotonic_ns())
}

/// Timer slack of 1 ns for the calling thread: the kernel may otherwise
/// defer its wake-ups by 50 us.
pub fn minimal_timer_slack() {
    // SAFETY: prctl(PR_SET_TIMERSLACK) only changes this thread's slack.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
}

/// Pins the calling thread to `cpu`; a warning if that is refused.
pub fn pin_to(cpu: usize) -> Result<(), String> {
    if core_affinity::set_for_current(core_affinity::CoreId { id: cpu }) {
        Ok(())
    } else {
        Err(format!(
            "could not pin the loop thread to cpu {cpu}; running unpinned"
        ))
    }
}

/// SCHED_FIFO at `priority` for the calling thread; a warning if refused.
pub fn fifo_priority(priority: i32) -> Result<(), String> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: plain syscall on the calling thread with a valid param.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        Ok(())
    } else {
        Err(format!(
            "SCHED_FIFO priority {priority} not permitted ({}); running with normal scheduling (grant CAP_SYS_NICE or an rtprio limit)",
            std::io::Error::last_os_error()
        ))
    }
}

/// Locks the process's memory, now and future; a warning if refused.
pub fn lock_memory() -> Result<(), String> {
    // SAFETY: mlockall has no memory-safety preconditions.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        Ok(())
    } else {
        Err(format!(
            "mlockall not permitted ({}); page faults may add latency (raise RLIMIT_MEMLOCK)",
            std::io::Error::last_os_error()
        ))
    }
}

/// Sleeps until `t` on `CLOCK_MONOTONIC` (absolute); returns early only
/// when a stop was requested.
pub fn sleep_until(t: Nanos) {
    let since_origin = Duration::from(t);
    let ts = libc::timespec {
        tv_sec: since_origin.as_secs() as libc::time_t,
        tv_nsec: since_origin.subsec_nanos() as libc::c_long,
    };
    // SAFETY: an absolute sleep on a valid timespec; EINTR just retries.
    while unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        )
    } == libc::EINTR
    {
        if stop_requested() {
            return;
        }
    }
}

/// Spins until `CLOCK_MONOTONIC` reaches `t`.
pub fn spin_until(t: Nanos) {
    while now() < t {
        std::hint::spin_loop();
    }
}

/// Sleeps (or spins) until `deadline`, as the strategy says (hybrid: the
/// last `spin` spinning).
#[inline]
pub fn wait_until(deadline: Nanos, strategy: WaitStrategy, spin: Nanos) {
    match strategy {
        WaitStrategy::Sleep => sleep_until(deadline),
        WaitStrategy::Hybrid => {
            sleep_until(deadline.saturating_sub(spin));
            spin_until(deadline);
        }
        WaitStrategy::Spin => spin_until(deadline),
    }
}
