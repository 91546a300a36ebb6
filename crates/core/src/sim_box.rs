//! The simulation box: an axis-aligned cuboid, periodic along any subset of x, y, z.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Axis-aligned box `[lo, hi)` with per-axis periodicity.
///
/// Along a periodic axis positions are wrapped into `[lo, hi)` and pair vectors take the
/// minimum image. Along a bounded axis nothing is wrapped; particles may sit outside
/// `[lo, hi]` only if the physics lets them (walls keep them in; the stepper guards it).
///
/// ```
/// use floc_core::SimBox;
/// use glam::DVec3;
/// let b = SimBox::new(DVec3::ZERO, DVec3::new(1.0, 1.0, 1.0), [true, false, true]);
/// assert_eq!(b.wrap(DVec3::new(1.25, 0.5, -0.25)), DVec3::new(0.25, 0.5, 0.75));
/// let d = b.min_image(DVec3::new(0.9, 0.9, 0.0));
/// assert!((d.x + 0.1).abs() < 1e-12 && d.y == 0.9);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimBox {
    /// Lower corner, m.
    pub lo: DVec3,
    /// Upper corner, m.
    pub hi: DVec3,
    /// Periodicity along x, y, z.
    pub periodic: [bool; 3],
}

impl SimBox {
    /// A box from its corners and periodicity. `hi` must exceed `lo` on every axis
    /// (validated scenes guarantee it).
    pub fn new(lo: DVec3, hi: DVec3, periodic: [bool; 3]) -> Self {
        Self { lo, hi, periodic }
    }

    /// Edge lengths, m.
    pub fn lengths(&self) -> DVec3 {
        self.hi - self.lo
    }

    /// Volume, m³.
    pub fn volume(&self) -> f64 {
        let l = self.lengths();
        l.x * l.y * l.z
    }

    /// Wraps a position into `[lo, hi)` along the periodic axes; other axes are untouched.
    /// A position exactly on the upper face maps to the lower face. Always inlined: called
    /// out of line, its result comes back through memory and the caller's wide reload of it
    /// stalls (in the DEM sub-steps, which wrap every primary every sub-step).
    #[inline(always)]
    pub fn wrap(&self, p: DVec3) -> DVec3 {
        let mut out = p.to_array();
        let (lo, hi) = (self.lo.to_array(), self.hi.to_array());
        for a in 0..3 {
            if self.periodic[a] {
                out[a] = wrap_coordinate(out[a], lo[a], hi[a]);
            }
        }
        DVec3::from_array(out)
    }

    /// Minimum-image form of a separation vector `d = x_j − x_i` along the periodic axes.
    /// Exact as long as every cutoff is at most half the periodic length.
    ///
    /// Written with comparisons rather than `round`, which is a library call on baseline
    /// x86-64: separations of wrapped positions are below one box length, so one shift is
    /// enough; anything longer falls back to rounding. Always inlined, as
    /// [`wrap`](Self::wrap).
    #[inline(always)]
    pub fn min_image(&self, d: DVec3) -> DVec3 {
        let l = self.hi - self.lo;
        DVec3::new(
            if self.periodic[0] { fold(d.x, l.x) } else { d.x },
            if self.periodic[1] { fold(d.y, l.y) } else { d.y },
            if self.periodic[2] { fold(d.z, l.z) } else { d.z },
        )
    }

    /// [`min_image`](Self::min_image) of the separation of two wrapped positions (each in
    /// `[lo, hi)` along the periodic axes, so |d| < L), without a branch on the data: pair
    /// loops over small periodic boxes meet both signs of fold at random, and a mispredicted
    /// branch per pair costs more than the arithmetic. Loops should take
    /// [`wrapped_fold`](Self::wrapped_fold) once and apply it per pair.
    #[inline(always)]
    pub fn min_image_wrapped(&self, d: DVec3) -> DVec3 {
        debug_assert!(
            (0..3).all(|a| !self.periodic[a] || d[a].abs() < (self.hi - self.lo)[a]),
            "min_image_wrapped of {d:?}: positions not wrapped"
        );
        self.wrapped_fold().apply(d)
    }

    /// The fold of [`min_image_wrapped`](Self::min_image_wrapped) as plain numbers, for a pair
    /// loop to hold in registers (a loop that also writes through a pointer would otherwise
    /// reload the box every pair).
    #[inline(always)]
    pub fn wrapped_fold(&self) -> WrappedFold {
        WrappedFold {
            length: self.hi - self.lo,
            periodic: self.periodic,
        }
    }

    /// Minimum-image vector from particle position `xi` to `xj`.
    #[inline]
    pub fn separation(&self, xi: DVec3, xj: DVec3) -> DVec3 {
        self.min_image(xj - xi)
    }
}

/// Minimum image of one coordinate difference over a periodic length `l`.
#[inline]
fn fold(x: f64, l: f64) -> f64 {
    let half = 0.5 * l;
    if x > half {
        let y = x - l;
        if y > half {
            x - l * (x / l).round()
        } else {
            y
        }
    } else if x < -half {
        let y = x + l;
        if y < -half {
            x - l * (x / l).round()
        } else {
            y
        }
    } else {
        x
    }
}

/// Wraps `x` into `[lo, hi)` for one periodic axis, robust to round-off at the faces.
#[inline]
pub fn wrap_coordinate(x: f64, lo: f64, hi: f64) -> f64 {
    let l = hi - lo;
    // Positions move far less than a box length per step: one shift, else floor.
    let mut y = if x >= lo && x < hi {
        return x;
    } else if x >= hi && x - l < hi {
        x - l
    } else if x < lo && x + l >= lo {
        x + l
    } else {
        x - l * ((x - lo) / l).floor()
    };
    // Round-off can land exactly on `hi` (e.g. x = lo − 1e-30); keep the half-open interval.
    if y >= hi {
        y -= l;
    }
    if y < lo {
        y = lo;
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn wrap_lands_in_half_open_box(x in -1e3f64..1e3, lo in -10.0f64..10.0, l in 1e-6f64..10.0) {
            let y = wrap_coordinate(x, lo, lo + l);
            prop_assert!(y >= lo && y < lo + l, "{x} wrapped to {y} outside [{lo}, {})", lo + l);
        }

        #[test]
        fn min_image_is_no_longer_than_any_image(dx in -5.0f64..5.0, dy in -5.0f64..5.0, l in 0.5f64..3.0) {
            let b = SimBox::new(DVec3::ZERO, DVec3::splat(l), [true, true, false]);
            let d = b.min_image(DVec3::new(dx, dy, 0.3));
            prop_assert!(d.x.abs() <= l / 2.0 + 1e-12 && d.y.abs() <= l / 2.0 + 1e-12);
            prop_assert_eq!(d.z, 0.3);
        }
    }

    proptest! {
        #[test]
        fn branch_free_fold_equals_min_image_for_wrapped_positions(a in prop::array::uniform3(0.0f64..1.0), b in prop::array::uniform3(0.0f64..1.0)) {
            let sb = SimBox::new(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0), [true, false, true]);
            let (xa, xb) = (sb.wrap(DVec3::from_array(a) * sb.lengths()), sb.wrap(DVec3::from_array(b) * sb.lengths()));
            prop_assert_eq!(sb.min_image_wrapped(xa - xb), sb.min_image(xa - xb));
        }
    }

    #[test]
    fn face_positions_wrap_to_lower_face() {
        let b = SimBox::new(DVec3::ZERO, DVec3::splat(2.0), [true; 3]);
        assert_eq!(b.wrap(DVec3::splat(2.0)), DVec3::ZERO);
        assert_eq!(b.wrap(DVec3::splat(-1e-300)).x, 0.0);
    }
}

/// The minimum image of separations of wrapped positions (see [`SimBox::wrapped_fold`]):
/// each periodic component shifted by one period L when beyond ±L/2, the others unchanged.
#[derive(Clone, Copy, Debug)]
pub struct WrappedFold {
    /// The box lengths, m.
    length: DVec3,
    periodic: [bool; 3],
}

impl WrappedFold {
    /// The folded separation, m.
    #[inline(always)]
    pub fn apply(&self, d: DVec3) -> DVec3 {
        #[inline(always)]
        fn fold_once(x: f64, l: f64) -> f64 {
            let half = 0.5 * l;
            x - l * f64::from((x > half) as i32 - (x < -half) as i32)
        }
        let (l, p) = (self.length, self.periodic);
        DVec3::new(
            if p[0] { fold_once(d.x, l.x) } else { d.x },
            if p[1] { fold_once(d.y, l.y) } else { d.y },
            if p[2] { fold_once(d.z, l.z) } else { d.z },
        )
    }
}
