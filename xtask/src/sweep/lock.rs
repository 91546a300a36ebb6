//! The OS file locks under `OUT/.locks/` that let two sweeps into one folder share it: one per
//! case, held while the case runs, and one for the tables, held while they are written. The OS
//! releases a lock however its process ends, so a killed sweep leaves none behind.

use std::fs::{File, TryLockError};
use std::path::Path;
use std::time::Duration;

/// How often, and how far apart, a lock that is taken is tried again before it counts as
/// another sweep's: a process that only looks at a lock ([`running_elsewhere`]), or a child
/// forked in the same instant, holds it for microseconds, a sweep running the case for minutes.
const TRIES: usize = 5;
const BETWEEN_TRIES: Duration = Duration::from_millis(10);

/// Opens (creating it) the lock file `out/.locks/NAME.lock`.
fn lock_file(out: &Path, name: &str) -> std::io::Result<File> {
    let dir = out.join(".locks");
    std::fs::create_dir_all(&dir)?;
    std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(dir.join(format!("{name}.lock")))
}

/// Waits for, and holds while the returned file is open, an exclusive OS lock on
/// `out/.locks/tables.lock`, so that two sweeps into one folder never write its tables at once
/// (`None` on a file system without file locks).
pub(super) fn lock_tables(out: &Path) -> Option<File> {
    let f = lock_file(out, "tables").ok()?;
    f.lock().ok()?;
    Some(f)
}

/// Whose a case is, for a sweep about to run it.
pub(super) enum Claim {
    /// This sweep's: it holds the case's lock (`None` on a file system without file locks,
    /// where each sweep trusts its own list).
    Mine {
        /// The locked file: the lock lasts as long as it is open.
        _lock: Option<File>,
    },
    /// Another sweep's, which holds the lock and is running it.
    Theirs,
}

/// Claims case `name` of the sweep in `out`: an exclusive OS lock on `out/.locks/NAME.lock`,
/// held until the case's floc exits, so that two sweeps into one folder share its cases
/// instead of running one of them twice at once.
pub(super) fn claim(out: &Path, name: &str) -> Claim {
    let Ok(f) = lock_file(out, name) else {
        return Claim::Mine { _lock: None };
    };
    for k in 0..TRIES {
        match f.try_lock() {
            Ok(()) => return Claim::Mine { _lock: Some(f) },
            Err(TryLockError::WouldBlock) if k + 1 < TRIES => std::thread::sleep(BETWEEN_TRIES),
            Err(TryLockError::WouldBlock) => return Claim::Theirs,
            Err(TryLockError::Error(_)) => return Claim::Mine { _lock: None },
        }
    }
    Claim::Theirs
}

/// Whether another sweep into `out` is running case `name` now (it holds the case's lock). A
/// case that another sweep has just started has a folder without a summary or a checkpoint
/// yet, which would otherwise read as failed ([`super::state::case_state_in`] says so). Never
/// true on a file system without locks.
pub(super) fn running_elsewhere(out: &Path, name: &str) -> bool {
    if !out.join(".locks").join(format!("{name}.lock")).exists() {
        return false;
    }
    matches!(claim(out, name), Claim::Theirs)
}
