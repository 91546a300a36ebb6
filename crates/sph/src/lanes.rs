//! The lane type the pair terms are written over once ([`crate::terms`]): a plain `f64` (the
//! scalar loop), four doubles in an AVX2 register or eight in an AVX-512 one
//! (`forces/avx2.rs`, `forces/avx512.rs`). Every method is `#[inline(always)]`, so that a term
//! called from a function compiled for AVX2 or AVX-512 becomes that unit's instructions, with
//! no call in the lane loop.
//!
//! The roundings are the same in every width: `fma` is one fused rounding in the vector
//! lanes (the FMA units), and `a·b + c`, two roundings, in `f64`, which has no fused
//! multiply-add on every target without a library call; so a vector path and the scalar
//! path agree to an ulp of each product, and the vector paths with each other bit for bit.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A vector of doubles, lane by lane, and its lane masks.
pub(crate) trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// Which lanes hold (a comparison's result).
    type Mask: Copy;
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// `self · b + c` (fused in the vector lanes).
    fn fma(self, b: Self, c: Self) -> Self;
    /// `c − self · b` (fused in the vector lanes).
    fn fnma(self, b: Self, c: Self) -> Self;
    /// √self.
    fn sqrt(self) -> Self;
    /// |self|.
    fn abs(self) -> Self;
    /// self < b, lane by lane.
    fn lt(self, b: Self) -> Self::Mask;
    /// self > b, lane by lane.
    fn gt(self, b: Self) -> Self::Mask;
    /// Both masks.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// self where `m`, +0 elsewhere.
    fn keep(self, m: Self::Mask) -> Self;
    /// The sum of the lanes.
    fn sum(self) -> f64;
}

/// 0 in every lane.
#[inline(always)]
pub(crate) fn zero<L: Lane>() -> L {
    L::splat(0.0)
}

/// a · b over three axes, a_x b_x + (a_y b_y + a_z b_z), fused where the lanes fuse.
#[inline(always)]
pub(crate) fn dot<L: Lane>(a: &[L; 3], b: &[L; 3]) -> L {
    a[0].fma(b[0], a[1].fma(b[1], a[2] * b[2]))
}

/// a × b.
#[inline(always)]
pub(crate) fn cross<L: Lane>(a: &[L; 3], b: &[L; 3]) -> [L; 3] {
    [
        a[1] * b[2] - b[1] * a[2],
        a[2] * b[0] - b[2] * a[0],
        a[0] * b[1] - b[0] * a[1],
    ]
}

impl Lane for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn fma(self, b: f64, c: f64) -> f64 {
        self * b + c
    }
    #[inline(always)]
    fn fnma(self, b: f64, c: f64) -> f64 {
        c - self * b
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn lt(self, b: f64) -> bool {
        self < b
    }
    #[inline(always)]
    fn gt(self, b: f64) -> bool {
        self > b
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn keep(self, m: bool) -> f64 {
        if m {
            self
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn sum(self) -> f64 {
        self
    }
}

/// The arithmetic `std::ops` of a vector lane type `$t`, by its intrinsics (`Neg`, a flip of
/// the sign bit, is the unit's own). Each operation is `#[inline(always)]` into functions
/// compiled for the unit (see the lane type's safety note).
#[cfg(target_arch = "x86_64")]
macro_rules! lane_ops {
    ($t:ident, $add:ident, $sub:ident, $mul:ident, $div:ident) => {
        impl std::ops::Add for $t {
            type Output = $t;
            #[inline(always)]
            fn add(self, b: $t) -> $t {
                // SAFETY: a value of this type exists only on a CPU with its unit (see there).
                $t(unsafe { $add(self.0, b.0) })
            }
        }
        impl std::ops::Sub for $t {
            type Output = $t;
            #[inline(always)]
            fn sub(self, b: $t) -> $t {
                // SAFETY: as for Add.
                $t(unsafe { $sub(self.0, b.0) })
            }
        }
        impl std::ops::Mul for $t {
            type Output = $t;
            #[inline(always)]
            fn mul(self, b: $t) -> $t {
                // SAFETY: as for Add.
                $t(unsafe { $mul(self.0, b.0) })
            }
        }
        impl std::ops::Div for $t {
            type Output = $t;
            #[inline(always)]
            fn div(self, b: $t) -> $t {
                // SAFETY: as for Add.
                $t(unsafe { $div(self.0, b.0) })
            }
        }
    };
}
#[cfg(target_arch = "x86_64")]
pub(crate) use lane_ops;
