//! SIGINT and SIGTERM during `floc run` / `floc resume`: the first asks the run to stop after
//! its current step (it then writes its checkpoint and a summary with
//! `"status": "interrupted"` and exits 130); a second one exits at once.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

/// Installs the handler (once per process; a failure to install only loses the clean stop).
pub fn install() {
    let result = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond interrupt: exiting without a checkpoint");
            std::process::exit(crate::exit::INTERRUPTED);
        }
        eprintln!("\ninterrupted: stopping after this step to write the checkpoint and summary");
    });
    if let Err(e) = result {
        eprintln!("warning: cannot handle SIGINT/SIGTERM ({e}): an interrupt will lose the run's summary");
    }
}

/// Has a stop been asked for?
pub fn requested() -> bool {
    STOP.load(Ordering::Relaxed)
}
