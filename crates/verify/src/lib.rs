//! # floc-verify
//!
//! Owns the verification cases (each module documents its case): the exact and reference solutions,
//! a driver per case that runs it through the real stepper (`floc_coupling::World`) over a
//! ladder of resolutions or time steps, and the verdict logic (tolerance, observed order).
//! `cargo xtask verify` turns the results into `docs/verification.md`; the tests of this crate
//! assert the verdicts on the cheap rungs.
//!
//! Must not touch: any physics. A case only builds scenes, steps worlds and measures; a case
//! that needs a change in a law or in the stepper is a finding for that crate, not a patch here.

pub mod coupled_cases;
mod dem_cases;
pub mod exact;
mod hydro_cases;
mod sph_cases;
pub mod stability;

use std::time::Instant;

pub use stability::{stability_table, Expect, Outcome, StabilityRow};

/// How much of each ladder to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The cheapest rungs of each case (a few minutes in all): what CI runs.
    Quick,
    /// The whole ladder of each case: what `docs/verification.md` reports.
    Full,
}

/// Error type of a case driver: any failure to build or step a world.
pub type CaseError = Box<dyn std::error::Error + Send + Sync>;

/// One setting of a case's ladder.
#[derive(Clone, Debug, PartialEq)]
pub struct Rung {
    /// The setting in words, e.g. `Δx = 1.25e-5 m`.
    pub setting: String,
    /// The refinement parameter (spacing, time step, quadrature step …) in the case's unit.
    pub param: f64,
    /// The error against the exact or reference solution (dimensionless unless said).
    pub error: f64,
    /// Wall time the rung cost, s.
    pub seconds: f64,
    /// Other figures of the rung worth reporting.
    pub detail: String,
}

/// One verification case and what it measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// The case number in the spec, with a letter when a spec case gives several measures.
    pub id: String,
    /// Title.
    pub title: String,
    /// What the error column is.
    pub metric: String,
    /// Name and unit of the refinement parameter.
    pub param: String,
    /// The documented tolerance on the error of the finest rung that ran.
    pub tolerance: f64,
    /// The order the scheme should show over the ladder (error ∝ param^order), if any.
    pub expected_order: Option<(f64, f64)>,
    /// Whether the error must fall at every refinement.
    pub monotone: bool,
    /// The rungs, coarse to fine.
    pub rungs: Vec<Rung>,
    /// Further pass/fail facts of the case (name, holds).
    pub checks: Vec<(String, bool)>,
    /// Why the order is what it is, or anything a reader should know.
    pub note: String,
    /// Reported, not held to the tolerance: the same setup run with the reference study's
    /// coupling (`coupling.hydrodynamics: BoundaryParticles`), whose figures stand beside the
    /// model floc's settings use.
    pub reported_only: bool,
}

/// A case's verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// Whether the case met every requirement.
    pub pass: bool,
    /// One line saying why.
    pub line: String,
}

impl Case {
    fn new(id: &str, title: &str, metric: &str, param: &str, tolerance: f64) -> Self {
        Self {
            id: id.into(),
            title: title.into(),
            metric: metric.into(),
            param: param.into(),
            tolerance,
            expected_order: None,
            monotone: false,
            rungs: Vec::new(),
            checks: Vec::new(),
            note: String::new(),
            reported_only: false,
        }
    }

    /// Observed order: least-squares slope of ln(error) against ln(param) over the rungs
    /// (None with fewer than two rungs or a zero error).
    pub fn order(&self) -> Option<f64> {
        log_slope(self.rungs.iter().map(|r| (r.param, r.error)))
    }

    /// Whether the ladder is a convergence study (an order is expected, or the error must fall):
    /// otherwise the slope of the error is reported as a slope, not as an order.
    pub fn reports_order(&self) -> bool {
        self.expected_order.is_some() || self.monotone
    }

    /// Error against cost: least-squares slope of ln(error) against ln(run time).
    pub fn cost_order(&self) -> Option<f64> {
        log_slope(self.rungs.iter().map(|r| (r.seconds, r.error)))
    }

    /// The verdict: the finest rung within tolerance, every error finite, the error falling
    /// at each refinement if the case says it must, the observed order within the expected
    /// range (when two or more rungs ran) and every named check holding.
    pub fn verdict(&self) -> Verdict {
        if self.reported_only {
            let line = match self.rungs.last() {
                Some(r) => format!(
                    "REPORTED (not held; the tolerance {:.1e} is the held case's): error {:.3e} at {}",
                    self.tolerance, r.error, r.setting
                ),
                None => "REPORTED".into(),
            };
            let ran = self.rungs.iter().all(|r| !r.error.is_nan()) && self.checks.iter().all(|c| c.1);
            return Verdict {
                pass: ran,
                line: if ran {
                    line
                } else {
                    format!("FAIL: the reported case did not run ({line})")
                },
            };
        }
        let mut fails: Vec<String> = Vec::new();
        if self.rungs.iter().any(|r| !r.error.is_finite()) {
            fails.push("an error is not finite".into());
        }
        if let Some(last) = self.rungs.last() {
            if last.error.is_nan() || last.error > self.tolerance {
                fails.push(format!(
                    "error {:.3e} at {} exceeds the tolerance {:.1e}",
                    last.error, last.setting, self.tolerance
                ));
            }
        }
        if self.monotone
            && self
                .rungs
                .windows(2)
                .any(|w| w[1].error.partial_cmp(&w[0].error) != Some(std::cmp::Ordering::Less))
        {
            fails.push("the error does not fall at every refinement".into());
        }
        if let (Some((lo, hi)), Some(p)) = (self.expected_order, self.order()) {
            if !(p >= lo && p <= hi) {
                fails.push(format!("observed order {p:.2} outside [{lo}, {hi}]"));
            }
        }
        for (name, ok) in &self.checks {
            if !ok {
                fails.push(format!("check failed: {name}"));
            }
        }
        if fails.is_empty() {
            let mut line = match self.rungs.last() {
                Some(r) => format!(
                    "PASS: error {:.3e} at {} within {:.1e}",
                    r.error, r.setting, self.tolerance
                ),
                None => "PASS".to_string(),
            };
            if let (Some(p), true) = (self.order(), self.reports_order()) {
                line.push_str(&format!(", observed order {p:.2}"));
            }
            if !self.checks.is_empty() {
                line.push_str(&format!(", {} checks hold", self.checks.len()));
            }
            Verdict { pass: true, line }
        } else {
            Verdict {
                pass: false,
                line: format!("FAIL: {}", fails.join("; ")),
            }
        }
    }
}

/// Least-squares slope of ln y against ln x (None with fewer than two usable points).
pub fn log_slope(points: impl Iterator<Item = (f64, f64)>) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .filter(|&(x, y)| x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx == 0.0 {
        return None;
    }
    Some(pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx)
}

/// Runs `f` and returns its value with the wall time it took (s).
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t0 = Instant::now();
    let v = f();
    (v, t0.elapsed().as_secs_f64())
}

/// A case group that could not run: reported as a failed case naming the error.
fn failed(id: &str, title: &str, e: &CaseError) -> Case {
    let mut c = Case::new(id, title, "-", "-", 0.0);
    c.checks.push((format!("the case ran ({e})"), false));
    c
}

/// Every verification case (1–12 and 16–22), in order. Cases 13–15 are
/// [`stability_table`].
pub fn all_cases(mode: Mode) -> Vec<Case> {
    let mut out = Vec::new();
    for (group, run) in groups() {
        match run(mode) {
            Ok(cases) => out.extend(cases),
            Err(e) => out.push(failed(group, "case group", &e)),
        }
    }
    out
}

type Group = fn(Mode) -> Result<Vec<Case>, CaseError>;

/// The case groups by the spec's numbering, so that one group can be run alone.
pub fn groups() -> Vec<(&'static str, Group)> {
    vec![
        ("1", sph_cases::kernel_cases as Group),
        ("2", sph_cases::rest_case),
        ("3", sph_cases::couette_cases),
        ("4", sph_cases::poiseuille_case),
        ("5", sph_cases::artificial_viscosity_case),
        ("6", dem_cases::hertz_cases),
        ("7", dem_cases::jkr_curve_case),
        ("8", dem_cases::damping_case),
        ("9", dem_cases::tangential_cases),
        ("10", coupled_cases::momentum_case),
        ("11", coupled_cases::lone_primary_cases),
        ("12", coupled_cases::doublet_case),
        ("16", sph_cases::grid_couette_cases),
        ("17", hydro_cases::group("17")),
        ("18", hydro_cases::group("18")),
        ("19", hydro_cases::group("19")),
        ("20", hydro_cases::group("20")),
        ("21", hydro_cases::group("21")),
        ("22", hydro_cases::group("22")),
    ]
}

/// Runs one group by its spec number.
pub fn run_group(id: &str, mode: Mode) -> Result<Vec<Case>, CaseError> {
    match groups().into_iter().find(|(g, _)| *g == id) {
        Some((_, run)) => run(mode),
        None => Err(format!(
            "no verification case {id} (cases are 1–12 and 16–22; 13–15 are the stability table)"
        )
        .into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ladder(errors: &[f64], tol: f64) -> Case {
        let mut c = Case::new("x", "test", "e", "h", tol);
        for (k, &e) in errors.iter().enumerate() {
            c.rungs.push(Rung {
                setting: format!("h = {}", 0.5f64.powi(k as i32)),
                param: 0.5f64.powi(k as i32),
                error: e,
                seconds: 2f64.powi(k as i32),
                detail: String::new(),
            });
        }
        c
    }

    #[test]
    fn second_order_ladder_passes_and_reports_its_order() {
        let mut c = ladder(&[4e-2, 1e-2, 2.5e-3], 5e-3);
        c.expected_order = Some((1.8, 2.2));
        c.monotone = true;
        let v = c.verdict();
        assert!(v.pass, "{}", v.line);
        assert!((c.order().unwrap() - 2.0).abs() < 1e-12);
        assert!((c.cost_order().unwrap() + 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_deliberately_broken_tolerance_fails() {
        // The same ladder with a tolerance below its finest error must fail, naming the error.
        let c = ladder(&[4e-2, 1e-2, 2.5e-3], 1e-3);
        let v = c.verdict();
        assert!(!v.pass);
        assert!(v.line.contains("exceeds the tolerance"), "{}", v.line);
    }

    #[test]
    fn wrong_order_rising_error_nan_and_failed_checks_fail() {
        let mut c = ladder(&[4e-2, 2e-2, 1e-2], 1.0);
        c.expected_order = Some((1.8, 2.2));
        assert!(!c.verdict().pass, "first order where second is expected");
        let mut c = ladder(&[1e-2, 2e-2], 1.0);
        c.monotone = true;
        assert!(!c.verdict().pass, "rising error");
        assert!(!ladder(&[f64::NAN], 1.0).verdict().pass, "NaN error");
        let mut c = ladder(&[1e-9], 1.0);
        c.checks.push(("restitution falls".into(), false));
        assert!(!c.verdict().pass);
        c.checks[0].1 = true;
        assert!(c.verdict().pass);
    }

    #[test]
    fn unknown_group_is_a_clear_error() {
        let e = run_group("99", Mode::Quick).unwrap_err().to_string();
        assert!(e.contains("no verification case 99"), "{e}");
    }
}
