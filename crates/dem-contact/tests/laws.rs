//! Invariants of the contact laws over wide parameter ranges (R 1e-7–1e-3 m, E 1e2–1e11 Pa,
//! γ 1e-9–1e-1 J/m², ν in (0, 0.5)).

use std::f64::consts::PI;

use floc_dem_contact::dmt::*;
use floc_dem_contact::jkr::*;
use floc_dem_contact::*;
use glam::{DQuat, DVec3};
use proptest::prelude::*;

fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..hi.ln()).prop_map(f64::exp)
}

/// (R_eff, E_eff, γ) from sphere radius, modulus and Poisson ratio of two identical spheres.
fn params() -> impl Strategy<Value = (f64, f64, f64)> {
    (
        log_uniform(1e-7, 1e-3),
        log_uniform(1e2, 1e11),
        log_uniform(1e-9, 1e-1),
        0.01f64..0.49,
    )
        .prop_map(|(r, e, g, nu)| (r / 2.0, effective_modulus(e, nu, e, nu), g))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn pull_off_forces(p in params()) {
        let (r, e, g) = p;
        let (f_c, _) = jkr_force(e, r, g, jkr_critical_overlap(e, r, g));
        let want = -3.0 * PI * g * r;
        prop_assert!((f_c - want).abs() <= 1e-9 * want.abs(), "JKR at δ_c: {f_c} vs {want}");
        prop_assert!((jkr_pull_off_force(g, r) + want).abs() <= 1e-12 * want.abs());
        let f_dmt = dmt_force(e, r, g, 0.0);
        prop_assert!((f_dmt + 4.0 * PI * g * r).abs() <= 1e-9 * 4.0 * PI * g * r);
    }

    #[test]
    fn jkr_surface_energy_for_reach_inverts_the_critical_overlap(p in params()) {
        let (r, e, g) = p;
        let back = jkr_surface_energy_for_reach(e, r, -jkr_critical_overlap(e, r, g));
        prop_assert!((back - g).abs() <= 1e-12 * g, "γ {g:e} → |δ_c| → γ {back:e}");
    }

    #[test]
    fn jkr_radius_solves_the_implicit_relation(p in params(), x in -1.0f64..1.0, big in 0.0f64..12.0) {
        let (r, e, g) = p;
        let l = jkr_length(e, r, g);
        // Scaled overlap Δ from Δ_c up to 1e12 (stiff, weakly adhesive contacts).
        let d_c = -(3.0f64 / 16.0).cbrt();
        let scaled = if x < 0.0 { d_c * x.abs() } else { x * 10f64.powf(big) };
        let delta = scaled * l * l / r;
        let a = jkr_contact_radius(e, r, g, delta);
        let terms = [a * a / r, 2.0 * (PI * g * a / e).sqrt()];
        let back = terms[0] - terms[1];
        let scale = terms[0].max(terms[1]);
        prop_assert!((back - delta).abs() <= 1e-12 * scale, "δ {delta:e} → a {a:e} → δ {back:e}");
        prop_assert!(a > 0.0);
    }

    #[test]
    fn jkr_force_is_continuous_along_the_loading_branch(p in params(), x in 0.0f64..1.0, big in 0.0f64..6.0) {
        let (r, e, g) = p;
        let l = jkr_length(e, r, g);
        let d_c = -(3.0f64 / 16.0).cbrt();
        let scaled = d_c + (x * 10f64.powf(big)) ;
        let delta = scaled * l * l / r;
        let h = 1e-7 * l * l / r; // a step of 1e-7 in Δ
        let (f0, _) = jkr_force(e, r, g, delta);
        let (f1, _) = jkr_force(e, r, g, delta + h);
        // |dF̂/dΔ| ≤ 2 + 3 Δ^{1/2} on the stable branch (F̂ = F/πγR), so a 1e-7 step moves F̂ by < 1e-6 (1 + Δ^½).
        let bound = 1e-6 * PI * g * r * (1.0 + scaled.max(0.0).sqrt()) * 4.0;
        prop_assert!((f1 - f0).abs() <= bound, "jump {} > {}", (f1 - f0).abs(), bound);
        prop_assert!(f1 >= f0, "force must grow with overlap on the stable branch");
    }

    #[test]
    fn zero_force_radius_is_a0(p in params()) {
        let (r, e, g) = p;
        let a0 = jkr_zero_force_radius(e, r, g);
        prop_assert!(jkr_force_from_radius(e, r, g, a0).abs() <= 1e-9 * PI * g * r);
        let delta0 = a0 * a0 / r - 2.0 * (PI * g * a0 / e).sqrt();
        let a = jkr_contact_radius(e, r, g, delta0);
        prop_assert!((a - a0).abs() <= 1e-9 * a0);
    }
}

fn any_law() -> impl Strategy<Value = ContactLaw> {
    (
        0usize..3,
        log_uniform(1e2, 1e9),
        log_uniform(1e-9, 1e-3),
        prop_oneof![Just(0.0), log_uniform(1e8, 1e12)],
        0.0f64..1.0,
        0.0f64..0.2,
    )
        .prop_map(|(m, e, g, eta, mu, mr)| ContactLaw {
            model: [NormalModel::Hertz, NormalModel::Dmt, NormalModel::Jkr][m],
            e_eff: e,
            gamma: g,
            damping: eta,
            friction: mu,
            tangential_stiffness: 3.0 * e,
            rolling_friction: mr,
            jkr_reference: None,
        })
}

fn v3(s: f64) -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-s..s).prop_map(DVec3::from_array)
}

#[derive(Debug, Clone)]
struct PairCase {
    law: ContactLaw,
    ri: f64,
    rj: f64,
    overlap_frac: f64,
    dir: DVec3,
    vi: DVec3,
    vj: DVec3,
    wi: DVec3,
    wj: DVec3,
    xi: DVec3,
}

fn pair_case() -> impl Strategy<Value = PairCase> {
    (
        any_law(),
        1e-6f64..1e-5,
        1e-6f64..1e-5,
        -0.001f64..0.05,
        v3(1.0),
        v3(0.1),
        v3(0.1),
        v3(1e4),
        v3(1e4),
        v3(1e-7),
    )
        .prop_filter("direction", |c| c.4.length() > 1e-3)
        .prop_map(|(law, ri, rj, overlap_frac, dir, vi, vj, wi, wj, xi)| PairCase {
            law,
            ri,
            rj,
            overlap_frac,
            dir,
            vi,
            vj,
            wi,
            wj,
            xi,
        })
}

fn bodies(c: &PairCase) -> (Body, Body) {
    let mass = |r: f64| 1000.0 * 4.0 / 3.0 * PI * r * r * r;
    (
        Body {
            velocity: c.vi,
            angular_velocity: c.wi,
            radius: c.ri,
            mass: mass(c.ri),
        },
        Body {
            velocity: c.vj,
            angular_velocity: c.wj,
            radius: c.rj,
            mass: mass(c.rj),
        },
    )
}

fn evaluate(c: &PairCase, rot: DQuat) -> (PairForces, ContactState) {
    let n = c.dir.normalize();
    let rij = rot * (n * (c.ri + c.rj) * (1.0 - c.overlap_frac));
    let (mut bi, mut bj) = bodies(c);
    for b in [&mut bi, &mut bj] {
        b.velocity = rot * b.velocity;
        b.angular_velocity = rot * b.angular_velocity;
    }
    let mut state = ContactState {
        touching: true,
        xi: rot * (c.xi - c.xi.dot(n) * n),
        contact_radius: 0.0,
    };
    let f = c.law.pair_forces(&mut state, rij, &bi, &bj, 1e-9);
    (f, state)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn newton_third_law_and_zero_net_torque_about_the_pair_centre(c in pair_case(), shift in v3(1.0)) {
        let (f, _) = evaluate(&c, DQuat::IDENTITY);
        // Positions relative to an arbitrary origin; i at `shift`, j at shift + r_ij.
        let rij = c.dir.normalize() * (c.ri + c.rj) * (1.0 - c.overlap_frac);
        let (xi, xj) = (shift, shift + rij);
        let centre = 0.5 * (xi + xj);
        // Force on j is −f.force by construction of the API; the net torque about the centre:
        let net = (xi - centre).cross(f.force) + (xj - centre).cross(-f.force) + f.torque_i + f.torque_j;
        let scale = f.force.length() * (c.ri + c.rj) + f.torque_i.length() + f.torque_j.length() + 1e-300;
        // Rolling resistance is a couple (equal and opposite torques), the rest acts at the contact plane.
        prop_assert!(net.length() <= 1e-10 * scale, "net torque {net:?} (scale {scale:e})");
    }

    #[test]
    fn forces_are_invariant_under_rotation(c in pair_case(), axis in v3(1.0), angle in 0.0f64..6.3) {
        prop_assume!(axis.length() > 1e-3);
        let rot = DQuat::from_axis_angle(axis.normalize(), angle);
        let (f0, s0) = evaluate(&c, DQuat::IDENTITY);
        let (f1, s1) = evaluate(&c, rot);
        let tol = |v: DVec3| 1e-9 * v.length() + 1e-300;
        prop_assert!((rot * f0.force - f1.force).length() <= tol(f0.force) * 10.0);
        prop_assert!((rot * f0.torque_i - f1.torque_i).length() <= tol(f0.torque_i) * 10.0 + 1e-9 * f0.force.length() * c.ri);
        prop_assert!((rot * s0.xi - s1.xi).length() <= 1e-9 * s0.xi.length() + 1e-300);
        prop_assert_eq!(s0.touching, s1.touching);
    }

    #[test]
    fn damping_never_adds_energy(c in pair_case()) {
        // Without the Coulomb cap, the damping part of the force is the difference of the two laws.
        let mut c = c;
        c.law.friction = 1e30;
        c.law.rolling_friction = 0.0;
        let undamped = PairCase { law: ContactLaw { damping: 0.0, ..c.law }, ..c.clone() };
        let (fd, _) = evaluate(&c, DQuat::IDENTITY);
        let (f0, _) = evaluate(&undamped, DQuat::IDENTITY);
        let df = fd.force - f0.force;
        let (dti, dtj) = (fd.torque_i - f0.torque_i, fd.torque_j - f0.torque_j);
        // Power of the damping forces on both bodies: df·v_i − df·v_j + dT_i·ω_i + dT_j·ω_j ≤ 0.
        let power = df.dot(c.vi) - df.dot(c.vj) + dti.dot(c.wi) + dtj.dot(c.wj);
        let scale = df.length() * (c.vi.length() + c.vj.length() + (c.wi.length() + c.wj.length()) * 1e-5) + 1e-300;
        prop_assert!(power <= 1e-9 * scale, "damping power {power:e} > 0");
    }
}

#[test]
fn jkr_contact_forms_at_touching_with_the_jump_and_holds_in_tension() {
    let law = ContactLaw {
        model: NormalModel::Jkr,
        e_eff: 5.6e4,
        gamma: 1e-7,
        damping: 0.0,
        friction: 0.0,
        tangential_stiffness: 1e5,
        rolling_friction: 0.0,
        jkr_reference: None,
    };
    let r = 1.5e-6;
    let dc = jkr_critical_overlap(law.e_eff, r, law.gamma);
    assert!(
        law.normal_contact(r, 0.5 * dc, false).is_none(),
        "no contact forms in tension"
    );
    let at0 = law.normal_contact(r, 0.0, false).unwrap();
    assert!((at0.force + 8.0 / 3.0 * PI * law.gamma * r).abs() < 1e-9 * at0.force.abs());
    assert!(
        law.normal_contact(r, 0.5 * dc, true).is_some(),
        "an existing contact holds in tension"
    );
    assert!(
        law.normal_contact(r, 1.001 * dc, true).is_none(),
        "and breaks beyond δ_c"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// The Newton warm start (used by pairs with history) agrees with the closed form.
    #[test]
    fn warm_started_jkr_radius_equals_the_closed_form(d0 in -0.57f64..1e6, jump in -0.3f64..0.3) {
        let d1 = (d0 + jump * (1.0 + d0.abs())).max(-0.57);
        let a0 = jkr_scaled_radius(d0);
        let exact = jkr_scaled_radius(d1);
        // (None: the caller falls back to the closed form.)
        if let Some(a) = jkr_scaled_radius_from(d1, a0) {
            prop_assert!((a - exact).abs() <= 1e-12 * exact, "{a} vs {exact}");
        }
        // A small step always converges.
        let near = jkr_scaled_radius_from(d0 * (1.0 + 1e-6) + 1e-9, a0);
        prop_assert!(near.is_some());
        let exact = jkr_scaled_radius(d0 * (1.0 + 1e-6) + 1e-9);
        prop_assert!((near.unwrap() - exact).abs() <= 1e-12 * exact);
    }

    /// The JKR force in the scaled root s = √(a/ℓ) (the form pairs with history use, without
    /// a root) is the force at contact radius a = ℓ s², to round-off of its two terms,
    /// across the stable branch from the break (Δ_c) to stiff Hertz-like contacts.
    #[test]
    fn the_force_in_the_scaled_root_is_the_force_at_the_radius(
        d in -0.5f64..1e4,
        e in 1e3f64..1e9,
        r in 1e-7f64..1e-4,
        gamma in 1e-6f64..1e-1,
    ) {
        let s = jkr_scaled_radius(d).sqrt();
        let a = jkr_length(e, r, gamma) * s * s;
        let (scaled, direct) = (jkr_force_from_scaled_root(gamma, r, s), jkr_force_from_radius(e, r, gamma, a));
        // Each form is a difference of two terms; both are exact to a few ulp of the larger.
        let larger = 4.0 * e * a.powi(3) / (3.0 * r);
        prop_assert!((scaled - direct).abs() <= 1e-13 * larger.max((16.0 * std::f64::consts::PI * gamma * e * a.powi(3)).sqrt()),
            "{scaled} vs {direct} at s {s}");
    }
}

#[test]
fn the_hertz_impact_overlap_takes_the_whole_kinetic_energy() {
    // ∫0^δ (4/3) E* √R x^{3/2} dx = (8/15) E* √R δ^{5/2} = ½ m v², by the midpoint rule.
    let (m, r, e, v): (f64, f64, f64, f64) = (1.13e-13, 3e-6, 5.6e4, 0.75);
    let delta = floc_dem_contact::hertz::hertz_impact_overlap(m, r, e, v);
    let n = 100_000;
    let work: f64 = (0..n)
        .map(|k| {
            let x = (k as f64 + 0.5) * delta / n as f64;
            4.0 / 3.0 * e * r.sqrt() * x.powf(1.5) * delta / n as f64
        })
        .sum();
    let kinetic = 0.5 * m * v * v;
    assert!(
        (work / kinetic - 1.0).abs() < 1e-6,
        "work {work:e} J against {kinetic:e} J"
    );
}
