//! Steady-state detection on a time series (⟨n⟩_t).
//!
//! Method (documented in the user guide and tested on synthetic series):
//! 1. **MSER truncation** (White 1997): the start index d minimises the squared standard error
//!    of the mean of the data after it, MSER(d) = Σ_{k≥d} (y_k − ȳ_d)² / (n − d)², over
//!    d ≤ `max_truncation` · n. A minimum at that limit means the series is still in its
//!    transient: not steady.
//! 2. **Drift test** over the window after d: the change of a least-squares line across the
//!    window must stay within `drift_sigmas` standard deviations of the residuals, so a slow
//!    ramp that outlasts the transient is never called steady.
//!
//! The steady mean and standard deviation are those of the window after d.
//!
//! [`detect_steady_watching`] also asks that other series (a cell's wall-normal spread of the
//! primaries) do not drift across the window found on the first: a cell whose ⟨n⟩ has settled
//! while its primaries still migrate across the channel is not yet steady.
//!
//! The policy `floc run` and the studies share: no steady state before [`MIN_STEADY_STRAINS`],
//! a steady window of at least [`MIN_STEADY_WINDOW_STRAINS`], and a run that ends before its
//! steady state reports the mean over its [`last_quarter`].

use serde::Serialize;

use crate::stats::{mean, mean_sd};

/// Shear strains γ̇t before a steady state may be declared: a series still flat because the
/// primaries have barely met is not a plateau (the reference cell looked steady at ⟨n⟩ = 1.08
/// after 16 strains, then rose to a 1.1–1.8 band by 40).
pub const MIN_STEADY_STRAINS: f64 = 50.0;

/// Shear strains a steady window of ⟨n⟩ must span: over a shorter one the drift test cannot
/// see the slow creep of a dispersed cell's ⟨n⟩ (docs/steady.md: Re 15, Ad 6e-4 was declared
/// steady at 55 strains with n* 10 % below that of its 1 000-strain run).
pub const MIN_STEADY_WINDOW_STRAINS: f64 = 200.0;

/// Fewest samples in the last quarter for [`last_quarter`] to give an estimate.
pub const LAST_QUARTER_MIN_SAMPLES: usize = 4;

/// Mean and spread of `values` over a window of samples.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Average {
    /// Time of the first sample.
    pub start_time: f64,
    /// Time of the last sample.
    pub end_time: f64,
    /// Mean over the window.
    pub mean: f64,
    /// Standard deviation over the window.
    pub std: f64,
    /// Samples in the window.
    pub samples: usize,
}

/// Mean and spread over the last quarter of the samples (at least
/// [`LAST_QUARTER_MIN_SAMPLES`] in it): the estimate of ⟨n⟩ of a run that ended before its
/// steady state, where one sample is as noisy as ⟨n⟩ itself (±5 % in the reference cell).
pub fn last_quarter(times: &[f64], values: &[f64]) -> Option<Average> {
    let n = values.len().min(times.len());
    let k = n / 4;
    if k < LAST_QUARTER_MIN_SAMPLES {
        return None;
    }
    let (m, sd) = mean_sd(&values[n - k..n]);
    Some(Average {
        start_time: times[n - k],
        end_time: times[n - 1],
        mean: m,
        std: sd,
        samples: k,
    })
}

/// Settings of [`detect_steady`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SteadyOptions {
    /// Largest fraction of the series that may be cut as transient.
    pub max_truncation: f64,
    /// Largest drift across the steady window, in residual standard deviations.
    pub drift_sigmas: f64,
    /// Fewest samples before a decision is attempted.
    pub min_samples: usize,
    /// Shortest steady window, in the units of the times: a window after the truncation that
    /// spans less is not yet a steady state (a drift test over a short window cannot see a
    /// slow creep; docs/steady.md). 0 = no minimum.
    pub min_window: f64,
}

impl Default for SteadyOptions {
    fn default() -> Self {
        Self {
            max_truncation: 0.5,
            drift_sigmas: 1.0,
            min_samples: 20,
            min_window: 0.0,
        }
    }
}

/// A detected steady state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Steady {
    /// First sample of the steady window.
    pub start_index: usize,
    /// Time of that sample.
    pub start_time: f64,
    /// Time of the last sample.
    pub end_time: f64,
    /// Mean over the window.
    pub mean: f64,
    /// Standard deviation over the window (the spread).
    pub std: f64,
    /// Samples in the window.
    pub samples: usize,
    /// Fitted drift across the window (end − start of the least-squares line).
    pub drift: f64,
}

/// Finds the steady state of `values` sampled at increasing `times`, or `None` if the series is
/// too short, still in its transient, or drifting. See the module documentation.
pub fn detect_steady(times: &[f64], values: &[f64], opts: &SteadyOptions) -> Option<Steady> {
    let n = values.len().min(times.len());
    if n < opts.min_samples.max(4) || values[..n].iter().any(|v| !v.is_finite()) {
        return None;
    }
    // Suffix sums for MSER in O(n).
    let mut s1 = vec![0.0; n + 1];
    let mut s2 = vec![0.0; n + 1];
    for k in (0..n).rev() {
        s1[k] = s1[k + 1] + values[k];
        s2[k] = s2[k + 1] + values[k] * values[k];
    }
    let dmax = ((n as f64 * opts.max_truncation) as usize).min(n - 4);
    let mut best = (f64::INFINITY, 0usize);
    for d in 0..=dmax {
        let m = (n - d) as f64;
        let ss = (s2[d] - s1[d] * s1[d] / m).max(0.0);
        let mser = ss / (m * m);
        if mser < best.0 {
            best = (mser, d);
        }
    }
    let d = best.1;
    if d == dmax && dmax > 0 {
        return None;
    }
    window_from(times, values, d, opts)
}

/// The steady state over the window of `values` from sample `d` to the end, if that window
/// spans at least `opts.min_window` and does not drift.
fn window_from(times: &[f64], values: &[f64], d: usize, opts: &SteadyOptions) -> Option<Steady> {
    let n = values.len().min(times.len());
    if d + 4 > n || times[n - 1] - times[d] < opts.min_window {
        return None;
    }
    let (t, y) = (&times[d..n], &values[d..n]);
    let fit = WindowFit::of(t, y);
    if fit.drifts(opts) {
        return None;
    }
    Some(Steady {
        start_index: d,
        start_time: times[d],
        end_time: times[n - 1],
        mean: fit.mean,
        std: fit.std,
        samples: y.len(),
        drift: fit.drift,
    })
}

/// The least-squares line through a window of samples, and the spread about it.
struct WindowFit {
    mean: f64,
    /// Standard deviation about the mean.
    std: f64,
    /// Root mean square of the residuals about the line.
    resid: f64,
    /// Change of the line across the window.
    drift: f64,
}

impl WindowFit {
    fn of(t: &[f64], y: &[f64]) -> Self {
        let m = y.len() as f64;
        let (tm, (ym, std)) = (mean(t), mean_sd(y));
        let sxx: f64 = t.iter().map(|&ti| (ti - tm) * (ti - tm)).sum();
        let sxy: f64 = t.iter().zip(y).map(|(&ti, &yi)| (ti - tm) * (yi - ym)).sum();
        let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        let resid = (t
            .iter()
            .zip(y)
            .map(|(&ti, &yi)| (yi - ym - slope * (ti - tm)).powi(2))
            .sum::<f64>()
            / m)
            .sqrt();
        Self {
            mean: ym,
            std,
            resid,
            drift: slope * (t[t.len() - 1] - t[0]),
        }
    }

    /// Whether the line changes across the window by more than `drift_sigmas` residual
    /// standard deviations (NaN drifts).
    fn drifts(&self, opts: &SteadyOptions) -> bool {
        let bound = opts.drift_sigmas * self.resid + 1e-12 * self.mean.abs();
        self.drift.abs() > bound || self.drift.is_nan() || bound.is_nan()
    }
}

/// [`detect_steady`] on `values` and on each series of `watched` (sampled at the same
/// `times`): the state is steady once every one of them is, over the window from the latest of
/// their steady starts, where `values` must again span `opts.min_window` and not drift. The
/// mean and spread reported are those of `values` over that window. A watched series is judged
/// on its samples after its last NaN (a run resumed from before it was recorded has NaN there).
pub fn detect_steady_watching(
    times: &[f64],
    values: &[f64],
    watched: &[&[f64]],
    opts: &SteadyOptions,
) -> Option<Steady> {
    let n = values.len().min(times.len());
    let mut start = detect_steady(times, values, opts)?.start_index;
    for series in watched {
        let m = series.len().min(n);
        let known = series[..m]
            .iter()
            .rposition(|v| !v.is_finite())
            .map_or(0, |k| k + 1);
        let s = detect_steady(&times[known..m], &series[known..m], opts)?;
        start = start.max(known + s.start_index);
    }
    window_from(times, values, start, opts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_quarter_needs_four_samples_and_averages_only_them() {
        let times: Vec<f64> = (0..16).map(f64::from).collect();
        // 12 samples at 0, then 1, 3, 1, 3: the last quarter's mean 2, spread 1.
        let mut values = vec![0.0; 12];
        values.extend([1.0, 3.0, 1.0, 3.0]);
        let a = last_quarter(&times, &values).unwrap();
        assert_eq!((a.start_time, a.end_time, a.samples), (12.0, 15.0, 4));
        assert_eq!((a.mean, a.std), (2.0, 1.0));
        assert!(last_quarter(&times[..15], &values[..15]).is_none());
    }
}
