//! SIGTERM and SIGUSR1 as flags the time loop polls. Batch systems send
//! SIGTERM (or a chosen signal) before the wall-time limit: the run then
//! writes a checkpoint at the next step boundary and stops; SIGUSR1 asks
//! for a checkpoint and the run goes on. The handlers only set atomics
//! (async-signal-safe); the ranks agree on them in the end-of-step reduction.

use std::sync::atomic::{AtomicBool, Ordering};

static TERM: AtomicBool = AtomicBool::new(false);
static USR1: AtomicBool = AtomicBool::new(false);

extern "C" fn on_term(_: libc::c_int) {
    TERM.store(true, Ordering::SeqCst);
}

extern "C" fn on_usr1(_: libc::c_int) {
    USR1.store(true, Ordering::SeqCst);
}

/// Install the handlers (idempotent).
pub fn install() {
    let term: extern "C" fn(libc::c_int) = on_term;
    let usr1: extern "C" fn(libc::c_int) = on_usr1;
    // SAFETY: the handlers only store to atomics, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGTERM, term as libc::sighandler_t);
        libc::signal(libc::SIGUSR1, usr1 as libc::sighandler_t);
    }
}

/// Has SIGTERM arrived (since the start)?
pub fn term_requested() -> bool {
    TERM.load(Ordering::SeqCst)
}

/// Has SIGUSR1 arrived since the last call? (Clears the flag.)
pub fn take_usr1() -> bool {
    USR1.swap(false, Ordering::SeqCst)
}
