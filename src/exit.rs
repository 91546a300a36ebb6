//! Exit codes: what kind of failure a command ended with.
//!
//! - 0: the command did what it was asked;
//! - 1: any other failure (a file that cannot be written, an internal error);
//! - 2: bad input — a flag, a scene, a dump or a checkpoint that is refused (and clap's own
//!   errors for unknown or malformed flags);
//! - 3: a run stopped by one of its guards (a NaN or infinite value, a particle leaving the
//!   channel, a density outside its bound): the outputs so far are kept, with
//!   `"status": "failed"` in summary.json;
//! - 130: a run interrupted by SIGINT or SIGTERM, after it wrote its checkpoint and summary
//!   (`"status": "interrupted"`).

use std::fmt;

/// Exit code of a bad input.
pub const INPUT: i32 = 2;
/// Exit code of a run stopped by a guard.
pub const GUARD: i32 = 3;
/// Exit code of an interrupted run.
pub const INTERRUPTED: i32 = 130;

/// The kind of a classified failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Exit 2.
    Input,
    /// Exit 3.
    Guard,
    /// Exit 130.
    Interrupted,
}

/// An error with its exit code: the root of an `anyhow::Error` chain, found again by
/// [`code`] through any context added after it.
#[derive(Debug)]
pub struct Classified {
    kind: Kind,
    error: anyhow::Error,
}

impl fmt::Display for Classified {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#}", self.error)
    }
}

impl std::error::Error for Classified {}

/// `error` classified as `kind`.
pub fn classify(kind: Kind, error: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(Classified {
        kind,
        error: error.into(),
    })
}

/// Marks the error of a result as bad input (exit 2).
pub trait Input<T> {
    /// The result, its error classified as bad input.
    fn input(self) -> anyhow::Result<T>;
}

impl<T, E: Into<anyhow::Error>> Input<T> for Result<T, E> {
    fn input(self) -> anyhow::Result<T> {
        self.map_err(|e| classify(Kind::Input, e))
    }
}

/// The exit code of a failed command.
pub fn code(e: &anyhow::Error) -> i32 {
    match e.downcast_ref::<Classified>().map(|c| c.kind) {
        Some(Kind::Input) => INPUT,
        Some(Kind::Guard) => GUARD,
        Some(Kind::Interrupted) => INTERRUPTED,
        None => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn the_code_survives_context_and_the_message_is_whole() {
        let e: anyhow::Result<()> = Err(anyhow::anyhow!("solids.diameter = -1: must be > 0")).input();
        let e = e.context("in scene.ron").unwrap_err();
        assert_eq!(code(&e), INPUT);
        assert_eq!(
            format!("{e:#}"),
            "in scene.ron: solids.diameter = -1: must be > 0"
        );
        assert_eq!(code(&classify(Kind::Guard, anyhow::anyhow!("NaN"))), GUARD);
        assert_eq!(code(&anyhow::anyhow!("disk full")), 1);
    }
}
