//! Squeeze-film lubrication between two spheres, or a sphere and a plane (model §5b).
//!
//! ```text
//! F_n = −ζ(h) v_n,   ζ(h) = 6πμ R² / max(h, h_min)   for h < h_range, 0 beyond
//! ```
//!
//! h the surface gap, v_n = dh/dt its rate, R the effective radius (R_i R_j/(R_i + R_j); a
//! sphere against a plane has R = a). This is the leading term of the exact two-sphere
//! resistance as h → 0 (Reynolds' lubrication; Jeffrey & Onishi 1984, Brenner 1961 for the
//! plane): two equal spheres pushed together by a force F close their gap as
//! h(t) = h0 exp(−F t / (6πμR²)) while it dominates their own Stokes drag. It acts along the
//! line of centres only; the tangential and rotational resistances diverge only as ln(1/h)
//! and are left out. Below h_min (the smooth-sphere film would never drain: in the model a
//! contact forms instead, standing for roughness) the resistance is held at its h_min value;
//! beyond h_range the far-field Stokes drag of each sphere alone describes the pair.

use std::f64::consts::PI;

/// Where lubrication acts, in units of the smaller primary radius a.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lubrication {
    /// h_min / a: the gap below which the resistance is held at its value there.
    pub min_gap: f64,
    /// h_range / a: the gap beyond which the film exerts no force.
    pub range: f64,
}

/// Squeeze-film resistance ζ = 6πμR²/max(h, h_min) for a gap `gap` h < `range` (m), else 0,
/// N·s/m (`viscosity` μ in Pa·s, `r_eff` R in m). Zero for a closed gap (h ≤ 0: the contact
/// law acts there).
#[inline]
pub fn squeeze_film_resistance(viscosity: f64, r_eff: f64, gap: f64, min_gap: f64, range: f64) -> f64 {
    if gap <= 0.0 || gap >= range {
        return 0.0;
    }
    6.0 * PI * viscosity * r_eff * r_eff / gap.max(min_gap)
}

impl Lubrication {
    /// The normal relative velocity of a pair after a step `h` under the film alone,
    /// dv_n/dt = −ζ v_n/m_eff, integrated exactly: v_n e^{−ζ h/m_eff} (`m_eff` the pair's
    /// reduced mass, or the sphere's against a wall, kg). The film only slows the gap's change:
    /// no step is too long for it.
    #[inline]
    pub fn relaxed_normal_velocity(v_n: f64, resistance: f64, m_eff: f64, h: f64) -> f64 {
        v_n * (-resistance * h / m_eff).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_resistance_is_the_reynolds_film_held_below_the_minimum_gap() {
        let (mu, a) = (1e-3, 3e-6);
        let r = a / 2.0;
        let z = |h: f64| squeeze_film_resistance(mu, r, h, 0.01 * a, a);
        assert!((z(0.1 * a) - 6.0 * PI * mu * r * r / (0.1 * a)).abs() < 1e-20);
        assert_eq!(z(0.001 * a), z(0.01 * a));
        assert_eq!((z(0.0), z(-1e-9), z(a), z(2.0 * a)), (0.0, 0.0, 0.0, 0.0));
        // The film dominates the pair's own drag (3πμa on the relative velocity of equal
        // spheres) below h = a/2.
        let free = 3.0 * PI * mu * a;
        assert!(z(0.49 * a) > free && z(0.51 * a) < free);
    }

    #[test]
    fn the_exact_step_only_slows_the_gap() {
        let v = Lubrication::relaxed_normal_velocity(-1e-3, 1e-6, 5e-14, 1e-6);
        assert!(v < 0.0 && v > -1e-3);
        assert!(Lubrication::relaxed_normal_velocity(-1e-3, 1e-6, 5e-14, 1.0).abs() < 1e-300);
    }
}
