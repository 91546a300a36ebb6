//! The scalar loop: the unit of width one, one neighbour a block in plain `f64`, on any CPU
//! and with any kernel. It takes the fluid–solid pairs in the fluid rows (no
//! [`Isa::SOLID_ROWS`]), and keeps the roundings the scalar loop has always had: ε (h²), the
//! kernel through its trait, two roundings where the lanes fuse.

use floc_core::{DVec3, SimBox};

use super::per_particle::Hot;
use super::rows::unit_rows;
use super::sums::Sums;
use super::unit::{Isa, NearLanes, Positions};
use crate::kernel::Kernel;
use crate::terms::EPSILON;

/// The unit of width one.
pub(super) struct Scalar;

// SAFETY: plain `f64` runs on every CPU; every index it reads or writes unchecked was
// checked against the particle count by `find_near` (see `Isa`).
unsafe impl Isa for Scalar {
    type V = f64;
    const LANES: usize = 1;
    const SOLID_ROWS: bool = false;

    fn eps_h2(h: f64) -> f64 {
        EPSILON * (h * h)
    }

    #[inline(always)]
    fn derivative_over_r<K: Kernel>(kernel: &K, _form: (f64, f64, u32), _h: f64, r: f64) -> f64 {
        kernel.derivative_over_r(r)
    }

    /// Half the listed pairs are beyond the support, at random: the cut is made without a
    /// branch (each pair is written, the count advances only for those inside), so that the
    /// pair loops after it run without an unpredictable one.
    #[inline(always)]
    unsafe fn find_near<P: Positions + ?Sized>(
        near: &mut NearLanes,
        b: &SimBox,
        h2: f64,
        x: &P,
        i: usize,
        js: &[u32],
    ) -> usize {
        if near.j.len() < js.len() {
            for v in [&mut near.dx, &mut near.dy, &mut near.dz, &mut near.r2] {
                v.resize(js.len(), 0.0);
            }
            near.j.resize(js.len(), 0);
        }
        let fold = b.wrapped_fold();
        let xi = x.at(i);
        let (jj, dx, dy, dz, rr) = (
            &mut near.j[..js.len()],
            &mut near.dx[..js.len()],
            &mut near.dy[..js.len()],
            &mut near.dz[..js.len()],
            &mut near.r2[..js.len()],
        );
        let mut k = 0;
        for &j in js {
            let d = fold.apply(xi - x.at(j as usize));
            let r2 = d.length_squared();
            (jj[k], dx[k], dy[k], dz[k], rr[k]) = (j, d.x, d.y, d.z, r2);
            k += (r2 < h2) as usize;
        }
        // Every index was read from `x`, so lies below its count.
        (near.count, near.padded, near.below) = (k, k, x.count());
        k
    }

    #[inline(always)]
    unsafe fn load(v: &[f64], b: usize) -> f64 {
        // SAFETY: the caller's contract.
        unsafe { *v.get_unchecked(b) }
    }

    type Block = u32;

    #[inline(always)]
    unsafe fn block(near: &NearLanes, b: usize) -> u32 {
        // SAFETY: the caller's contract.
        unsafe { *near.j.get_unchecked(b) }
    }

    #[inline(always)]
    unsafe fn gather(v: &[f64], &j: &u32) -> f64 {
        // SAFETY: the caller's contract.
        unsafe { *v.get_unchecked(j as usize) }
    }

    #[inline(always)]
    unsafe fn gather_vec3(v: &[DVec3], &j: &u32) -> [f64; 3] {
        // SAFETY: the caller's contract.
        unsafe { v.get_unchecked(j as usize).to_array() }
    }

    #[inline(always)]
    unsafe fn neighbour_lines(hot: &[Hot], &j: &u32) -> [f64; 8] {
        // SAFETY: the caller's contract.
        let h = unsafe { hot.get_unchecked(j as usize) };
        let v = h.velocity;
        [
            v.x,
            v.y,
            v.z,
            h.mass,
            h.p_over_rho2,
            h.volume,
            h.density,
            h.viscous_moment,
        ]
    }

    #[inline(always)]
    unsafe fn add_shares(sums: &Sums, &j: &u32, [fx, fy, fz, rate, moment]: [f64; 5]) {
        sums.add(j as usize, DVec3::new(fx, fy, fz), rate, moment);
    }

    #[inline(always)]
    unsafe fn add_spin_shares(sums: &Sums, &j: &u32, torque: [f64; 3], stiffness: f64) {
        sums.add_spin(j as usize, DVec3::from_array(torque), stiffness);
    }

    #[inline(always)]
    fn real_lanes(_near: &NearLanes, _b: usize) -> bool {
        true
    }
}

unit_rows!(Scalar, #[inline(always)]);
