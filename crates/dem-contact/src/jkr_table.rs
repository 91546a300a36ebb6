//! The JKR contact radius from a universal table (model §4).
//!
//! In scaled units (A = a/ℓ = s², Δ = δR/ℓ², see [`crate::jkr`]) the stable branch is the
//! root s(Δ) of g(s) = s⁴ − 2s − Δ = 0 with g'(s) = 4s³ − 2 > 0, one curve for every E, R
//! and γ. It is tabled once, at compile time, as cubic Hermite pieces on nodes Δ_k = −1 + k/32
//! (s(−1) = 1 exactly, below the break-off Δ_c = −(3/16)^{1/3}), up to Δ = 63: the node values
//! are roots to round-off and the node slopes s' = 1/g'(s). A lookup is the piece's cubic
//! (error below 1e-8) and one Newton step whose slope is the cubic's own derivative, so it
//! takes no division: s ← s − g(s) s'(Δ). The step squares the error, and the slope's error
//! (of order h³) multiplies it, leaving round-off. Beyond the table the caller uses the
//! iteration from the previous radius or the closed form.

/// First node of the table (Δ = −1, where s = 1).
const START: f64 = -1.0;
/// Nodes per unit of Δ: the spacing is 1/32.
const PER_UNIT: f64 = 32.0;
/// Pieces of the table: Δ from −1 to 63.
const PIECES: usize = 64 * 32;

/// Root of s⁴ − 2s − d = 0 on the stable branch by Newton's method from `s` (≥ the root's
/// branch, s > 2^{−1/3}): at compile time, where no square root is available.
const fn branch_root(d: f64, mut s: f64) -> f64 {
    let mut i = 0;
    while i < 100 {
        let s3 = s * s * s;
        let step = (s3 * s - 2.0 * s - d) / (4.0 * s3 - 2.0);
        s -= step;
        if step == 0.0 {
            break;
        }
        i += 1;
    }
    s
}

/// The pieces' cubic coefficients in the piece's fraction f ∈ [0, 1):
/// s = c0 + f (c1 + f (c2 + f c3)).
const fn table() -> [[f64; 4]; PIECES] {
    let h = 1.0 / PER_UNIT;
    let mut out = [[0.0; 4]; PIECES];
    let mut s0 = 1.0;
    let mut m0 = h / (4.0 * s0 * s0 * s0 - 2.0);
    let mut k = 0;
    while k < PIECES {
        let d1 = START + (k + 1) as f64 * h;
        // Continuation from the node below; a step up in Δ stays on the branch.
        let s1 = branch_root(d1, s0 + h);
        let m1 = h / (4.0 * s1 * s1 * s1 - 2.0);
        out[k] = [s0, m0, 3.0 * (s1 - s0) - 2.0 * m0 - m1, 2.0 * (s0 - s1) + m0 + m1];
        s0 = s1;
        m0 = m1;
        k += 1;
    }
    out
}

static TABLE: [[f64; 4]; PIECES] = table();

/// Largest scaled overlap the table covers: Δ < 63.
pub const JKR_TABLE_END: f64 = START + PIECES as f64 / PER_UNIT;

/// s = √A on the stable JKR branch at scaled overlap `d` (−1 ≤ Δ < 63), from the table and
/// one division-free Newton step; `None` outside the table (NaN included).
///
/// ```
/// use floc_dem_contact::jkr_table::jkr_scaled_root_tabled;
/// let s = jkr_scaled_root_tabled(1.5).unwrap();
/// assert!((s.powi(4) - 2.0 * s - 1.5).abs() < 1e-15);
/// ```
#[inline(always)]
pub fn jkr_scaled_root_tabled(d: f64) -> Option<f64> {
    let t = (d - START) * PER_UNIT;
    if !(t >= 0.0 && t < PIECES as f64) {
        return None;
    }
    let k = t as usize;
    let f = t - k as f64;
    let [c0, c1, c2, c3] = TABLE[k];
    let s = c0 + f * (c1 + f * (c2 + f * c3));
    // ds/dΔ of the cubic approximates the Newton step's inverse slope q = 1/g'(s); one
    // division-free Newton step for the reciprocal, q ← q (2 − q g'(s)), squares its error.
    let q = (c1 + f * (2.0 * c2 + 3.0 * f * c3)) * PER_UNIT;
    let s2 = s * s;
    let q = q * (2.0 - q * (4.0 * s2 * s - 2.0));
    Some(s - (s2 * s2 - 2.0 * s - d) * q)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// a·b as an unevaluated sum hi + lo (Dekker's product, no FMA needed).
    fn two_product(a: f64, b: f64) -> (f64, f64) {
        let split = |x: f64| {
            let c = 134_217_729.0 * x; // 2^27 + 1
            let hi = c - (c - x);
            (hi, x - hi)
        };
        let p = a * b;
        let ((ah, al), (bh, bl)) = (split(a), split(b));
        (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
    }

    /// x + y exactly as hi + lo (Knuth's two-sum).
    fn two_sum(x: f64, y: f64) -> (f64, f64) {
        let s = x + y;
        let v = s - x;
        (s, (x - (s - v)) + (y - v))
    }

    /// g(s) = s⁴ − 2s − d in double-double arithmetic, rounded to f64 at the end: about 30
    /// digits, so Newton's method on it converges to the root's correctly rounded value and
    /// past it (the root as hi + lo).
    fn residual_dd(hi: f64, lo: f64, d: f64) -> f64 {
        // s² with s = hi + lo, to double-double.
        let (p, e) = two_product(hi, hi);
        let (s2h, s2l) = two_sum(p, e + 2.0 * hi * lo);
        let (q, e2) = two_product(s2h, s2h);
        let s4l = e2 + 2.0 * s2h * s2l;
        let (a, b) = two_sum(q, -2.0 * hi);
        let (c, e3) = two_sum(a, -d);
        c + (e3 + b + s4l - 2.0 * lo)
    }

    fn root_dd(d: f64) -> (f64, f64) {
        let (mut hi, mut lo) = (branch_root(d, 1.5_f64.max(d.abs().sqrt().sqrt() + 1.0)), 0.0);
        for _ in 0..4 {
            let g = residual_dd(hi, lo, d);
            let s = hi + lo;
            let step = g / (4.0 * s * s * s - 2.0);
            let (h, l) = two_sum(hi, -step);
            (hi, lo) = two_sum(h, l + lo);
        }
        (hi, lo)
    }

    #[test]
    fn the_table_gives_the_root_to_round_off_over_its_whole_range() {
        // From below the break-off Δ_c = −(3/16)^{1/3} to the end, with points placed at the
        // nodes, the piece middles and irrational spots in between.
        let n = 400_000;
        let mut worst: (f64, f64) = (0.0, 0.0);
        for i in 0..n {
            let d =
                -0.58 + (JKR_TABLE_END - 1e-9 + 0.58) * (i as f64 + 0.5 * (i % 7) as f64 / 7.0) / n as f64;
            let s = jkr_scaled_root_tabled(d).unwrap();
            let (hi, lo) = root_dd(d);
            let rel = ((s - hi) - lo).abs() / hi;
            if rel > worst.0 {
                worst = (rel, d);
            }
        }
        // The Hermite pieces err by < 1e-8; one Newton step leaves round-off (a few ulp).
        assert!(
            worst.0 < 1e-15,
            "largest relative error {:e} at Δ = {}",
            worst.0,
            worst.1
        );
    }

    #[test]
    fn the_table_starts_and_ends_where_it_says() {
        assert_eq!(jkr_scaled_root_tabled(-1.0), Some(1.0));
        assert!(jkr_scaled_root_tabled(-1.0 - 1e-12).is_none());
        assert!(jkr_scaled_root_tabled(JKR_TABLE_END).is_none());
        assert!(jkr_scaled_root_tabled(f64::NAN).is_none());
        assert!(jkr_scaled_root_tabled(JKR_TABLE_END - 1e-9).is_some());
    }

    #[test]
    fn the_root_agrees_with_the_closed_form() {
        // The break-off: s_c = (3/2)^{1/3} at Δ_c = −(3/16)^{1/3}; the zero-force radius
        // A0 = 9^{1/3} at Δ0 = A0² − 2√A0; and the closed form anywhere.
        let dc = -(3.0_f64 / 16.0).cbrt();
        let sc = jkr_scaled_root_tabled(dc).unwrap();
        assert!(
            (sc - 1.5_f64.cbrt()).abs() < 1e-15 * sc,
            "{sc} against {}",
            1.5_f64.cbrt()
        );
        let a0 = 9.0_f64.cbrt();
        let s0 = jkr_scaled_root_tabled(a0 * a0 - 2.0 * a0.sqrt()).unwrap();
        assert!((s0 * s0 - a0).abs() < 1e-15 * a0, "{} against {a0}", s0 * s0);
        for d in [-0.5, 0.0, 0.3, 2.0, 7.7, 40.0, 62.5] {
            let closed = crate::jkr::jkr_scaled_radius(d).sqrt();
            let s = jkr_scaled_root_tabled(d).unwrap();
            assert!(
                (s - closed).abs() < 1e-14 * closed,
                "Δ = {d}: {s} against {closed}"
            );
        }
    }
}
