//! The short-range repulsion between a fluid particle f and a solid s: a linear spring that
//! keeps fluid particle centres out of the solid's sphere,
//!
//! ```text
//! F_f = k (r0 − r) r_fs / r   for 0 < r < r0, else 0;   F_s = −F_f      N
//! ```
//!
//! with r_fs = x_f − x_s, r0 (m) the solid's radius and k (N/m) its stiffness. Central, so it
//! exerts no torque; equal and opposite, so momentum stays conserved. Linear on purpose: a
//! Lennard-Jones-like law (Monaghan 1994) stiffens without bound as a fluid particle closes in,
//! and the primaries, lighter than a fluid particle, cannot integrate that at the SPH step.

use floc_core::DVec3;

use crate::lanes::{zero, Lane};

/// The repulsion's parameters (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolidRepulsion {
    /// Stiffness k, N/m.
    pub stiffness: f64,
    /// Range r0, m.
    pub range: f64,
}

impl SolidRepulsion {
    /// The force on a fluid particle at `d` = x_f − x_s (m) from a solid, `r2` = |d|² (m²), N.
    #[inline(always)]
    pub fn force(&self, d: DVec3, r2: f64) -> DVec3 {
        let k = self.factor(r2, r2.sqrt());
        d * k
    }

    /// k (r0 − r)/r for 0 < r < r0, else 0 (N/m), at |d|² = `r2` and |d| = `r`: the force is
    /// this times r_fs.
    #[inline(always)]
    pub(crate) fn factor<L: Lane>(&self, r2: L, r: L) -> L {
        let on = L::and(r2.lt(L::splat(self.range * self.range)), r2.gt(zero()));
        (L::splat(self.stiffness) * (L::splat(self.range) - r) / r).keep(on)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_repulsion_is_a_linear_spring_inside_its_range() {
        let rep = SolidRepulsion {
            stiffness: 2.0,
            range: 3.0,
        };
        let d = DVec3::new(1.0, 2.0, 2.0); // r = 3: at the range
        assert_eq!(rep.force(d, d.length_squared()), DVec3::ZERO);
        let d = DVec3::new(0.0, 0.0, 4.0);
        assert_eq!(rep.force(d, 16.0), DVec3::ZERO);
        assert_eq!(rep.force(DVec3::ZERO, 0.0), DVec3::ZERO);
        let d = DVec3::new(0.6, 0.0, 0.8); // r = 1: k (r0 − r) = 4 N away from the solid
        let f = rep.force(d, 1.0);
        assert!((f - d * 4.0).length() < 1e-15, "{f}");
    }
}
