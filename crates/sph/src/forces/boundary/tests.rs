//! The boundary extrapolations: side by side against each alone, and in lanes against the
//! scalar fold.

use crate::forces::boundary::extrapolate_boundary_lanes;
use crate::forces::fixtures::*;
use crate::forces::*;
use crate::kernel::{Kernel, Lucy};
use crate::pairs::SphPairs;
use crate::params::SphInput;
use floc_core::simd::Unit;
use floc_core::{DVec3, ParticleKind};

#[test]
fn both_extrapolations_side_by_side_equal_each_alone() {
    // 1 920 particles (from SPLIT_MIN), every 7th fluid particle a solid, wall densities
    // extrapolated too: the density rows then cost more than the walls' velocity, and
    // the side-by-side run splits them.
    let (b, mut kind, x, v, rho) = lattice_of_depth(8);
    for (i, k) in kind.iter_mut().enumerate() {
        if *k == ParticleKind::Fluid && i % 7 == 0 {
            *k = ParticleKind::Solid;
        }
    }
    let pairs = lattice_pairs(&b, &kind, &x);
    let m = vec![1000.0; x.len()];
    let input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
    let k = Lucy::new(2.3);
    let (mut rho_alone, mut v_alone) = (rho.clone(), Vec::new());
    extrapolate_boundary_density(&k, &input, &pairs, 1000.0, true, &mut rho_alone);
    extrapolate_wall_velocity(&k, &input, &pairs, &mut v_alone);
    assert!(
        rho_alone != rho && v_alone != v,
        "the extrapolations changed nothing"
    );
    for threads in [1, 2] {
        let (mut rho_both, mut v_both) = (rho.clone(), Vec::new());
        on_awake_pool(threads, || {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            assert_eq!(crate::pool_awake(), threads > 1 && threads <= cores);
            extrapolate_boundary(
                &k,
                &input,
                &pairs,
                Some((1000.0, true, &mut rho_both[..])),
                Some(&mut v_both),
            )
        });
        assert!(rho_both == rho_alone && v_both == v_alone, "{threads} threads");
    }
}

/// The boundary extrapolations in AVX-512 lanes against the scalar fold, for both
/// kernels, with uneven masses and densities and solids among the fluid: the sums of
/// ~30 terms in another order agree to a few ulps.
#[cfg(target_arch = "x86_64")]
#[test]
fn extrapolations_in_lanes_equal_the_scalar_fold_to_round_off() {
    let units = floc_core::simd::units_of_this_cpu();
    if units.is_empty() {
        eprintln!("neither AVX-512F nor AVX2 on this CPU: the lanes are not used here, nothing to compare");
        return;
    }
    let (b, mut kind, x, v, rho) = lattice();
    for (i, k) in kind.iter_mut().enumerate() {
        if *k == ParticleKind::Fluid && i % 9 == 0 {
            *k = ParticleKind::Solid;
        }
    }
    let pairs = lattice_pairs(&b, &kind, &x);
    let m: Vec<f64> = (0..x.len())
        .map(|i| 1000.0 * (1.0 + 0.01 * (i % 7) as f64))
        .collect();
    let input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
    fn both<K: Kernel>(k: &K, input: &SphInput, pairs: &SphPairs, unit: Unit) -> (Vec<f64>, Vec<DVec3>) {
        let (mut rho, mut vv) = (input.density.to_vec(), Vec::new());
        extrapolate_boundary_lanes(
            k,
            input,
            pairs,
            Some((1000.0, true, &mut rho[..])),
            Some(&mut vv),
            Boundary::All,
            unit,
        );
        (rho, vv)
    }
    let check = |(rho_s, v_s): (Vec<f64>, Vec<DVec3>), (rho_v, v_v): (Vec<f64>, Vec<DVec3>)| {
        let vmax = v_s.iter().map(|w| w.length()).fold(0.0, f64::max);
        let mut differ = 0;
        for i in 0..rho_s.len() {
            assert!(
                (rho_s[i] - rho_v[i]).abs() <= 1e-12 * rho_s[i],
                "density {i}: {} vs {}",
                rho_s[i],
                rho_v[i]
            );
            assert!(
                (v_s[i] - v_v[i]).length() <= 1e-12 * vmax,
                "wall velocity {i}: {} vs {}",
                v_s[i],
                v_v[i]
            );
            differ += (rho_s[i] != rho_v[i]) as usize + (v_s[i] != v_v[i]) as usize;
        }
        // The lanes really ran (otherwise this test shows nothing).
        assert!(differ > 0);
    };
    let (lucy, wendland) = (Lucy::new(2.3), crate::kernel::WendlandC2::new(2.3));
    for unit in units {
        check(
            both(&lucy, &input, &pairs, Unit::Scalar),
            both(&lucy, &input, &pairs, unit),
        );
        check(
            both(&wendland, &input, &pairs, Unit::Scalar),
            both(&wendland, &input, &pairs, unit),
        );
    }
}
