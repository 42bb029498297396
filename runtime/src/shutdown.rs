//! SIGTERM / SIGINT as a flag the loops poll once per tick.
//!
//! The handler only stores to an atomic (async-signal-safe). It is installed without
//! `SA_RESTART`, so a blocking wait returns early with `EINTR` and the loop sees the flag within
//! one tick. iceoryx2's own signal handling is switched off on every node and waitset so that
//! this is the only handler.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_signal: libc::c_int) {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Installs the handler for SIGTERM and SIGINT.
pub fn install_handler() -> std::io::Result<()> {
    for signal in [libc::SIGTERM, libc::SIGINT] {
        // SAFETY: a zeroed sigaction is valid; the handler is async-signal-safe (an atomic
        // store), and `sa_mask` is initialised by sigemptyset before use.
        let rc = unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            libc::sigemptyset(&mut action.sa_mask);
            action.sa_flags = 0;
            libc::sigaction(signal, &action, std::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// The flag the handler sets; the loops take it as their stop flag.
pub fn flag() -> &'static AtomicBool {
    &REQUESTED
}
