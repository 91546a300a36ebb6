//! The optional fluid–solid repulsion (`sph.solid_repulsion`): it keeps fluid particle centres
//! out of the primaries, conserves momentum pair by pair, and is refused where the outer step
//! cannot integrate it.

use floc_core::{DVec3, ParticleKind, Scene};
use floc_coupling::World;

/// The closest fluid particle to any primary's centre, in primary radii, and how many fluid
/// particles lie within half a radius of one.
fn closest_fluid(w: &World) -> (f64, usize) {
    let p = &w.particles;
    let b = &w.derived.sim_box;
    let fluid = p.indices_of(ParticleKind::Fluid);
    let (mut closest, mut inside) = (f64::INFINITY, 0);
    for s in p.indices_of(ParticleKind::Solid) {
        for &f in &fluid {
            let r = b.separation(p.position[s], p.position[f]).length() / p.radius[s];
            closest = closest.min(r);
            inside += (r < 0.5) as usize;
        }
    }
    (closest, inside)
}

/// The reference cell with the boundary-particle coupling (the repulsion acts between fluid
/// particles and primaries that are boundary particles of the sums).
fn run(repulsion: bool, steps: usize) -> World {
    let scene = Scene::embedded_default()
        .with_override("coupling.hydrodynamics=Some(BoundaryParticles)")
        .unwrap()
        .with_override(&format!("sph.solid_repulsion={repulsion}"))
        .unwrap();
    let mut w = World::new(&scene).unwrap();
    for _ in 0..steps {
        w.step().unwrap();
    }
    w
}

#[test]
fn the_repulsion_keeps_fluid_out_of_the_primaries() {
    let (start, start_inside) = closest_fluid(&run(false, 0));
    let (off, off_inside) = closest_fluid(&run(false, 600));
    let with = run(true, 600);
    let (on, on_inside) = closest_fluid(&with);
    eprintln!("closest fluid / R: start {start:.3} ({start_inside} within R/2), off {off:.3} ({off_inside}), on {on:.3} ({on_inside})");
    // Without it, fluid particles sit well inside primaries (measured 0.32 R); with it they
    // are pushed out within a few steps (the spring's period is about 20 steps) and held at
    // the surface: a particle approaching at the relative speed v stops v/ω inside, and v is
    // a small fraction of U_max here (measured 0.993 R).
    assert!(
        off < 0.5 && off_inside > 0,
        "without repulsion the test shows nothing"
    );
    assert!(on > 0.9 && on_inside == 0, "closest fluid particle at {on} R");
}

#[test]
fn momentum_stays_balanced_by_the_wall_impulse() {
    let momentum = |w: &World| -> DVec3 {
        let p = &w.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] != ParticleKind::Wall)
            .map(|i| p.velocity[i] * p.mass[i])
            .sum()
    };
    let scene = Scene::embedded_default()
        .with_override("coupling.hydrodynamics=Some(BoundaryParticles)")
        .unwrap()
        .with_override("sph.solid_repulsion=true")
        .unwrap();
    let mut w = World::new(&scene).unwrap();
    let p0 = momentum(&w);
    let mut scale: f64 = 0.0;
    for _ in 0..400 {
        w.step().unwrap();
        let p = &w.particles;
        scale = scale.max((0..p.len()).map(|i| (p.velocity[i] * p.mass[i]).length()).sum());
    }
    let err = (momentum(&w) - p0 - w.wall_impulse()).length() / scale;
    // Verification case 10's bound: every pair force is applied equal and opposite.
    assert!(err < 1e-11, "momentum balance off by {err:e}");
}

#[test]
fn an_unstable_repulsion_is_refused_naming_the_key_and_the_bound() {
    // Re 150 at the literal c0 = 1 m/s: U_max = 0.75 m/s and a step of 1.9e-6 s.
    let scene = Scene::embedded_default()
        .with_override("coupling.hydrodynamics=Some(BoundaryParticles)")
        .unwrap()
        .with_override("sph.solid_repulsion=true")
        .unwrap()
        .with_override("walls.top=Reynolds(150.0)")
        .unwrap();
    let e = match World::new(&scene) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("an unstable repulsion was accepted"),
    };
    assert!(
        e.contains("sph.solid_repulsion") && e.contains("ω Δt") && e.contains("≤ 1"),
        "{e}"
    );
    // The pair sums see fluid–solid pairs within the support only: a primary wider than it
    // would get a truncated spring.
    let wide = Scene::embedded_default()
        .with_override("coupling.hydrodynamics=Some(BoundaryParticles)")
        .unwrap()
        .with_override("sph.solid_repulsion=true")
        .unwrap()
        .with_override("domain.size=(2.0e-4, 2.0e-4, 2.0e-4)")
        .unwrap()
        .with_override("solids.diameter=6.0e-5")
        .unwrap()
        .with_override("solids.amount=Count(3)")
        .unwrap();
    match World::new(&wide) {
        Err(e) => assert!(e.to_string().contains("below the kernel support"), "{e}"),
        Ok(_) => panic!("a primary wider than the support was accepted"),
    }
    // c0 = 10 U = 7.5 m/s shortens the step enough.
    let ok = scene.with_override("sph.sound_speed=MachFactor(10.0)").unwrap();
    assert!(World::new(&ok).is_ok());
}

#[test]
fn the_repulsion_is_refused_with_the_stokes_coupling() {
    let scene = Scene::embedded_default()
        .with_override("sph.solid_repulsion=true")
        .unwrap();
    let e = World::new(&scene).unwrap_err().to_string();
    assert!(e.contains("sph.solid_repulsion") && e.contains("Stokes"), "{e}");
}
