//! Kernel checks (verification case 1) for Lucy and Wendland C2.

use floc_sph::{Kernel, Lucy, WendlandC2};
use proptest::prelude::*;

/// ∫ W dV = ∫_0^h 4π r² W(r) dr by composite Simpson with n intervals.
fn integral<K: Kernel>(k: &K, n: usize) -> f64 {
    let h = k.support() / n as f64;
    (0..=n)
        .map(|i| {
            let r = i as f64 * h;
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * 4.0 * std::f64::consts::PI * r * r * k.value(r)
        })
        .sum::<f64>()
        * h
        / 3.0
}

fn check<K: Kernel>(k: K) {
    let h = k.support();
    // Simpson is exact for the polynomial pieces up to degree 3; these are degree 6–7, so 2000
    // intervals leave an error far below 1e-6.
    assert!(
        (integral(&k, 2000) - 1.0).abs() < 1e-6,
        "∫W dV = {}",
        integral(&k, 2000)
    );
    for q in [0.02, 0.1, 0.3, 0.5, 0.77, 0.95] {
        let r = q * h;
        let e = 1e-6 * h;
        let fd = (k.value(r + e) - k.value(r - e)) / (2.0 * e);
        let scale = k.value(0.0) / h;
        assert!(
            (fd - k.derivative(r)).abs() < 1e-5 * scale,
            "q = {q}: fd {fd} vs {}",
            k.derivative(r)
        );
        assert!(k.derivative(r) <= 0.0);
    }
    for q in [1.0, 1.0 + 1e-12, 1.5, 10.0] {
        assert_eq!(k.value(q * h), 0.0);
        assert_eq!(k.derivative(q * h), 0.0);
    }
    // Both vanish continuously at the support.
    assert!(k.value(0.999999 * h) < 1e-12 * k.value(0.0));
}

#[test]
fn lucy_is_normalised_consistent_and_compact() {
    check(Lucy::new(2.6e-5));
    check(Lucy::new(1.0));
}

#[test]
fn wendland_is_normalised_consistent_and_compact() {
    check(WendlandC2::new(2.6e-5));
    check(WendlandC2::new(1.0));
}

proptest! {
    /// ∇W is antisymmetric in i, j, so every pair force is equal and opposite: on any random
    /// periodic configuration the SPH forces sum to zero (momentum conservation) and the
    /// density rates are unchanged by a uniform velocity shift (Galilean invariance).
    #[test]
    fn pair_sums_conserve_momentum_and_are_galilean(
        pts in prop::collection::vec((prop::array::uniform3(0.0f64..1.0), prop::array::uniform3(-1.0f64..1.0), 950.0f64..1050.0), 2..120),
        shift in prop::array::uniform3(-5.0f64..5.0),
        wendland in any::<bool>(),
    ) {
        use floc_core::{DVec3, ParticleKind, SimBox};
        use floc_sph::*;
        let b = SimBox::new(DVec3::ZERO, DVec3::splat(1.0), [true; 3]);
        let x: Vec<DVec3> = pts.iter().map(|p| DVec3::from_array(p.0)).collect();
        let v: Vec<DVec3> = pts.iter().map(|p| DVec3::from_array(p.1)).collect();
        let rho: Vec<f64> = pts.iter().map(|p| p.2).collect();
        let kind = vec![ParticleKind::Fluid; x.len()];
        let m = vec![1e-3; x.len()];
        let h = 0.3;
        let mut pairs = floc_neighbour::PairList::new(0.05);
        pairs.build(&b, &x, h, |_, _| h).unwrap();
        let pairs = SphPairs::from_list(&pairs, &kind, &b);
        let params = SphParams { rest_density: 1000.0, sound_speed: 10.0, viscosity: 1e-3, beta: 0.5, density_diffusion: 0.1, repulsion: None };
        let run = |v: &[DVec3]| {
            let input = SphInput { sim_box: &b, kind: &kind, position: &x, velocity: v, viscous_velocity: v, viscous_moment: None, solid_spin: None, mass: &m, density: &rho };
            let mut f = vec![DVec3::ZERO; x.len()];
            let mut d = vec![0.0; x.len()];
            let mut s = SphScratch::default();
            if wendland {
                compute_rates(&WendlandC2::new(h), &params, &input, &pairs, &mut s, &mut f, &mut d);
            } else {
                compute_rates(&Lucy::new(h), &params, &input, &pairs, &mut s, &mut f, &mut d);
            }
            (f, d)
        };
        let (f, d) = run(&v);
        let total: DVec3 = f.iter().copied().sum();
        let scale: f64 = f.iter().map(|f| f.length()).sum::<f64>() + 1e-300;
        prop_assert!(total.length() <= 1e-12 * scale, "net force {total:?}");
        let shifted: Vec<DVec3> = v.iter().map(|&vi| vi + DVec3::from_array(shift)).collect();
        let (f2, d2) = run(&shifted);
        for i in 0..x.len() {
            let sd = d.iter().map(|x| x.abs()).fold(0.0, f64::max) + 1e-300;
            prop_assert!((d[i] - d2[i]).abs() <= 1e-9 * sd);
            // Artificial viscosity and Morris depend on v_ij only: forces are Galilean invariant too.
            prop_assert!((f[i] - f2[i]).length() <= 1e-9 * (scale / x.len() as f64 + f[i].length()));
        }
    }
}
