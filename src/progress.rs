//! A run's progress on stderr: a live line on a terminal (redrawn in place), a plain line
//! every 10 s otherwise; warnings during the run are printed on lines of their own, never onto
//! the live line.

use std::io::{IsTerminal, Write};

use crate::estimate::hms;

/// Progress of a run of `total` steps that starts (or resumes) at step `first`.
pub struct Progress {
    total: u64,
    first: u64,
    /// The run may stop sooner, at a steady state (`--until-steady`): the ETA is a bound.
    until_steady: bool,
    terminal: bool,
    /// Whether the live line is on the screen, unfinished.
    live: bool,
    last_report: f64,
    out: Box<dyn Write + Send>,
}

impl Progress {
    /// Progress on stderr.
    pub fn new(total: u64, first: u64, until_steady: bool) -> Self {
        let terminal = std::io::stderr().is_terminal();
        Self::to(total, first, until_steady, terminal, Box::new(std::io::stderr()))
    }

    /// Progress written to `out`, drawn as on a terminal if `terminal`.
    pub fn to(
        total: u64,
        first: u64,
        until_steady: bool,
        terminal: bool,
        out: Box<dyn Write + Send>,
    ) -> Self {
        Self {
            total,
            first,
            until_steady,
            terminal,
            live: false,
            last_report: 0.0,
            out,
        }
    }

    /// The progress line at `step` (simulated `time`, s) after `wall` seconds of this part
    /// of the run.
    fn line(&self, step: u64, time: f64, wall: f64) -> String {
        let frac = step as f64 / self.total.max(1) as f64;
        let rate = step.saturating_sub(self.first) as f64 / wall;
        let eta = if rate > 0.0 {
            hms(self.total.saturating_sub(step) as f64 / rate)
        } else {
            "?".into()
        };
        let eta = if self.until_steady {
            format!("ETA at most {eta} (sooner at a steady state)")
        } else {
            format!("ETA {eta}")
        };
        format!(
            "step {step}/{} ({:.1} %), t = {time:.4e} s, {rate:.0} steps/s, {eta}",
            self.total,
            100.0 * frac,
        )
    }

    /// Reports `step` if it is time to: every 0.2 s on a terminal, 10 s otherwise.
    pub fn tick(&mut self, step: u64, time: f64, wall: f64) {
        let every = if self.terminal { 0.2 } else { 10.0 };
        if wall - self.last_report < every {
            return;
        }
        self.last_report = wall;
        let line = self.line(step, time, wall);
        if self.terminal {
            // Back to the line's start, the line, and the rest of the old one cleared.
            let _ = write!(self.out, "\r{line}\x1b[K");
            self.live = true;
        } else {
            let _ = writeln!(self.out, "{line}");
        }
        let _ = self.out.flush();
    }

    /// Prints `warning: message` on a line of its own: the live line, if any, is cleared first
    /// and drawn again at the next report.
    pub fn warn(&mut self, message: &str) {
        if self.live {
            let _ = write!(self.out, "\r\x1b[K");
            self.live = false;
            self.last_report = 0.0;
        }
        let _ = writeln!(self.out, "warning: {message}");
        let _ = self.out.flush();
    }

    /// Ends the live line, if any, so that what follows starts on a line of its own.
    pub fn finish(&mut self) {
        if self.live {
            let _ = writeln!(self.out);
            self.live = false;
        }
        let _ = self.out.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A writer whose bytes a test reads back.
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);

    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Shared {
        fn text(&self) -> String {
            String::from_utf8(self.0.lock().unwrap().clone()).unwrap()
        }
    }

    #[test]
    fn a_warning_never_lands_on_the_live_line() {
        let out = Shared::default();
        let mut p = Progress::to(1000, 0, false, true, Box::new(out.clone()));
        p.tick(100, 1e-3, 1.0);
        p.warn("the fastest fluid particle is at Mach 0.120 (above 0.1)");
        p.tick(200, 2e-3, 1.1);
        p.finish();
        let text = out.text();
        // The live line is cleared before the warning, which ends with its own newline; the
        // next report draws the line again below it.
        assert_eq!(
            text,
            "\rstep 100/1000 (10.0 %), t = 1.0000e-3 s, 100 steps/s, ETA 9 s\x1b[K\
             \r\x1b[Kwarning: the fastest fluid particle is at Mach 0.120 (above 0.1)\n\
             \rstep 200/1000 (20.0 %), t = 2.0000e-3 s, 182 steps/s, ETA 4 s\x1b[K\n"
        );
        // What the screen shows: every line whole, none with the warning glued on.
        let screen: Vec<String> = text
            .split('\n')
            .map(|l| l.rsplit('\r').next().unwrap().replace("\x1b[K", ""))
            .collect();
        assert!(screen[0].starts_with("warning: "), "{screen:?}");
        assert!(screen[1].starts_with("step 200/1000"), "{screen:?}");
    }

    #[test]
    fn the_eta_is_in_hours_minutes_and_seconds_and_a_bound_under_until_steady() {
        let out = Shared::default();
        let mut p = Progress::to(1_000_000, 0, false, false, Box::new(out.clone()));
        p.tick(1000, 1.0, 10.0);
        assert!(
            out.text().ends_with("100 steps/s, ETA 2:46:30\n"),
            "{}",
            out.text()
        );
        let out = Shared::default();
        let mut p = Progress::to(1_000_000, 0, true, false, Box::new(out.clone()));
        p.tick(1000, 1.0, 10.0);
        assert!(
            out.text()
                .ends_with("ETA at most 2:46:30 (sooner at a steady state)\n"),
            "{}",
            out.text()
        );
    }
}
