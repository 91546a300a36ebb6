//! The kernel in lanes, from its polynomial form ([`crate::Kernel`]'s
//! `derivative_over_r_polynomial` and `value_polynomial`; Lucy and Wendland C2 have one):
//!
//! ```text
//! dW/dr / r = c (1 − r/h)^k        W = w0 (1 + b r/h) (1 − r/h)^k      for r < h, else 0
//! ```
//!
//! in 1/m⁵ and 1/m³. The scalar loop evaluates the kernel through the trait, which any kernel
//! implements; the vector loops run kernels of this form only.

use crate::lanes::Lane;

/// dW/dr / r at `r` (m) for `form` = (c, 1/h, k): 0 at and beyond h = `support`.
#[inline(always)]
pub(crate) fn derivative_over_r<L: Lane>((coef, inv_h, power): (f64, f64, u32), support: f64, r: L) -> L {
    let s = r.fnma(L::splat(inv_h), L::splat(1.0));
    let mut f = L::splat(coef) * s * s;
    for _ in 2..power {
        f = f * s;
    }
    f.keep(r.lt(L::splat(support)))
}

/// W at `r` (m, below the support) for `form` = (w0, 1/h, b, k).
#[inline(always)]
pub(crate) fn value<L: Lane>((w0, inv_h, b, k): (f64, f64, f64, u32), r: L) -> L {
    let q = r * L::splat(inv_h);
    let s = L::splat(1.0) - q;
    let mut w = L::splat(w0) * L::splat(b).fma(q, L::splat(1.0));
    for _ in 0..k {
        w = w * s;
    }
    w
}
