//! Stiff and extreme settings (spec verification.md cases 13–15): each gives a bounded run or
//! a clear refusal, never NaN or a panic.

use floc_core::scene::*;
use floc_core::{DVec3, Scene};
use floc_coupling::World;

/// Runs `steps` steps and returns the largest speed seen (m/s).
fn bounded_run(scene: &Scene, steps: u64) -> f64 {
    let mut w = World::new(scene).unwrap_or_else(|e| panic!("{}: {e}", scene.name));
    let mut vmax: f64 = 0.0;
    for _ in 0..steps {
        w.step().unwrap_or_else(|e| panic!("{}: {e}", scene.name));
        vmax = vmax.max(
            w.particles
                .velocity
                .iter()
                .map(|v| v.length())
                .fold(0.0, f64::max),
        );
    }
    assert!(vmax.is_finite());
    vmax
}

fn reference(name: &str, edit: impl FnOnce(&mut Scene)) -> Scene {
    let mut s = Scene {
        name: name.into(),
        ..Scene::default()
    };
    edit(&mut s);
    s
}

#[test]
fn stiff_and_soft_solids_and_strong_adhesion_stay_bounded() {
    for (name, e) in [("E = 1e2 Pa", 1e2), ("E = 1e9 Pa", 1e9)] {
        let s = reference(name, |s| s.solids.as_mut().unwrap().young_modulus = e);
        let d = s.validate().unwrap();
        let vmax = bounded_run(&s, 60);
        eprintln!(
            "{name}: {} DEM sub-steps of {:.3e} s, max speed {vmax:.3e} m/s",
            d.dem_substeps,
            d.dt / d.dem_substeps as f64
        );
        assert!(vmax < 2.0 * d.top_velocity, "{name}: {vmax}");
    }
    let s = reference("Ad = 6e-2", |s| {
        s.solids.as_mut().unwrap().surface_energy = SurfaceEnergy::AdhesionNumber(6e-2)
    });
    let u = s.validate().unwrap().top_velocity;
    assert!(bounded_run(&s, 200) < 2.0 * u);
}

#[test]
fn extreme_shear_is_warned_and_bounded() {
    for re in [150.0, 1500.0] {
        let s = reference("high Re", |s| {
            s.walls.as_mut().unwrap().top = TopWall::Reynolds(re)
        });
        let d = s.validate().unwrap();
        assert!(
            d.mach.unwrap() > 0.1 && d.warnings.iter().any(|w| w.contains("Mach")),
            "Re {re}: no Mach warning"
        );
        let vmax = bounded_run(&s, 100);
        eprintln!(
            "Re = {re}: Ma = {:.2}, dt = {:.3e} s ({}), max speed {vmax:.3e} m/s (U = {:.3e})",
            d.mach.unwrap(),
            d.dt,
            d.binding,
            d.top_velocity
        );
        assert!(vmax < 3.0 * d.top_velocity, "Re {re}: {vmax}");
    }
}

#[test]
fn degenerate_scenes_have_clear_outcomes() {
    // Nothing at all: refused.
    let e = Scene {
        fluid: None,
        solids: None,
        ..Scene::default()
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("needs a fluid, solids, or both"), "{e}");
    // A step above every bound: refused, naming the bound.
    let e = reference("dt", |s| s.time.dt = TimeStep::Fixed(1e-3))
        .validate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("acoustic bound"), "{e}");
    // No solids: the fluid runs alone.
    bounded_run(&reference("no solids", |s| s.solids = None), 50);
    // No fluid: a dry DEM box.
    let dry = |placement: Placement, n: u32| Scene {
        name: "dry".into(),
        domain: Domain {
            size: [3e-5; 3],
            periodic: [true; 3],
        },
        fluid: None,
        walls: None,
        solids: Some(Solids {
            amount: Amount::Count(n),
            surface_energy: SurfaceEnergy::Gamma(1e-7),
            placement,
            ..Solids::default()
        }),
        ..Scene::default()
    };
    bounded_run(&dry(Placement::Random, 20), 200);
    // One particle, exactly on a periodic face: wrapped into the box, moving freely.
    let one = dry(
        Placement::Explicit(vec![Primary {
            position: [3e-5, 1.5e-5, 0.0],
            velocity: [1e-3, 0.0, 0.0],
        }]),
        1,
    );
    let mut w = World::new(&one).unwrap();
    assert_eq!(w.particles.position[0].x, 0.0, "the face x = L is the face x = 0");
    for _ in 0..100 {
        w.step().unwrap();
    }
    assert!((w.particles.velocity[0] - DVec3::new(1e-3, 0.0, 0.0)).length() < 1e-15);
    // Overlapping initial primaries: warned, pushed apart, bounded.
    let overlap = dry(
        Placement::Explicit(vec![
            Primary {
                position: [1.2e-5, 1.5e-5, 1.5e-5],
                velocity: [0.0; 3],
            },
            Primary {
                position: [1.7e-5, 1.5e-5, 1.5e-5],
                velocity: [0.0; 3],
            },
        ]),
        2,
    );
    assert!(overlap
        .validate()
        .unwrap()
        .warnings
        .iter()
        .any(|w| w.contains("overlap")));
    let vmax = bounded_run(&overlap, 2000);
    // Energy bound: the Hertz energy of the overlap, U = (8/15) E √R δ^{5/2}, shared by the
    // two primaries, gives each at most v = √(U/m).
    let (e, r, delta): (f64, f64, f64) = (
        floc_dem_contact::effective_modulus(1e5, 0.33, 1e5, 0.33),
        1.5e-6,
        1e-6,
    );
    let u = 8.0 / 15.0 * e * r.sqrt() * delta.powf(2.5);
    let m = 1000.0 * std::f64::consts::PI * 6e-6f64.powi(3) / 6.0;
    let bound = (u / m).sqrt();
    eprintln!(
        "overlapping pair (1 µm overlap, E = 1e5 Pa): max speed {vmax:.3e} m/s, energy bound {bound:.3e}"
    );
    assert!(vmax <= 1.01 * bound, "{vmax} > {bound}");
}
