//! Aggregate measures on constructed configurations, and their invariances.

use floc_analysis::*;
use floc_core::{DVec3, SimBox};
use proptest::prelude::*;

const D: f64 = 6e-6;

fn big_box(periodic: bool) -> SimBox {
    SimBox::new(DVec3::ZERO, DVec3::splat(2e-4), [periodic; 3])
}

fn chain(start: DVec3, dir: DVec3, k: usize) -> (Vec<DVec3>, Vec<(usize, usize)>) {
    let x = (0..k).map(|i| start + dir.normalize() * D * i as f64).collect();
    let c = (1..k).map(|i| (i - 1, i)).collect();
    (x, c)
}

fn run(b: &SimBox, x: &[DVec3], contacts: &[(usize, usize)]) -> Vec<Aggregate> {
    find_aggregates(b, x, &vec![D / 2.0; x.len()], &vec![1.0; x.len()], contacts)
}

#[test]
fn lone_primary_and_dimer() {
    let b = big_box(true);
    let lone = run(&b, &[DVec3::splat(1e-4)], &[]);
    assert_eq!(lone[0].shape, Shape::LonePrimary);
    assert_eq!(summarize(&lone, D).rg_star, 0.0);
    let (x, c) = chain(DVec3::splat(1e-4), DVec3::X, 2);
    let dimer = run(&b, &x, &c);
    assert!((summarize(&dimer, D).rg_star - 1.0).abs() < 1e-12);
}

#[test]
fn straight_chain_has_the_analytic_rg_and_is_a_thread() {
    let b = big_box(true);
    for k in [3usize, 5, 10, 20] {
        let (x, c) = chain(DVec3::splat(3e-5), DVec3::new(1.0, 2.0, 0.5), k);
        let a = run(&b, &x, &c);
        assert_eq!(a.len(), 1);
        // Points spaced d on a line: R_g² = d² (k² − 1)/12.
        let want = D * (((k * k - 1) as f64) / 12.0).sqrt();
        assert!((a[0].radius_of_gyration - want).abs() < 1e-12 * want, "k = {k}");
        assert!((a[0].invariants.anisotropy - 1.0).abs() < 1e-9);
        assert_eq!(a[0].shape, Shape::Thread, "k = {k}");
    }
}

/// The 12 vertices of an icosahedron at distance `r` from the origin.
fn icosahedron(r: f64) -> Vec<DVec3> {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v = Vec::new();
    for s1 in [-1.0, 1.0] {
        for s2 in [-1.0, 1.0] {
            v.push(DVec3::new(0.0, s1, s2 * phi));
            v.push(DVec3::new(s1, s2 * phi, 0.0));
            v.push(DVec3::new(s2 * phi, 0.0, s1));
        }
    }
    v.into_iter().map(|p| p.normalize() * r).collect()
}

#[test]
fn icosahedral_13_cluster_is_compact() {
    let b = big_box(true);
    let centre = DVec3::splat(1e-4);
    let mut x = vec![centre];
    x.extend(icosahedron(D).into_iter().map(|p| centre + p));
    let contacts = contacts_by_distance(&b, &x, &[D / 2.0; 13], DEFAULT_CONTACT_TOLERANCE);
    // 12 centre–vertex contacts; vertices are 1.05 d apart, beyond the 2 % tolerance.
    assert_eq!(contacts.len(), 12);
    let a = run(&b, &x, &contacts);
    assert_eq!(a.len(), 1);
    assert_eq!(a[0].shape, Shape::CompactSpheroid);
    assert!(a[0].invariants.anisotropy < 1e-12);
    assert!((a[0].radius_of_gyration - D * (12.0f64 / 13.0).sqrt()).abs() < 1e-12 * D);
}

#[test]
fn chain_across_a_periodic_face_measures_like_one_in_the_middle() {
    let b = big_box(true);
    let (mid, c) = chain(DVec3::new(1e-4, 1e-4, 1e-4), DVec3::new(1.0, 0.3, 0.2), 8);
    let across: Vec<DVec3> = mid
        .iter()
        .map(|&p| b.wrap(p + DVec3::new(0.99e-4 - 0.0, 0.0, 0.0)))
        .collect();
    assert!(
        across.iter().any(|p| p.x < 5e-5) && across.iter().any(|p| p.x > 1.5e-4),
        "really spans the face"
    );
    let (a, m) = (run(&b, &across, &c), run(&b, &mid, &c));
    assert_eq!(a.len(), 1);
    assert!((a[0].radius_of_gyration - m[0].radius_of_gyration).abs() < 1e-12 * D);
    assert!(!a[0].wraps);
    // And the distance criterion finds the same contacts across the face.
    assert_eq!(contacts_by_distance(&b, &across, &[D / 2.0; 8], 0.02), c);
}

#[test]
fn an_aggregate_that_wraps_the_box_is_flagged() {
    // 10 primaries spaced d along x in a periodic box exactly 10 d long: a closed ring.
    let b = SimBox::new(DVec3::ZERO, DVec3::new(10.0 * D, 5.0 * D, 5.0 * D), [true; 3]);
    let x: Vec<DVec3> = (0..10)
        .map(|i| DVec3::new((i as f64 + 0.5) * D, 2.0 * D, 2.0 * D))
        .collect();
    let contacts = contacts_by_distance(&b, &x, &[D / 2.0; 10], 0.02);
    assert_eq!(contacts.len(), 10);
    let a = run(&b, &x, &contacts);
    assert_eq!(a.len(), 1);
    assert!(a[0].wraps);
    assert_eq!(summarize(&a, D).wrapping, 1);
}

#[test]
fn measures_do_not_depend_on_particle_or_contact_order() {
    let b = big_box(true);
    let (mut x, mut c) = chain(DVec3::splat(5e-5), DVec3::Y, 6);
    let (x2, c2) = chain(DVec3::splat(1.5e-4), DVec3::new(1.0, 1.0, 0.0), 3);
    let off = x.len();
    x.extend(x2);
    c.extend(c2.iter().map(|&(i, j)| (i + off, j + off)));
    x.push(DVec3::new(1e-5, 1.9e-4, 1e-5));
    let base = summarize(&run(&b, &x, &c), D);
    // Reverse particle order and contact order.
    let n = x.len();
    let xr: Vec<DVec3> = x.iter().rev().cloned().collect();
    let cr: Vec<(usize, usize)> = c.iter().rev().map(|&(i, j)| (n - 1 - j, n - 1 - i)).collect();
    let rev = summarize(&run(&b, &xr, &cr), D);
    assert_eq!(base.aggregates, rev.aggregates);
    assert_eq!(base.largest, rev.largest);
    assert!((base.rg_star - rev.rg_star).abs() < 1e-12);
    assert_eq!(base.shape, rev.shape);
}

/// A random tree aggregate: each new primary touches a random earlier one.
fn random_tree() -> impl Strategy<Value = (Vec<DVec3>, Vec<(usize, usize)>)> {
    prop::collection::vec(
        (any::<prop::sample::Index>(), prop::array::uniform3(-1.0f64..1.0)),
        1..30,
    )
    .prop_map(|steps| {
        let mut x = vec![DVec3::splat(1e-4)];
        let mut c = Vec::new();
        for (idx, dir) in steps {
            let dir = DVec3::from_array(dir);
            if dir.length() < 1e-3 {
                continue;
            }
            let parent = idx.index(x.len());
            x.push(x[parent] + dir.normalize() * D);
            c.push((parent, x.len() - 1));
        }
        (x, c)
    })
}

proptest! {
    #[test]
    fn translation_with_wrap_and_rotation_leave_measures_unchanged(
        (x, c) in random_tree(),
        shift in prop::array::uniform3(-3e-4f64..3e-4),
        axis in prop::array::uniform3(-1.0f64..1.0),
        angle in 0.0f64..6.3,
    ) {
        let b = big_box(true);
        let base = run(&b, &x, &c);
        let moved: Vec<DVec3> = x.iter().map(|&p| b.wrap(p + DVec3::from_array(shift))).collect();
        let axis = DVec3::from_array(axis);
        prop_assume!(axis.length() > 1e-3);
        let rot = glam::DQuat::from_axis_angle(axis.normalize(), angle);
        let centre = DVec3::splat(1e-4);
        let turned: Vec<DVec3> = moved.iter().zip(&x).map(|(_, &p)| b.wrap(centre + rot * (p - centre) + DVec3::from_array(shift))).collect();
        for other in [run(&b, &moved, &c), run(&b, &turned, &c)] {
            prop_assert_eq!(other.len(), base.len());
            for (a, o) in base.iter().zip(&other) {
                prop_assert_eq!(a.size(), o.size());
                let tol = 1e-9 * D * D;
                prop_assert!((a.radius_of_gyration - o.radius_of_gyration).abs() < 1e-9 * D);
                for k in 0..3 {
                    prop_assert!((a.invariants.eigenvalues[k] - o.invariants.eigenvalues[k]).abs() < tol);
                }
                prop_assert!((a.invariants.anisotropy - o.invariants.anisotropy).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn no_contacts_means_one_aggregate_per_primary(
        jitter in prop::collection::vec(prop::array::uniform3(-0.1f64..0.1), 1..200),
    ) {
        // Lattice spacing 1.5 d with ±0.15 d jitter per axis: centres stay 1.2 d apart, gaps
        // of 0.2 d, far beyond the 2 % tolerance.
        let b = SimBox::new(DVec3::ZERO, DVec3::splat(15.0 * 1.5 * D), [true; 3]);
        let x: Vec<DVec3> = jitter.iter().enumerate().map(|(i, j)| {
            let l = DVec3::new((i % 15) as f64, ((i / 15) % 15) as f64, (i / 225) as f64);
            b.wrap((l + 0.5 + DVec3::from_array(*j)) * 1.5 * D)
        }).collect();
        let contacts = contacts_by_distance(&b, &x, &vec![D / 2.0; x.len()], DEFAULT_CONTACT_TOLERANCE);
        prop_assert!(contacts.is_empty());
        let s = summarize(&run(&b, &x, &contacts), D);
        prop_assert_eq!(s.aggregates, x.len());
        prop_assert_eq!(s.rg_star, 0.0);
    }

    #[test]
    fn distance_contacts_equal_brute_force(pts in prop::collection::vec(prop::array::uniform3(0.0f64..1.0), 2..80), periodic in any::<bool>()) {
        let side = 6.0 * D;
        let b = SimBox::new(DVec3::ZERO, DVec3::splat(side), [periodic; 3]);
        let x: Vec<DVec3> = pts.iter().map(|p| DVec3::from_array(*p) * side).collect();
        let r = vec![D / 2.0; x.len()];
        let got = contacts_by_distance(&b, &x, &r, 0.02);
        let mut want = Vec::new();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                if b.separation(x[i], x[j]).length() <= D * 1.02 {
                    want.push((i, j));
                }
            }
        }
        prop_assert_eq!(got, want);
    }
}

/// Deterministic Gaussian-ish noise (sum of 12 uniforms) from a seed.
fn noise(seed: u64, n: usize, sigma: f64) -> Vec<f64> {
    let mut rng = floc_core::PortableRng::new(seed);
    (0..n)
        .map(|_| sigma * ((0..12).map(|_| rng.uniform()).sum::<f64>() - 6.0))
        .collect()
}

#[test]
fn steady_state_found_near_the_true_plateau_start_of_a_saturating_exponential() {
    // y = A (1 − e^{−t/τ}) + noise σ. The plateau starts where the transient A e^{−t/τ} has
    // fallen to the noise level σ: t* = τ ln(A/σ).
    for (seed, (a, tau, sigma)) in [
        (1u64, (10.0f64, 1.0f64, 0.1f64)),
        (2, (50.0, 0.5, 1.0)),
        (3, (5.0, 2.0, 0.02)),
    ] {
        let n = 1000;
        let t_end = 8.0 * tau * (a / sigma).ln() / 3.0;
        let times: Vec<f64> = (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect();
        let e = noise(seed, n, sigma);
        let y: Vec<f64> = times
            .iter()
            .zip(&e)
            .map(|(&t, &e)| a * (1.0 - (-t / tau).exp()) + e)
            .collect();
        let s = detect_steady(&times, &y, &SteadyOptions::default()).expect("steady");
        let t_star = tau * (a / sigma).ln();
        assert!(
            (s.start_time - t_star).abs() <= 0.1 * t_star,
            "seed {seed}: start {} vs {t_star}",
            s.start_time
        );
        // The window keeps the transient's tail, σ e^{−(t−t*)/τ}, which biases the mean by at
        // most σ τ / T_window; on top of that, the sampling error of the mean.
        let bias = sigma * tau / (s.end_time - s.start_time);
        assert!(
            (s.mean - a).abs() < 3.0 * sigma / (s.samples as f64).sqrt() + bias,
            "mean {}",
            s.mean
        );
        eprintln!("seed {seed}: start {:.4} vs t* {t_star:.4}", s.start_time);
        assert!((s.std - sigma).abs() < 0.15 * sigma, "std {}", s.std);
    }
}

#[test]
fn a_linear_ramp_is_never_steady() {
    for (seed, (slope, sigma)) in [
        (4u64, (1.0, 0.5)),
        (5, (0.1, 0.5)),
        (6, (0.02, 0.01)),
        (7, (5.0, 0.0)),
    ] {
        let n = 500;
        let times: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
        let e = noise(seed, n, sigma);
        let y: Vec<f64> = times.iter().zip(&e).map(|(&t, &e)| 1.0 + slope * t + e).collect();
        assert!(
            detect_steady(&times, &y, &SteadyOptions::default()).is_none(),
            "slope {slope} sigma {sigma}"
        );
    }
    // Too short to judge.
    assert!(detect_steady(&[0.0, 1.0, 2.0], &[1.0, 1.0, 1.0], &SteadyOptions::default()).is_none());
}

#[test]
fn a_settled_mean_with_a_migrating_spread_is_not_steady_until_the_spread_settles() {
    // ⟨n⟩ flat from the start; the wall-normal spread falls as s∞ + Δ e^{−t/τ} (primaries
    // migrating to the mid-plane), both with noise. Watching the spread, the state is not
    // steady while the fall across the window exceeds the noise σ (the drift test allows one σ),
    // and is steady from where the remaining fall Δ e^{−t/τ} is of the order of σ: from about
    // t* = τ ln(Δ/σ), once the series is long enough that MSER (which cuts at most half) and
    // the drift test accept that window.
    let (n, t_end) = (2800, 14.0);
    let (s_inf, delta, tau, sigma) = (0.15, 0.13, 1.0, 0.005);
    let times: Vec<f64> = (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect();
    let n_mean: Vec<f64> = noise(11, n, 0.05).iter().map(|e| 1.3 + e).collect();
    let spread: Vec<f64> = times
        .iter()
        .zip(noise(12, n, sigma))
        .map(|(&t, e)| s_inf + delta * (-t / tau).exp() + e)
        .collect();
    let opts = SteadyOptions::default();
    let t_star = tau * (delta / sigma).ln();
    let upto = |t: f64| times.iter().take_while(|&&ti| ti <= t).count();
    // During the migration: ⟨n⟩ alone is steady, with the spread watched it is not.
    let k = upto(0.6 * t_star);
    assert!(detect_steady(&times[..k], &n_mean[..k], &opts).is_some());
    assert!(detect_steady_watching(&times[..k], &n_mean[..k], &[&spread[..k]], &opts).is_none());
    // At 3.5 t*: steady, with ⟨n⟩ read over the window from where the spread settled. A least-
    // squares line over a window much longer than τ takes up at least half of an exponential
    // tail's fall, so a tail the drift test accepts (≤ σ) is at most 2σ where the window starts.
    let k = upto(3.5 * t_star);
    let s = detect_steady_watching(&times[..k], &n_mean[..k], &[&spread[..k]], &opts).expect("steady");
    let rest = delta * (-s.start_time / tau).exp();
    assert!(
        rest <= 2.0 * sigma,
        "start {} (t* {t_star}): {rest} left",
        s.start_time
    );
    assert!(
        s.start_time > 0.5 * t_star,
        "start {} vs t* {t_star}",
        s.start_time
    );
    assert!(
        (s.mean - 1.3).abs() < 3.0 * 0.05 / (s.samples as f64).sqrt(),
        "mean {}",
        s.mean
    );
    // A spread not yet recorded (NaN, as in a run resumed from before it was) cannot vouch for
    // the state; recorded from some point on, it is judged from there.
    let mut unknown = vec![f64::NAN; k];
    assert!(detect_steady_watching(&times[..k], &n_mean[..k], &[&unknown], &opts).is_none());
    let half = k / 2;
    unknown[half..].copy_from_slice(&spread[half..k]);
    let s = detect_steady_watching(&times[..k], &n_mean[..k], &[&unknown], &opts).expect("steady");
    assert!(s.start_time >= times[half]);
}

#[test]
fn a_lone_primary_has_r_g_zero_exactly_and_no_regime() {
    // 0.1 × 3 / 3 = 0.10000000000000002: a centre of mass off the primary by round-off gave
    // R_g = 2.4e-17 and a shape of noise.
    let b = SimBox::new(DVec3::ZERO, DVec3::ONE, [true; 3]);
    let aggs = floc_analysis::find_aggregates(&b, &[DVec3::splat(0.1)], &[0.01], &[3.0], &[]);
    assert_eq!(aggs[0].radius_of_gyration, 0.0);
    assert_eq!(aggs[0].centre, DVec3::splat(0.1));
    assert_eq!(aggs[0].invariants.eigenvalues, [0.0; 3]);
    let s = floc_analysis::summarize(&aggs, 0.02);
    assert_eq!((s.n_star, s.regime, s.rg_star), (1.0, None, 0.0));
}
