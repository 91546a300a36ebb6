//! The liquid's velocity and its gradient at a point off the particles: a kernel-weighted
//! linear least-squares fit (moving least squares of order one) of the fluid velocities
//! around the point x,
//!
//! ```text
//! minimise Σ_j w_j |u_j − u0 − G r_j|²,   r_j = x_j − x,  w_j = V_j W(|r_j|)
//! ```
//!
//! which gives u(x) = u0 and ∇u = G. It reproduces a linear field exactly, also where the
//! neighbourhood is one-sided (a point within h of a wall, whose fluid lies on one side
//! only), where the Shepard average Σ w u / Σ w is off by G (x̄ − x). Where the neighbours do
//! not span three dimensions the fit falls back to the Shepard average with no gradient.

use glam::{DMat3, DVec3};

/// The liquid at a point: its velocity u0, m/s, and gradient G (column b is ∂u/∂x_b), 1/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearFit {
    /// u0, m/s.
    pub velocity: DVec3,
    /// G, with G · r the velocity change over a displacement r.
    pub gradient: DMat3,
}

impl LinearFit {
    /// The fitted velocity at displacement `r` from the point, u0 + G r.
    #[inline]
    pub fn velocity_at(&self, r: DVec3) -> DVec3 {
        self.velocity + self.gradient * r
    }

    /// The fit as 12 numbers: u0, then G column by column (for checkpoints).
    pub fn to_array(&self) -> [f64; 12] {
        let mut a = [0.0; 12];
        a[..3].copy_from_slice(&self.velocity.to_array());
        a[3..].copy_from_slice(&self.gradient.to_cols_array());
        a
    }

    /// The fit of [`to_array`](Self::to_array)'s numbers.
    pub fn from_array(a: &[f64; 12]) -> Self {
        let mut g = [0.0; 9];
        g.copy_from_slice(&a[3..]);
        LinearFit {
            velocity: DVec3::new(a[0], a[1], a[2]),
            gradient: DMat3::from_cols_array(&g),
        }
    }

    /// The vorticity ∇ × u of the fit, 1/s.
    #[inline]
    pub fn vorticity(&self) -> DVec3 {
        // G.col(b)[a] = ∂u_a/∂x_b.
        let g = |a: usize, b: usize| self.gradient.col(b)[a];
        DVec3::new(g(2, 1) - g(1, 2), g(0, 2) - g(2, 0), g(1, 0) - g(0, 1))
    }
}

/// The linear fit of the velocities `u_j` at offsets `r_j` with weights `w_j` (items
/// `(r_j, u_j, w_j)`, `scale` a length of the neighbourhood's size, m, which conditions the
/// normal equations). `None` without a neighbour of positive weight.
pub fn linear_velocity_fit(
    neighbours: impl Iterator<Item = (DVec3, DVec3, f64)>,
    scale: f64,
) -> Option<LinearFit> {
    let fits = linear_fits(neighbours.map(|(r, u, w)| (r, [u.x, u.y, u.z], w)), scale)?;
    Some(LinearFit::from_components(&fits))
}

/// The linear fits (value, gradient) of `N` fields at once from items `(r_j, values_j, w_j)`:
/// the normal equations are the same for every field, so they are formed and factored once.
/// `None` without a neighbour of positive weight; the Shepard averages with no gradient where
/// the offsets do not span three dimensions.
pub fn linear_fits<const N: usize>(
    neighbours: impl Iterator<Item = (DVec3, [f64; N], f64)>,
    scale: f64,
) -> Option<[(f64, DVec3); N]> {
    // Normal equations in the scaled offsets s = r/scale: A c = b, A = Σ w [1 sᵀ; s s sᵀ],
    // b = Σ w [uᵀ; s uᵀ] (4 × N), c = [u0ᵀ; (∇u scale)ᵀ].
    let inv = 1.0 / scale;
    let mut a = [[0.0f64; 4]; 4];
    let mut b = [[0.0f64; N]; 4];
    for (r, u, w) in neighbours {
        if w <= 0.0 {
            continue;
        }
        let s = r * inv;
        let v = [w, w * s.x, w * s.y, w * s.z];
        let t = [1.0, s.x, s.y, s.z];
        for i in 0..4 {
            for j in i..4 {
                a[i][j] += v[i] * t[j];
            }
            for c in 0..N {
                b[i][c] += v[i] * u[c];
            }
        }
    }
    let wsum = a[0][0];
    if wsum <= 0.0 {
        return None;
    }
    let mut out = [(0.0, DVec3::ZERO); N];
    // Cholesky A = L Lᵀ; a pivot below 1e-8 of the weight sum means the offsets do not span
    // three dimensions.
    let mut l = [[0.0f64; 4]; 4];
    for j in 0..4 {
        let mut d = a[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if d.is_nan() || d <= 1e-8 * wsum {
            for c in 0..N {
                out[c] = (b[0][c] / wsum, DVec3::ZERO);
            }
            return Some(out);
        }
        l[j][j] = d.sqrt();
        for i in j + 1..4 {
            let mut s = a[j][i];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / l[j][j];
        }
    }
    for c in 0..N {
        let mut y = [0.0; 4];
        for i in 0..4 {
            let mut s = b[i][c];
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        let mut x = [0.0; 4];
        for i in (0..4).rev() {
            let mut s = y[i];
            for k in i + 1..4 {
                s -= l[k][i] * x[k];
            }
            x[i] = s / l[i][i];
        }
        out[c] = (x[0], DVec3::new(x[1], x[2], x[3]) * inv);
    }
    Some(out)
}

impl LinearFit {
    /// The fit of a vector field from the fits of its x, y, z components (the first three
    /// of `c`).
    pub fn from_components<const N: usize>(c: &[(f64, DVec3); N]) -> Self {
        LinearFit {
            velocity: DVec3::new(c[0].0, c[1].0, c[2].0),
            // Column b of G is ∂u/∂x_b: row a of the gradients is ∇u_a.
            gradient: DMat3::from_cols(c[0].1, c[1].1, c[2].1).transpose(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{Kernel, Lucy};

    /// A lattice of spacing `dx` around the origin within support `h`, only above y = `floor`.
    fn neighbourhood(h: f64, dx: f64, shift: DVec3, floor: f64) -> Vec<DVec3> {
        let n = (h / dx).ceil() as i32 + 1;
        let mut out = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                for k in -n..=n {
                    let r = DVec3::new(i as f64, j as f64, k as f64) * dx + shift;
                    if r.length() < h && r.y > floor {
                        out.push(r);
                    }
                }
            }
        }
        out
    }

    #[test]
    fn a_linear_field_is_fitted_exactly_in_the_bulk_and_next_to_a_wall() {
        let (h, dx) = (2.6e-5, 1.11e-5);
        let k = Lucy::new(h);
        let g = DMat3::from_cols(
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(375.0, 0.0, 0.0),
            DVec3::new(0.0, 20.0, -3.0),
        );
        let u0 = DVec3::new(0.03, -1e-3, 2e-3);
        let shift = DVec3::new(0.3, 0.45, 0.1) * dx;
        for floor in [-1.0, -0.4 * dx, 0.2 * dx] {
            let nb = neighbourhood(h, dx, shift, floor);
            let items = nb.iter().map(|&r| (r, u0 + g * r, k.value(r.length())));
            let fit = linear_velocity_fit(items.clone(), h).unwrap();
            assert!(
                (fit.velocity - u0).length() < 1e-12 * u0.length(),
                "floor {floor}: {fit:?}"
            );
            let err = (fit.gradient - g)
                .to_cols_array()
                .iter()
                .map(|x| x.abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-9 * 375.0, "floor {floor}: gradient off by {err}");
            // Simple shear u = γ̇ y x̂ has vorticity −γ̇ ẑ.
            assert!((fit.vorticity().z - (0.0 - 375.0)).abs() < 1e-8);
            // One-sided, the Shepard average is off (the reason for the fit).
            if floor > 0.0 {
                let (mut ws, mut us) = (0.0, DVec3::ZERO);
                for (_, u, w) in items {
                    ws += w;
                    us += w * u;
                }
                assert!((us / ws - u0).length() > 1e-3 * 375.0 * dx);
            }
        }
    }

    #[test]
    fn a_flat_neighbourhood_falls_back_to_the_shepard_average() {
        let items = (0..5).map(|i| (DVec3::new(i as f64, 1.0, 0.0), DVec3::X * i as f64, 1.0));
        let fit = linear_velocity_fit(items, 1.0).unwrap();
        assert_eq!(fit.velocity, DVec3::X * 2.0);
        assert_eq!(fit.gradient, DMat3::ZERO);
        assert!(linear_velocity_fit(std::iter::empty(), 1.0).is_none());
    }
}
