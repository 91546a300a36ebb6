//! How the primaries spread across a channel between two walls.

/// Root-mean-square distance of the primaries from the mid-plane, over the channel height:
/// s = √⟨(y/H − ½)²⟩ (dimensionless), for wall-normal coordinates `ys` (m) in a channel of
/// height `height` (m) whose bottom wall is at y = 0. Primaries spread evenly over the whole
/// channel give 1/√12 ≈ 0.289; gathered at the mid-plane, 0; all touching the walls, about ½.
/// Primaries drifting towards the mid-plane show as s falling, towards the walls as s rising.
/// NaN for no primaries.
pub fn wall_normal_spread(ys: impl IntoIterator<Item = f64>, height: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for y in ys {
        let z = y / height - 0.5;
        sum += z * z;
        n += 1;
    }
    (sum / n as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_even_spread_gives_one_over_root_twelve_and_the_mid_plane_zero() {
        let h = 2.0e-5;
        // Midpoints of 10 000 equal slices: the discrete uniform's √((1 − 1/n²)/12).
        let n = 10_000;
        let even = (0..n).map(|k| (k as f64 + 0.5) / n as f64 * h);
        let exact = ((1.0 - 1.0 / (n * n) as f64) / 12.0).sqrt();
        assert!((wall_normal_spread(even, h) - exact).abs() < 1e-12);
        assert_eq!(wall_normal_spread([0.5 * h; 3], h), 0.0);
        // Two primaries at the quarter planes: ¼ each side.
        assert!((wall_normal_spread([0.25 * h, 0.75 * h], h) - 0.25).abs() < 1e-15);
        assert!(wall_normal_spread([], h).is_nan());
    }
}
