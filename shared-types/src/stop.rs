//! SIGINT and SIGTERM as a request to stop: every rtik process that runs
//! until signalled (the controller, `rtik-client record`, `rtik-bridge`)
//! installs these handlers and polls [`requested`] between its passes.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Installs the handlers for SIGINT and SIGTERM.
pub fn install() {
    // SAFETY: the handler only stores to an atomic, which is
    // async-signal-safe; sigaction is given a zeroed, valid struct.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_signal as *const () as usize;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut());
        libc::sigaction(libc::SIGTERM, &sa, std::ptr::null_mut());
    }
}

/// Whether SIGINT or SIGTERM has come (an atomic load: wait-free, fit for
/// a real-time loop).
pub fn requested() -> bool {
    STOP.load(Ordering::Relaxed)
}
