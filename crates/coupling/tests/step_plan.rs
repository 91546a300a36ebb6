//! The time step of a scene (`StepPlan`): the bound that binds, refusals of a fixed step above
//! a bound and of a wall contact too soft to stop a primary, and the contact time taken from
//! the contact laws.

use std::f64::consts::PI;

use floc_core::scene::*;
use floc_core::{Scene, SceneError};
use floc_coupling::validate;
use floc_dem_contact::effective_modulus;
use floc_dem_contact::hertz::hertz_contact_time;
use floc_dem_contact::jkr::jkr_zero_force_radius;

fn key_of(e: &SceneError) -> &str {
    e.key().unwrap_or_else(|| panic!("error names no key: {e}"))
}

fn dry_box(side: f64, amount: Amount) -> Scene {
    Scene {
        domain: Domain {
            size: [side; 3],
            periodic: [true; 3],
        },
        fluid: None,
        walls: None,
        solids: Some(Solids {
            amount,
            surface_energy: SurfaceEnergy::Gamma(1e-7),
            ..Solids::default()
        }),
        ..Scene::default()
    }
}

#[test]
fn the_reference_cell_is_bound_by_the_acoustic_step_and_sub_cycles_its_contacts() {
    let (d, plan) = validate(&Scene::default()).unwrap();
    // Acoustic bound 0.125 h/(c0 + U) binds the SPH step.
    assert_eq!(plan.binding, "acoustic");
    assert!((plan.dt - 0.125 * 2.6e-5 / 1.075).abs() < 1e-18);
    assert!(plan.dem_substeps > 1, "stiff JKR contacts are sub-cycled");
    assert_eq!(
        plan.dem_substeps,
        (plan.dt / plan.bounds.contact.unwrap()).ceil() as u32
    );
    assert!(d.warnings.is_empty());
    assert!(d.modules.iter().any(|m| m.starts_with("dem sub-cycling")));
}

/// The contact time is the shorter of the Hertz impact duration and the half period of the
/// adhesive equilibrium contact, π√(m/(2 E a0)), over the pair and the wall contact: Hertz
/// at the reference cell's wall speed, the adhesive oscillation for a slow impact.
#[test]
fn the_contact_time_is_the_hertz_impact_or_the_adhesive_oscillation() {
    for (impact, adhesive_binds) in [(None, false), (Some(1e-4), true)] {
        let mut scene = Scene::default();
        scene.dem.impact_velocity = impact;
        let (d, plan) = validate(&scene).unwrap();
        let so = scene.solids.unwrap();
        let (r, e, nu) = (so.diameter / 2.0, so.young_modulus, so.poisson_ratio);
        let m = so.density * PI * so.diameter.powi(3) / 6.0;
        let v = impact.unwrap_or(d.top_velocity);
        let e_pair = effective_modulus(e, nu, e, nu);
        let pair_hertz = hertz_contact_time(m / 2.0, r / 2.0, e_pair, v);
        let a0 = jkr_zero_force_radius(e_pair, r / 2.0, d.surface_energy);
        let pair_adhesive = PI * (m / 2.0 / (2.0 * e_pair * a0)).sqrt();
        // The reference wall contact is Hertz, without adhesion.
        let wall = hertz_contact_time(m, r, effective_modulus(e, nu, e, nu), v);
        let want = pair_hertz.min(pair_adhesive).min(wall);
        let got = plan.bounds.contact_time.unwrap();
        assert!((got / want - 1.0).abs() < 1e-12, "{got:e} against {want:e}");
        assert_eq!(pair_adhesive < pair_hertz.min(wall), adhesive_binds, "v = {v}");
    }
}

#[test]
fn time_step_above_a_bound_is_refused_with_the_bound() {
    let mut s = Scene::default();
    s.time.dt = TimeStep::Fixed(1e-5);
    let e = validate(&s).unwrap_err();
    assert_eq!(key_of(&e), "time.dt");
    assert!(e.to_string().contains("acoustic bound"), "{e}");
    s.time.check_bounds = false;
    let (d, _) = validate(&s).unwrap();
    assert!(d.warnings.iter().any(|w| w.contains("acoustic")));

    // A DEM-only scene cannot sub-cycle, so the contact bound applies to the step itself.
    let mut s = dry_box(3e-5, Amount::Count(10));
    s.time.dt = TimeStep::Fixed(1e-3);
    let e = validate(&s).unwrap_err();
    assert!(e.to_string().contains("contact bound"), "{e}");
}

#[test]
fn a_wall_contact_too_soft_to_stop_a_primary_is_refused_with_its_numbers() {
    // Re 150 (U = 0.75 m/s) with E = 1e3 Pa: a primary striking a wall at U would overlap it
    // by 1.7 R (δ ∝ (v²/E)^{2/5}); refused, naming the key, the overlap and the modulus that
    // would hold. E = 1e5 Pa holds it at 0.27 R (a warning beyond 0.2 R).
    let scene = |re: f64, e: f64| {
        let mut s = Scene::default();
        s.walls.as_mut().unwrap().top = TopWall::Reynolds(re);
        s.solids.as_mut().unwrap().young_modulus = e;
        s
    };
    let err = validate(&scene(150.0, 1e3)).unwrap_err();
    assert_eq!(key_of(&err), "solids.wall_contact.young_modulus");
    let text = err.to_string();
    assert!(
        text.contains("beyond its radius") && text.contains("at least"),
        "{text}"
    );
    let (stiff, _) = validate(&scene(150.0, 1e5)).unwrap();
    assert!(
        stiff.warnings.iter().any(|w| w.contains("overlaps it by 0.27")),
        "{:?}",
        stiff.warnings
    );
    // The overlap depends on v²/E only: Re 15 with E = 1e3 Pa is Re 150 with E = 1e5 Pa.
    let (slow, _) = validate(&scene(15.0, 1e3)).unwrap();
    assert!(
        slow.warnings.iter().any(|w| w.contains("overlaps it by 0.27")),
        "{:?}",
        slow.warnings
    );
}

#[test]
fn an_adhesive_reach_beyond_half_the_box_is_refused_at_the_surface_energy_that_fits() {
    // A JKR contact holds to |δ_c| = (3π²γ²R/(16E²))^{1/3}; the DEM pair list reaches 2r +
    // |δ_c| + r/2, which must stay within half the periodic length (the nearest image). In a
    // 30 µm box of 6 µm primaries that leaves |δ_c| ≤ 7.5 µm: γ_max ≈ 0.69 J/m². Just below
    // it the world builds (its pair list agrees with the bound); just above, the scene is
    // refused, naming the surface energy and that bound.
    let side = 30e-6;
    let so = Solids::default();
    let (r, e, nu) = (so.diameter / 2.0, so.young_modulus, so.poisson_ratio);
    let e_pair = effective_modulus(e, nu, e, nu);
    let room: f64 = side / 2.0 - 2.5 * r;
    let gamma_max = (16.0 * e_pair * e_pair * room.powi(3) / (3.0 * PI * PI * (r / 2.0))).sqrt();
    let scene = |gamma: f64| {
        let mut s = dry_box(side, Amount::Count(2));
        s.solids.as_mut().unwrap().surface_energy = SurfaceEnergy::Gamma(gamma);
        s
    };
    floc_coupling::World::new(&scene(0.99 * gamma_max)).expect("within the bound");
    let err = validate(&scene(1.01 * gamma_max)).unwrap_err();
    assert_eq!(key_of(&err), "solids.surface_energy");
    let text = err.to_string();
    assert!(
        text.contains(&format!("must be below {gamma_max:.3e} J/m²")) && text.contains("along x"),
        "{text}"
    );
}

#[test]
fn a_kernel_support_whose_pair_list_reaches_half_the_box_is_refused() {
    // The SPH pair list reaches the support h plus a skin of 0.2 h. The reference cell's
    // h = 26 µm: a 60 µm period along x (half 30 µm) holds h but not 1.2 h = 31.2 µm, so the
    // scene is refused at sph.support; a 63 µm one (half 31.5 µm) builds.
    let scene = |lx: f64| {
        let mut s = Scene::default();
        s.domain.size[0] = lx;
        s
    };
    let err = validate(&scene(60e-6)).unwrap_err();
    assert_eq!(key_of(&err), "sph.support");
    let text = err.to_string();
    assert!(
        text.contains("along x") && text.contains("must be below 2.500e-5 m"),
        "{text}"
    );
    floc_coupling::World::new(&scene(63e-6)).expect("1.2 h within half the period");
}
