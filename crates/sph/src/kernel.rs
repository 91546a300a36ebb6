//! SPH kernels with compact support h (model §3), 3-D normalisation, behind a
//! small trait. q = r/h.
//!
//! ```text
//! Lucy:         W = 105/(16π h³) (1 + 3q)(1 − q)³         dW/dr = −315/(4π h⁴) q (1 − q)²
//! Wendland C2:  W = 21/(2π h³) (1 − q)⁴ (1 + 4q)           dW/dr = −210/(π h⁴) q (1 − q)³
//! ```
//!
//! Both vanish with their gradient at q = 1 and are zero beyond. W in 1/m³, dW/dr in 1/m⁴.
//!
//! Each has a polynomial form, written once ([`Kernel::derivative_over_r_polynomial`],
//! [`Kernel::value_polynomial`]) and evaluated once, over a lane type (`crate::lanes::Lane`):
//!
//! ```text
//! dW/dr / r = c (1 − r/h)^k        W = w0 (1 + b r/h) (1 − r/h)^k      for r < h, else 0
//! ```
//!
//! in 1/m⁵ and 1/m³: the scalar sums run it on `f64` (through the trait), the vector pair
//! loops on four or eight distances at a time.

use std::f64::consts::PI;

use crate::lanes::Lane;

/// A radially symmetric smoothing kernel of compact support.
pub trait Kernel: Copy + Send + Sync {
    /// Support radius h, m.
    fn support(&self) -> f64;
    /// W(r), 1/m³.
    fn value(&self, r: f64) -> f64;
    /// dW/dr at r, 1/m⁴ (≤ 0).
    fn derivative(&self, r: f64) -> f64;
    /// (dW/dr)/r, 1/m⁵ (≤ 0), finite at r = 0: ∇_i W_ij = r_ij (dW/dr)/r without a division
    /// in the pair loops. Its polynomial form where the kernel has one, else dW/dr over r.
    #[inline]
    fn derivative_over_r(&self, r: f64) -> f64 {
        match self.derivative_over_r_polynomial() {
            Some(form) => derivative_over_r_of(form, self.support(), r),
            None if r > 0.0 => self.derivative(r) / r,
            None => self.derivative_over_r(f64::MIN_POSITIVE),
        }
    }

    /// dW/dr / r as c (1 − r/h)^k for r < h (0 beyond): Some((c, 1/h, k)); `None` for a
    /// kernel without that form. [`derivative_over_r`](Self::derivative_over_r) and the
    /// vector pair loops evaluate it (`derivative_over_r_of`).
    fn derivative_over_r_polynomial(&self) -> Option<(f64, f64, u32)> {
        None
    }

    /// W as w0 (1 + b q)(1 − q)^k for r < h: Some((w0 in 1/m³, 1/h, b, k)); `None` for a
    /// kernel without that form. The vector boundary sums evaluate it (`value_of`).
    fn value_polynomial(&self) -> Option<(f64, f64, f64, u32)> {
        None
    }
}

/// dW/dr / r at `r` (m) for `form` = (c, 1/h, k), see
/// [`Kernel::derivative_over_r_polynomial`]: 0 at and beyond h = `support`.
#[inline(always)]
pub(crate) fn derivative_over_r_of<L: Lane>((coef, inv_h, power): (f64, f64, u32), support: f64, r: L) -> L {
    let s = r.fnma(L::splat(inv_h), L::splat(1.0));
    let mut f = L::splat(coef) * s * s;
    for _ in 2..power {
        f = f * s;
    }
    f.keep(r.lt(L::splat(support)))
}

/// W at `r` (m, below the support) for `form` = (w0, 1/h, b, k), see
/// [`Kernel::value_polynomial`].
#[inline(always)]
pub(crate) fn value_of<L: Lane>((w0, inv_h, b, k): (f64, f64, f64, u32), r: L) -> L {
    let q = r * L::splat(inv_h);
    let s = L::splat(1.0) - q;
    let mut w = L::splat(w0) * L::splat(b).fma(q, L::splat(1.0));
    for _ in 0..k {
        w = w * s;
    }
    w
}

/// Lucy's quartic kernel (the reference).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lucy {
    h: f64,
    inv_h: f64,
    w0: f64,
    dw0: f64,
}

impl Lucy {
    /// Lucy kernel of support `h` (m).
    pub fn new(h: f64) -> Self {
        Self {
            h,
            inv_h: 1.0 / h,
            w0: 105.0 / (16.0 * PI * h.powi(3)),
            dw0: -315.0 / (4.0 * PI * h.powi(4)),
        }
    }

    /// W = w0 (1 + 3q)(1 − q)³ as [`Kernel::value_polynomial`] gives it.
    fn value_form(&self) -> (f64, f64, f64, u32) {
        (self.w0, self.inv_h, 3.0, 3)
    }
}

impl Kernel for Lucy {
    fn support(&self) -> f64 {
        self.h
    }
    fn derivative_over_r_polynomial(&self) -> Option<(f64, f64, u32)> {
        Some((self.dw0 * self.inv_h, self.inv_h, 2))
    }
    fn value_polynomial(&self) -> Option<(f64, f64, f64, u32)> {
        Some(self.value_form())
    }
    #[inline]
    fn value(&self, r: f64) -> f64 {
        if r >= self.h {
            0.0
        } else {
            value_of(self.value_form(), r)
        }
    }
    #[inline]
    fn derivative(&self, r: f64) -> f64 {
        if r >= self.h {
            0.0
        } else {
            let q = r * self.inv_h;
            let s = 1.0 - q;
            self.dw0 * q * s * s
        }
    }
}

/// Wendland's C2 kernel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WendlandC2 {
    h: f64,
    inv_h: f64,
    w0: f64,
    dw0: f64,
}

impl WendlandC2 {
    /// Wendland C2 kernel of support `h` (m).
    pub fn new(h: f64) -> Self {
        Self {
            h,
            inv_h: 1.0 / h,
            w0: 21.0 / (2.0 * PI * h.powi(3)),
            dw0: -210.0 / (PI * h.powi(4)),
        }
    }
}

impl Kernel for WendlandC2 {
    fn support(&self) -> f64 {
        self.h
    }
    fn derivative_over_r_polynomial(&self) -> Option<(f64, f64, u32)> {
        Some((self.dw0 * self.inv_h, self.inv_h, 3))
    }
    fn value_polynomial(&self) -> Option<(f64, f64, f64, u32)> {
        Some((self.w0, self.inv_h, 4.0, 4))
    }
    /// W in the order of products the scalar sums have always taken, w0 s⁴ (1 + 4q), so that
    /// they keep their results bit for bit; the lanes take w0 (1 + 4q) s⁴ (`value_of`),
    /// which differs in the last bit.
    #[inline]
    fn value(&self, r: f64) -> f64 {
        if r >= self.h {
            0.0
        } else {
            let q = r * self.inv_h;
            let s = 1.0 - q;
            self.w0 * s * s * s * s * (1.0 + 4.0 * q)
        }
    }
    #[inline]
    fn derivative(&self, r: f64) -> f64 {
        if r >= self.h {
            0.0
        } else {
            let q = r * self.inv_h;
            let s = 1.0 - q;
            self.dw0 * q * s * s * s
        }
    }
}
