//! SIGINT and SIGTERM as a stop request that runs poll between steps.

use signal_hook::consts::{SIGINT, SIGTERM};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// Installs the handlers; the closure returns the signal number once one arrived. On failure
/// the error is printed and the exit code for bad set-up (2) returned.
pub fn stop_on_signals() -> Result<impl Fn() -> Option<i32> + Sync, std::process::ExitCode> {
    let signal = Arc::new(AtomicUsize::new(0));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize).map_err(|e| {
            eprintln!("error: cannot install the signal handler: {e}");
            std::process::ExitCode::from(2)
        })?;
    }
    Ok(move || match signal.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s as i32),
    })
}
