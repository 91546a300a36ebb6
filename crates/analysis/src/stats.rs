//! Means and spreads of samples, summed in order (the run record's and the studies' figures
//! come out bit for bit the same wherever they are computed).

/// Mean of `v`, summed in order (NaN for none).
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Mean and population standard deviation (n in the denominator) of `v`.
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt())
}

/// Sample standard deviation (n − 1 in the denominator); `None` below two values.
pub fn sample_sd(v: &[f64]) -> Option<f64> {
    let n = v.len();
    if n < 2 {
        return None;
    }
    let m = v.iter().sum::<f64>() / n as f64;
    Some((v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt())
}

/// Median of `v` (the mean of the middle two of an even count; NaN for none).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => s[n / 2],
        _ => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// The batch-means standard error of the mean of `y`, successive samples of a correlated
/// series: `y` in `batches` consecutive batches (the remainder left out), SE = sd(batch means)
/// / √batches (sd/√samples would understate it); `None` with fewer samples than batches.
pub fn batch_means_se(y: &[f64], batches: usize) -> Option<f64> {
    let per = y.len().checked_div(batches)?;
    if per == 0 {
        return None;
    }
    let means: Vec<f64> = y.chunks_exact(per).take(batches).map(mean).collect();
    let (_, sd) = mean_sd(&means);
    Some(sd / (batches as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_spread_and_median_of_a_known_sample() {
        let v = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&v), 5.0);
        assert_eq!(mean_sd(&v), (5.0, 2.0));
        // Σ(x − 5)² = 32 over n − 1 = 7.
        assert!((sample_sd(&v).unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-15);
        assert_eq!(sample_sd(&[1.0]), None);
        assert_eq!(median(&v), 4.5);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert!(median(&[]).is_nan() && mean(&[]).is_nan());
    }

    #[test]
    fn batch_means_see_a_correlation_that_sd_over_root_samples_hides() {
        // 1 for 50 samples, then 3 for 50, and a remainder of 5 left out: the ten batch means
        // are five 1s and five 3s, sd 1, SE 1/√10 (sd/√samples would be 0.1).
        let mut y = vec![1.0; 50];
        y.extend([3.0; 50]);
        y.extend([9.0; 5]);
        assert_eq!(batch_means_se(&y, 10), Some(1.0 / 10f64.sqrt()));
        assert_eq!(batch_means_se(&y[..9], 10), None);
        assert_eq!(batch_means_se(&y, 0), None);
    }
}
