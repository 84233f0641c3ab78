//! Ctrl-C and SIGTERM during a sweep: the samples in the air land, no new
//! one starts, and what landed is written as if the sweep had ended there.

use std::sync::atomic::{AtomicBool, Ordering};

/// No new sample starts once this is set (by a signal or by an error).
pub static STOP: AtomicBool = AtomicBool::new(false);
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

pub fn install() {
    extern "C" fn on_signal(_: libc::c_int) {
        // Atomic stores are async-signal-safe.
        INTERRUPTED.store(true, Ordering::Relaxed);
        STOP.store(true, Ordering::Relaxed);
    }
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: installs a handler that only stores to two atomics.
        unsafe { libc::signal(signal, on_signal as *const () as libc::sighandler_t) };
    }
}

/// A signal asked the sweep to stop.
pub fn requested() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}
