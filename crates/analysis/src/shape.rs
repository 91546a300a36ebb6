//! Gyration tensor, its invariants, shape classes and the fractal dimension.

use floc_core::DVec3;
use serde::Serialize;

/// Invariants of the gyration tensor S = (1/M) Σ m_i (r_i − r_cm)(r_i − r_cm)ᵀ, m².
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ShapeInvariants {
    /// Eigenvalues λ1 ≥ λ2 ≥ λ3 ≥ 0 of S, m².
    pub eigenvalues: [f64; 3],
    /// Asphericity b = λ1 − (λ2 + λ3)/2, m² (0 for spherical symmetry).
    pub asphericity: f64,
    /// Acylindricity c = λ2 − λ3, m² (0 for cylindrical symmetry).
    pub acylindricity: f64,
    /// Relative shape anisotropy κ² = 1 − 3(λ1λ2 + λ2λ3 + λ3λ1)/(λ1 + λ2 + λ3)², in [0, 1]:
    /// 0 for spherical symmetry, 1 for points on a line (0 for a lone primary by convention).
    pub anisotropy: f64,
}

impl ShapeInvariants {
    /// R_g = √(λ1 + λ2 + λ3), m.
    pub fn radius_of_gyration(&self) -> f64 {
        self.eigenvalues.iter().sum::<f64>().max(0.0).sqrt()
    }
}

/// Shape class of an aggregate, from its gyration invariants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, PartialOrd, Ord)]
pub enum Shape {
    /// A single primary.
    LonePrimary,
    /// Nearly isotropic: κ² < 0.2.
    CompactSpheroid,
    /// Elongated (κ² ≥ 0.2), thicker than one primary, aspect √(λ1/λ2) below 3.
    ProlateSpheroid,
    /// Flattened: λ2/λ3 exceeds λ1/λ2, thicker than one primary.
    OblateSpheroid,
    /// Elongated, thicker than one primary, aspect √(λ1/λ2) of 3 or more.
    Cylinder,
    /// Elongated and one primary thin: √λ2 < 0.35 d (straight chains have λ2 = 0; a compact
    /// 13-sphere icosahedron has √λ2 ≈ 0.55 d). Dimers are threads.
    Thread,
}

impl Shape {
    /// Lower-case name used in tables and JSON (`compact_spheroid`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Shape::LonePrimary => "lone_primary",
            Shape::CompactSpheroid => "compact_spheroid",
            Shape::ProlateSpheroid => "prolate_spheroid",
            Shape::OblateSpheroid => "oblate_spheroid",
            Shape::Cylinder => "cylinder",
            Shape::Thread => "thread",
        }
    }
}

/// Threshold of κ² below which an aggregate is a compact spheroid.
pub const COMPACT_ANISOTROPY: f64 = 0.2;
/// Threshold of √λ2 / d below which an elongated aggregate is a thread.
pub const THREAD_THICKNESS: f64 = 0.35;
/// Threshold of √(λ1/λ2) at or above which a thick elongated aggregate is a cylinder.
pub const CYLINDER_ASPECT: f64 = 3.0;

/// Classifies an aggregate of `size` primaries of mean diameter `diameter` (m).
pub fn classify(size: usize, inv: &ShapeInvariants, diameter: f64) -> Shape {
    let [l1, l2, l3] = inv.eigenvalues;
    if size <= 1 {
        return Shape::LonePrimary;
    }
    if inv.anisotropy < COMPACT_ANISOTROPY {
        return Shape::CompactSpheroid;
    }
    if l2.max(0.0).sqrt() < THREAD_THICKNESS * diameter {
        return Shape::Thread;
    }
    let elongation = l1 / l2;
    let flatness = if l3 > 0.0 { l2 / l3 } else { f64::INFINITY };
    if flatness > elongation {
        Shape::OblateSpheroid
    } else if elongation >= CYLINDER_ASPECT * CYLINDER_ASPECT {
        Shape::Cylinder
    } else {
        Shape::ProlateSpheroid
    }
}

/// Gyration invariants of point masses `ms` at unwrapped positions `pts` about `centre`.
pub fn gyration_invariants(pts: &[DVec3], ms: &[f64], centre: DVec3) -> ShapeInvariants {
    let mass: f64 = ms.iter().sum();
    let mut s = [[0.0f64; 3]; 3];
    for (&p, &m) in pts.iter().zip(ms) {
        let d = (p - centre).to_array();
        for a in 0..3 {
            for b in 0..3 {
                s[a][b] += m * d[a] * d[b];
            }
        }
    }
    for row in &mut s {
        for v in row.iter_mut() {
            *v /= mass;
        }
    }
    let mut ev = symmetric_eigenvalues(s).map(|v| v.max(0.0));
    ev.sort_by(|a, b| b.total_cmp(a));
    let [l1, l2, l3] = ev;
    let tr = l1 + l2 + l3;
    let anisotropy = if tr > 0.0 {
        1.0 - 3.0 * (l1 * l2 + l2 * l3 + l3 * l1) / (tr * tr)
    } else {
        0.0
    };
    ShapeInvariants {
        eigenvalues: ev,
        asphericity: l1 - 0.5 * (l2 + l3),
        acylindricity: l2 - l3,
        anisotropy: anisotropy.clamp(0.0, 1.0),
    }
}

/// Eigenvalues of a symmetric 3×3 matrix by cyclic Jacobi rotations (to round-off).
fn symmetric_eigenvalues(mut a: [[f64; 3]; 3]) -> [f64; 3] {
    let scale = a.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
    if scale == 0.0 {
        return [0.0; 3];
    }
    for _sweep in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= 1e-15 * scale {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() <= 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A ← Jᵀ A J with the rotation in the (p, q) plane.
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
        }
    }
    [a[0][0], a[1][1], a[2][2]]
}

/// Mass–radius fractal dimension D_f of n ∝ (R_g / a)^{D_f}, by least squares of ln n against
/// ln R_g over the aggregates of 3 or more primaries. `None` unless there are at least three
/// distinct sizes spanning a factor of 2 or more.
pub fn fractal_dimension(sizes_and_rg: &[(usize, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = sizes_and_rg
        .iter()
        .filter(|&&(n, rg)| n >= 3 && rg > 0.0)
        .map(|&(n, rg)| (rg.ln(), (n as f64).ln()))
        .collect();
    let mut sizes: Vec<usize> = sizes_and_rg
        .iter()
        .filter(|p| p.0 >= 3 && p.1 > 0.0)
        .map(|p| p.0)
        .collect();
    sizes.sort_unstable();
    sizes.dedup();
    if sizes.len() < 3 || sizes[sizes.len() - 1] < 2 * sizes[0] {
        return None;
    }
    let k = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / k,
        pts.iter().map(|p| p.1).sum::<f64>() / k,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_matches_a_known_spectrum() {
        // Rotation of diag(3, 2, 1) about z by 30°, then about x by 40°.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let (c2, s2) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
        let rz = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]];
        let rx = [[1.0, 0.0, 0.0], [0.0, c2, -s2], [0.0, s2, c2]];
        let mul = |a: [[f64; 3]; 3], b: [[f64; 3]; 3]| {
            let mut o = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    for k in 0..3 {
                        o[i][j] += a[i][k] * b[k][j];
                    }
                }
            }
            o
        };
        let tr = |a: [[f64; 3]; 3]| std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]));
        let r = mul(rx, rz);
        let m = mul(mul(r, [[3.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]]), tr(r));
        let mut ev = symmetric_eigenvalues(m);
        ev.sort_by(|a, b| b.total_cmp(a));
        for (got, want) in ev.iter().zip([3.0, 2.0, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{ev:?}");
        }
    }

    #[test]
    fn fractal_dimension_of_a_power_law() {
        let data: Vec<(usize, f64)> = [3usize, 5, 8, 13, 21]
            .iter()
            .map(|&n| (n, (n as f64).powf(1.0 / 1.8)))
            .collect();
        assert!((fractal_dimension(&data).unwrap() - 1.8).abs() < 1e-12);
        assert!(fractal_dimension(&data[..2]).is_none());
    }
}
