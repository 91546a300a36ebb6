//! Per-sample summary measures and the agglomeration regime (model §7).

use serde::{Deserialize, Serialize};

use crate::clusters::Aggregate;
use crate::shape::{fractal_dimension, Shape};

/// n* below which a configuration is of the low regime (model §7).
pub const REGIME_LOW_BELOW: f64 = 0.015;
/// n* above which a configuration is of the high regime (model §7).
pub const REGIME_HIGH_ABOVE: f64 = 0.1;

/// Agglomeration regime from n* (model §7): low n* < 0.015 ≤ intermediate ≤ 0.1 < high.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Regime {
    /// n* < 0.015: mostly lone primaries.
    Low,
    /// 0.015 ≤ n* ≤ 0.1: breakage and agglomeration balance.
    Intermediate,
    /// n* > 0.1: one or a few large aggregates.
    High,
}

impl Regime {
    /// Lower-case name (`low`, `intermediate`, `high`).
    pub fn name(&self) -> &'static str {
        match self {
            Regime::Low => "low",
            Regime::Intermediate => "intermediate",
            Regime::High => "high",
        }
    }
}

/// The regime of a configuration of `primaries` primaries with a given n*: none for fewer
/// than two, whose n* (1 for a lone primary) says nothing about agglomeration.
pub fn regime_of(primaries: usize, n_star: f64) -> Option<Regime> {
    (primaries >= 2).then(|| regime(n_star))
}

/// The regime of a given n*.
pub fn regime(n_star: f64) -> Regime {
    if n_star < REGIME_LOW_BELOW {
        Regime::Low
    } else if n_star <= REGIME_HIGH_ABOVE {
        Regime::Intermediate
    } else {
        Regime::High
    }
}

/// Summary measures of one configuration (the names match `summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Total primaries N.
    pub primaries: usize,
    /// Number of aggregates (lone primaries included).
    pub aggregates: usize,
    /// ⟨n⟩ = N / aggregates, the mean number of primaries per aggregate.
    pub n_mean: f64,
    /// n* = ⟨n⟩ / N.
    pub n_star: f64,
    /// R_g* = 2⟨R_g⟩/d, the mean over all aggregates with lone primaries at R_g = 0.
    pub rg_star: f64,
    /// Size of the largest aggregate.
    pub largest: usize,
    /// Regime of n*; none with fewer than two primaries ([`regime_of`]).
    pub regime: Option<Regime>,
    /// Shape class of the largest aggregate (the first of equal size).
    pub shape: Shape,
    /// Aggregates that connect to their own periodic image.
    pub wrapping: usize,
    /// Mass–radius fractal dimension over the aggregates, when there are enough sizes.
    pub fractal_dimension: Option<f64>,
}

/// Summarises aggregates of primaries of diameter `diameter` (m). Empty input gives zeros.
pub fn summarize(aggs: &[Aggregate], diameter: f64) -> Summary {
    let primaries: usize = aggs.iter().map(Aggregate::size).sum();
    let count = aggs.len();
    let largest_agg = aggs.iter().fold(None::<&Aggregate>, |best, a| match best {
        Some(b) if b.size() >= a.size() => Some(b),
        _ => Some(a),
    });
    if count == 0 {
        return Summary {
            primaries: 0,
            aggregates: 0,
            n_mean: 0.0,
            n_star: 0.0,
            rg_star: 0.0,
            largest: 0,
            regime: None,
            shape: Shape::LonePrimary,
            wrapping: 0,
            fractal_dimension: None,
        };
    }
    let n_mean = primaries as f64 / count as f64;
    let n_star = n_mean / primaries as f64;
    let rg_mean = aggs.iter().map(|a| a.radius_of_gyration).sum::<f64>() / count as f64;
    let sizes: Vec<(usize, f64)> = aggs
        .iter()
        .filter(|a| !a.wraps)
        .map(|a| (a.size(), a.radius_of_gyration))
        .collect();
    Summary {
        primaries,
        aggregates: count,
        n_mean,
        n_star,
        rg_star: 2.0 * rg_mean / diameter,
        largest: largest_agg.map_or(0, Aggregate::size),
        regime: regime_of(primaries, n_star),
        shape: largest_agg.map_or(Shape::LonePrimary, |a| a.shape),
        wrapping: aggs.iter().filter(|a| a.wraps).count(),
        fractal_dimension: fractal_dimension(&sizes),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regime_boundaries_follow_the_spec() {
        assert_eq!(regime(0.0149), Regime::Low);
        assert_eq!(regime(0.015), Regime::Intermediate);
        assert_eq!(regime(0.1), Regime::Intermediate);
        assert_eq!(regime(0.1001), Regime::High);
        // Fewer than two primaries have no regime (a lone one has n* = 1).
        assert_eq!(regime_of(1, 1.0), None);
        assert_eq!(regime_of(0, 0.0), None);
        assert_eq!(regime_of(2, 1.0), Some(Regime::High));
    }
}
