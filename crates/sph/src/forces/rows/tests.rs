//! The vector lanes against the scalar loop, every term on.
#![cfg(target_arch = "x86_64")]

use crate::forces::avx2::Avx2;
use crate::forces::avx512::Avx512;
use crate::forces::fixtures::*;
use crate::forces::scalar::Scalar;
use crate::forces::schedule::{row_chunks, vector_unit};
use crate::forces::sums::Acc;
use crate::forces::*;
use crate::kernel::{Kernel, Lucy};
use crate::pairs::SphPairs;
use crate::params::{SphInput, SphParams};
use crate::terms::repulsion::SolidRepulsion;
use floc_core::simd::Unit;
use floc_core::DVec3;

/// The chunked vector path of a large cell (AVX-512 or AVX2, whichever this CPU runs;
/// solid rows by chunk, two chunks at a time on two threads) against the scalar loop over
/// every row: rotating solids with the repulsion, every 13th fluid particle a solid. The same
/// sums to round-off, and the solids' torques too.
#[test]
fn chunked_lanes_with_solids_equal_the_scalar_loop_to_round_off() {
    let (b, kind, x, v, rho) = lattice_with_solids();
    let pairs = lattice_pairs(&b, &kind, &x);
    assert!(row_chunks(&pairs).1, "the lattice must be chunked");
    let n = x.len();
    let m = vec![1000.0; n];
    let (radius, omega) = solid_spins(&kind, &v);
    let params = SphParams {
        repulsion: Some(SolidRepulsion {
            stiffness: 3.0,
            range: 1.1,
        }),
        ..test_params()
    };
    let mut input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
    input.solid_spin = Some((&radius, &omega));
    let k = Lucy::new(2.3);
    if vector_unit(&k) == Unit::Scalar {
        eprintln!("no AVX-512F or AVX2 on this CPU: the lanes are not used here, nothing to compare");
        return;
    }
    let (mut f, mut d, mut s) = (vec![DVec3::ZERO; n], vec![0.0; n], SphScratch::default());
    on_awake_pool(2, || {
        compute_rates(&k, &params, &input, &pairs, &mut s, &mut f, &mut d)
    });
    // SAFETY: the scalar loop runs on every CPU.
    let acc = unsafe { unit_sums::<_, Scalar>(&k, &params, &input, &pairs) };
    let largest = |g: &dyn Fn(&Acc) -> f64| acc.iter().map(g).fold(0.0, f64::max);
    let (fmax, dmax) = (largest(&|a| a.force.length()), largest(&|a| a.density_rate.abs()));
    let solid_scale = (0..n)
        .map(|i| radius[i] * acc[i].force.length())
        .fold(0.0, f64::max);
    assert!(fmax > 0.0 && dmax > 0.0 && solid_scale > 0.0);
    for i in 0..n {
        assert!(
            (f[i] - acc[i].force).length() <= 1e-12 * fmax,
            "force {i}: {} vs {}",
            f[i],
            acc[i].force
        );
        assert!(
            (d[i] - acc[i].density_rate).abs() <= 1e-12 * dmax,
            "density rate {i}"
        );
        assert!(
            (s.torque[i] - acc[i].torque).length() <= 1e-12 * solid_scale,
            "torque {i}: {} vs {}",
            s.torque[i],
            acc[i].torque
        );
    }
}

/// The AVX-512 and the AVX2 lanes (those this CPU has) against the scalar loop, for both
/// kernels, with density diffusion,
/// an uneven Morris normalisation, walls with a viscous velocity of their own and rotating
/// solids with the repulsion: each pair's share agrees to an ulp or two (the lanes fuse
/// some multiply-adds), so the sums agree to a few ulps of the largest term; a solid's
/// torque to a few ulps of R |f|, the size of the products its cross product cancels.
#[test]
fn vector_lanes_equal_the_scalar_loop_to_round_off() {
    let units = floc_core::simd::units_of_this_cpu();
    if units.is_empty() {
        eprintln!("neither AVX-512F nor AVX2 on this CPU: no vector loop is used here, nothing to compare");
        return;
    }
    // Every 13th fluid particle a rotating solid of radius 0.3 with the repulsion; the
    // walls with a viscous velocity of their own.
    let (b, kind, x, v, rho) = lattice_with_solids();
    let h = 2.3;
    let pairs = lattice_pairs(&b, &kind, &x);
    let n = x.len();
    let m: Vec<f64> = (0..n).map(|i| 1000.0 * (1.0 + 0.01 * (i % 7) as f64)).collect();
    let moment: Vec<f64> = (0..n).map(|i| 0.9 + 0.02 * (i % 5) as f64).collect();
    let (radius, omega) = solid_spins(&kind, &v);
    let wall_v: Vec<DVec3> = v.iter().map(|w| 0.5 * *w + DVec3::X).collect();
    let params = SphParams {
        repulsion: Some(SolidRepulsion {
            stiffness: 3.0,
            range: 1.1,
        }),
        rest_density: 1000.0,
        sound_speed: 10.0,
        viscosity: 1e-3,
        beta: 0.0,
        density_diffusion: 0.1,
    };
    let mut input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
    input.viscous_moment = Some(&moment);
    input.solid_spin = Some((&radius, &omega));
    input.viscous_velocity = &wall_v;
    fn sums_of<K: Kernel>(
        kernel: &K,
        params: &SphParams,
        input: &SphInput,
        pairs: &SphPairs,
        unit: Unit,
    ) -> Vec<Acc> {
        // SAFETY: the vector units were found on this CPU.
        unsafe {
            match unit {
                Unit::Avx512 => unit_sums::<K, Avx512>(kernel, params, input, pairs),
                Unit::Avx2 => unit_sums::<K, Avx2>(kernel, params, input, pairs),
                Unit::Scalar => unit_sums::<K, Scalar>(kernel, params, input, pairs),
            }
        }
    }
    let check = |scalar: Vec<Acc>, vector: Vec<Acc>| {
        let largest = |f: &dyn Fn(&Acc) -> f64| scalar.iter().map(f).fold(0.0, f64::max);
        let (fmax, dmax, mmax, tmax) = (
            largest(&|a| a.force.length()),
            largest(&|a| a.density_rate.abs()),
            largest(&|a| a.moment.abs()),
            largest(&|a| a.torque.length()),
        );
        assert!(fmax > 0.0 && dmax > 0.0 && mmax > 0.0 && tmax > 0.0);
        // The largest R |f| on a solid.
        let solid_scale = (0..scalar.len())
            .map(|i| radius[i] * scalar[i].force.length())
            .fold(0.0, f64::max);
        let mut differ = 0;
        for (i, (s, v)) in scalar.iter().zip(&vector).enumerate() {
            assert!(
                (s.force - v.force).length() <= 1e-12 * fmax,
                "force {i}: {} vs {}",
                s.force,
                v.force
            );
            assert!(
                (s.density_rate - v.density_rate).abs() <= 1e-12 * dmax,
                "density rate {i}"
            );
            assert!((s.moment - v.moment).abs() <= 1e-12 * mmax, "moment {i}");
            // A torque R r̂ × f of pair forces f much larger than it (their pressure part
            // is central): its round-off is that of R |f|, not of the torque.
            assert!(
                (s.torque - v.torque).length() <= 1e-12 * tmax.max(solid_scale),
                "torque {i}: {} vs {}",
                s.torque,
                v.torque
            );
            differ += (s.force != v.force) as usize;
        }
        // The row sums really came from the lanes (otherwise this test shows nothing).
        assert!(differ > 0);
    };
    let (lucy, wendland) = (Lucy::new(h), crate::kernel::WendlandC2::new(h));
    // Every term in the lanes: density diffusion and artificial viscosity each alone and
    // together, and neither.
    let variants =
        [(0.0, 0.1), (0.5, 0.0), (0.5, 0.1), (0.0, 0.0)].map(|(beta, density_diffusion)| SphParams {
            beta,
            density_diffusion,
            ..params
        });
    for unit in units {
        for params in &variants {
            check(
                sums_of(&lucy, params, &input, &pairs, Unit::Scalar),
                sums_of(&lucy, params, &input, &pairs, unit),
            );
            check(
                sums_of(&wendland, params, &input, &pairs, Unit::Scalar),
                sums_of(&wendland, params, &input, &pairs, unit),
            );
        }
    }
    // Each term is larger than the tolerance above: were one left out of the lanes, they
    // would differ from the scalar loop by more.
    let of = |params: &SphParams| sums_of(&lucy, params, &input, &pairs, Unit::Scalar);
    let (with, without) = (of(&variants[2]), [of(&variants[1]), of(&variants[0])]);
    let fmax = with.iter().map(|a| a.force.length()).fold(0.0, f64::max);
    let dmax = with.iter().map(|a| a.density_rate.abs()).fold(0.0, f64::max);
    let largest = |f: &dyn Fn(&Acc, &Acc) -> f64, other: &[Acc]| {
        with.iter().zip(other).map(|(a, b)| f(a, b)).fold(0.0, f64::max)
    };
    assert!(largest(&|a, b| (a.density_rate - b.density_rate).abs(), &without[0]) > 1e-6 * dmax);
    assert!(largest(&|a, b| (a.force - b.force).length(), &without[1]) > 1e-6 * fmax);
}
