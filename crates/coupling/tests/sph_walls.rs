//! SPH wall boundary choices (model §6) through the real stepper: the frozen-wall slip of the
//! LAMMPS cell against extrapolated no-slip walls, and the viscous step bound. The
//! verification cases of the spec (1–5) live in `floc-verify`.

use floc_core::scene::*;
use floc_core::{ParticleKind, Scene};
use floc_coupling::World;

const H: f64 = 1e-4;
/// The reference gap and spacing (model §1), for the checks at the reference resolution.
const H_REF: f64 = 2e-4;
const SC_REF: f64 = 1.11e-5;
const NU: f64 = 1e-6;

fn channel(sc: f64, top: TopWall, body_force: f64, wall_velocity: WallVelocity) -> Scene {
    channel_h(H, sc, top, body_force, wall_velocity)
}

fn channel_h(height: f64, sc: f64, top: TopWall, body_force: f64, wall_velocity: WallVelocity) -> Scene {
    let w = 8.0 * sc;
    Scene {
        name: "channel".into(),
        domain: Domain {
            size: [w, height, w],
            periodic: [true, false, true],
        },
        fluid: Some(Fluid {
            spacing: sc,
            body_force: [body_force, 0.0, 0.0],
            ..Fluid::default()
        }),
        walls: Some(Walls { layers: None, top }),
        solids: None,
        sph: Sph {
            support: Support::Ratio(2.34),
            sound_speed: SoundSpeed::MachFactor(10.0),
            wall_velocity,
            ..Sph::default()
        },
        time: Time {
            end: End::Steps(u64::MAX),
            ..Time::default()
        },
        ..Scene::default()
    }
}

fn run_to(w: &mut World, t: f64) {
    while w.time() < t - 0.5 * w.dt() {
        w.step().unwrap();
    }
}

#[test]
fn frozen_walls_slip_and_extrapolated_walls_do_not() {
    // The measured LAMMPS behaviour (model §6): with the wall velocity prescribed on the frozen
    // particles, the no-slip plane lies beyond the wall and the interior shear rate is below U/H.
    let u = 1.5 * 1e-3 / (1000.0 * H);
    let slope = |wall_velocity| {
        let mut w = World::new(&channel(1.25e-5, TopWall::Reynolds(1.5), 0.0, wall_velocity)).unwrap();
        run_to(&mut w, 3.0 * H * H / NU);
        let p = &w.particles;
        let pts: Vec<(f64, f64)> = p
            .indices_of(ParticleKind::Fluid)
            .into_iter()
            .map(|i| (p.position[i].y, p.velocity[i].x))
            .filter(|&(y, _)| y > 0.25 * H && y < 0.75 * H)
            .collect();
        let n = pts.len() as f64;
        let (my, mu) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let sxy: f64 = pts.iter().map(|p| (p.0 - my) * (p.1 - mu)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - my).powi(2)).sum();
        sxy / sxx / (u / H)
    };
    let (frozen, extrapolated) = (slope(WallVelocity::Prescribed), slope(WallVelocity::Extrapolated));
    eprintln!("interior slope / (U/H): prescribed walls {frozen:.4}, extrapolated walls {extrapolated:.4}");
    assert!((extrapolated - 1.0).abs() < 0.02, "extrapolated {extrapolated}");
    assert!(frozen < 0.97, "prescribed {frozen}");
}

#[test]
fn the_viscous_bound_is_stable_when_it_binds() {
    // Re = 0.1 with c0 = 10 U: the viscous bound 0.03 h²/ν sets the step. (With 0.125 or 0.05
    // this channel blows up within a few hundred steps.)
    let mut scene = channel_h(
        H_REF,
        SC_REF,
        TopWall::Reynolds(0.1),
        0.0,
        WallVelocity::Extrapolated,
    );
    scene.time.end = End::Steps(5000);
    let mut w = World::new(&scene).unwrap();
    assert_eq!(w.step_plan.binding, "viscous");
    for _ in 0..5000 {
        w.step().unwrap();
    }
    let u = 0.1 * 1e-3 / (1000.0 * H_REF);
    let vmax = w
        .particles
        .velocity
        .iter()
        .map(|v| v.length())
        .fold(0.0, f64::max);
    assert!(vmax <= 1.05 * u, "fluid faster than the wall: {vmax:e} vs {u:e}");
}

/// Slip / U and rms v_y / U of the fluid within two spacings of the bottom and of the top wall
/// (each in its own wall's frame) after 3 000 steps of steady Couette flow.
fn wall_bands(top_wall_particles: TopWallParticles) -> ((f64, f64), (f64, f64)) {
    let sc = 1.25e-5;
    let mut scene = channel(sc, TopWall::Reynolds(1.5), 0.0, WallVelocity::Extrapolated);
    scene.fluid.as_mut().unwrap().initial = InitialFlow::Couette;
    scene.sph.top_wall_particles = top_wall_particles;
    let mut w = World::new(&scene).unwrap();
    let u = w.derived.top_velocity;
    for _ in 0..3000 {
        w.step().unwrap();
    }
    let p = &w.particles;
    let band = |inside: &dyn Fn(f64) -> bool| {
        let v: Vec<(f64, f64)> = p
            .indices_of(ParticleKind::Fluid)
            .into_iter()
            .filter(|&i| inside(p.position[i].y))
            .map(|i| (p.velocity[i].x - u * p.position[i].y / H, p.velocity[i].y))
            .collect();
        let n = v.len() as f64;
        let slip = v.iter().map(|a| a.0).sum::<f64>() / n;
        let vy = (v.iter().map(|a| a.1 * a.1).sum::<f64>() / n).sqrt();
        (slip / u, vy / u)
    };
    if top_wall_particles == TopWallParticles::Translating {
        // The top wall's particles went U t along the periodic x, the bottom wall's nowhere.
        let built = World::new(&scene).unwrap();
        let (b, shift) = (w.derived.sim_box, u * w.time());
        for i in p.indices_of(ParticleKind::Wall) {
            let x0 = built.particles.position[i];
            let expected = if x0.y > H { shift } else { 0.0 };
            // Modulo the periodic length: U t is many box lengths.
            let off = b.min_image(p.position[i] - x0 - floc_core::DVec3::new(expected, 0.0, 0.0));
            assert!(
                off.length() < 1e-9 * sc,
                "wall particle {i}: {off} m off its {expected:e} m along x"
            );
        }
    }
    (band(&|y| y < 2.0 * sc), band(&|y| y > H - 2.0 * sc))
}

#[test]
fn translating_wall_particles_keep_plane_couette_antisymmetric() {
    // Plane Couette flow is antisymmetric: turned through 180° about the mid-line (x → −x,
    // y → H − y) and seen from the moving wall, it is the same flow. The discrete cell has
    // that symmetry too when the top wall's particles translate with it; the fluid next to
    // each wall must then move alike in that wall's frame, to round-off. Frozen particles
    // carrying U break it (the fluid slides over a static lattice at the top only).
    let (bottom, top) = wall_bands(TopWallParticles::Translating);
    eprintln!("translating: slip / U, rms v_y / U: bottom {bottom:?}, top {top:?}");
    // The flow departs from the line near the walls (otherwise this shows nothing) ...
    assert!(bottom.0.abs() > 1e-5 && bottom.1 > 1e-6, "bottom band {bottom:?}");
    // ... and alike at both walls in their own frames.
    assert!(
        (bottom.0 + top.0).abs() < 1e-6 * bottom.0.abs(),
        "slip {bottom:?} vs {top:?}"
    );
    assert!(
        (bottom.1 - top.1).abs() < 1e-6 * bottom.1,
        "rms v_y {bottom:?} vs {top:?}"
    );
    // Frozen: measured 0.548e-3 U at the bottom against −0.690e-3 U at the top (26 %).
    let (bottom, top) = wall_bands(TopWallParticles::Frozen);
    eprintln!("frozen: slip / U, rms v_y / U: bottom {bottom:?}, top {top:?}");
    assert!(
        (bottom.0 + top.0).abs() > 0.05 * bottom.0.abs(),
        "slip {bottom:?} vs {top:?}"
    );
}
