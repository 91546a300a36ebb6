//! DEM conservation and contact history through the real stepper. The verification cases of
//! the spec (6–9, 13) live in `floc-verify`.

use floc_core::scene::Hydrodynamics;
use floc_core::scene::*;
use floc_core::{DVec3, Scene};
use floc_coupling::World;
use floc_dem_contact::jkr::{jkr_critical_overlap, jkr_force};

const D: f64 = 6e-6;

fn dem_box(e: f64, n: u32, speed: f64) -> Scene {
    Scene {
        name: "box".into(),
        seed: 3,
        domain: Domain {
            size: [4e-5; 3],
            periodic: [true; 3],
        },
        fluid: None,
        walls: None,
        solids: Some(Solids {
            amount: Amount::Count(n),
            young_modulus: e,
            surface_energy: SurfaceEnergy::Gamma(1e-7),
            initial_speed: speed,
            ..Solids::default()
        }),
        time: Time {
            end: End::Steps(u64::MAX),
            ..Time::default()
        },
        ..Scene::default()
    }
}

#[test]
fn momentum_is_conserved_and_energy_bounded_from_soft_to_stiff() {
    for e in [1e2, 1e5, 1e9] {
        let mut w = World::new(&dem_box(e, 60, 2e-2)).unwrap();
        let p0: DVec3 = (0..60)
            .map(|i| w.particles.velocity[i] * w.particles.mass[i])
            .sum();
        let e0 = w.sample().dem.unwrap().kinetic_energy;
        let mut collided = false;
        for _ in 0..4000 {
            w.step().unwrap();
            collided |= !w.dem.as_ref().unwrap().history.is_empty();
        }
        let s = w.sample().dem.unwrap();
        let p1: DVec3 = (0..60)
            .map(|i| w.particles.velocity[i] * w.particles.mass[i])
            .sum();
        let scale = 60.0 * w.particles.mass[0] * 2e-2;
        eprintln!(
            "E = {e:e} Pa: dt = {:.3e} s ({}), KE {e0:.3e} → {:.3e} J, collided {collided}",
            w.dt(),
            w.step_plan.binding,
            s.kinetic_energy
        );
        assert!(
            (p1 - p0).length() < 1e-12 * scale,
            "E = {e}: momentum drift {:?}",
            p1 - p0
        );
        assert!(
            s.kinetic_energy + s.rotational_energy <= e0 * 1.01,
            "E = {e}: energy grew"
        );
        assert!(
            collided,
            "E = {e}: no collision happened, the test proves nothing"
        );
    }
}

#[test]
fn a_stretched_jkr_contact_survives_rebuilds_and_periodic_wraps() {
    // Pair straddling the periodic x face, slightly overlapping, plus a far third primary.
    let mut scene = dem_box(1e5, 3, 0.0);
    let l = 4e-5;
    let so = scene.solids.as_mut().unwrap();
    so.placement = Placement::Explicit(vec![
        Primary {
            position: [l - D / 2.0 + 1e-9, 2e-5, 2e-5],
            velocity: [0.0; 3],
            ..Primary::default()
        },
        Primary {
            position: [D / 2.0 - 1e-9, 2e-5, 2e-5],
            velocity: [0.0; 3],
            ..Primary::default()
        },
        Primary {
            position: [2e-5, 1e-5, 3.5e-5],
            velocity: [0.0; 3],
            ..Primary::default()
        },
    ]);
    let mut w = World::new(&scene).unwrap();
    let b = w.derived.sim_box;
    let dem = w.dem.as_mut().unwrap();
    assert_eq!(dem.history.len(), 1, "the overlapping pair touches");
    let (e, r, g) = (dem.law.e_eff, D / 4.0, dem.law.gamma);
    let dc = jkr_critical_overlap(e, r, g);
    // Stretch to 0.8 δ_c (tension) symmetrically about the face.
    let sep = D - 0.8 * dc;
    w.particles.position[0].x = b.wrap(DVec3::new(l - sep / 2.0, 0.0, 0.0)).x;
    w.particles.position[1].x = sep / 2.0;
    let builds0 = dem.pairs.builds();
    for k in 0..50 {
        // Move the third primary around the box: each jump exceeds half the skin → rebuild.
        w.particles.position[2] = b.wrap(DVec3::new(
            2e-5 + 7.3e-6 * k as f64,
            1e-5 + 3.1e-6 * k as f64,
            3.5e-5,
        ));
        // Every fifth time, translate the pair (across the face and back) keeping its shape.
        if k % 5 == 0 {
            let shift = DVec3::new(if k % 10 == 0 { 1.3e-5 } else { -1.3e-5 }, 2e-6, -1e-6);
            for i in 0..2 {
                w.particles.position[i] = b.wrap(w.particles.position[i] + shift);
            }
        }
        dem.compute_forces(&b, &w.particles, 0.0).unwrap();
        assert_eq!(
            dem.history.len(),
            1,
            "iteration {k}: the tensile contact was lost"
        );
        let f = dem.force[0];
        let want = jkr_force(e, r, g, 0.8 * dc).0; // negative: attraction
        let toward = b
            .separation(w.particles.position[0], w.particles.position[1])
            .normalize();
        assert!(
            (f.dot(toward) + want).abs() < 1e-6 * want.abs(),
            "iteration {k}: force {f:?}"
        );
    }
    assert!(
        dem.pairs.builds() >= builds0 + 40,
        "only {} rebuilds",
        dem.pairs.builds() - builds0
    );
    // Beyond δ_c it breaks.
    w.particles.position[1].x += -1.5 * dc;
    let dem = w.dem.as_mut().unwrap();
    dem.compute_forces(&b, &w.particles, 0.0).unwrap();
    assert!(dem.history.is_empty());
}

/// Coasting (primaries that no contact can reach take the outer step in one move) changes
/// nothing but round-off: the reference cell over 1 500 steps, with and without it, including
/// steps where a rebuild brings the coasting primaries back to the sub-steps; with the
/// reference study's coupling (no drag while coasting).
#[test]
fn coasting_primaries_follow_the_sub_stepped_ones_to_round_off() {
    coasting_matches_sub_stepping(Hydrodynamics::BoundaryParticles, 157, 1500, (3, 3));
}

/// The same with the Stokes coupling, where a coasting primary relaxes towards the liquid's
/// velocity at its start over the whole step while a sub-stepped one follows the liquid's
/// fitted gradient along its path: the two differ by the gradient times the primary's
/// wall-normal drift within a step, far below the contacts' amplification of round-off. 400
/// primaries, so that contacts form within the run despite the films.
#[test]
fn coasting_primaries_follow_the_sub_stepped_ones_under_stokes_drag() {
    coasting_matches_sub_stepping(Hydrodynamics::Stokes, 400, 3000, (1, 10));
}

/// Runs `n` primaries of the reference cell over `steps` steps with and without coasting,
/// asking for at least `least` contacts at once in the run and for one in `share`
/// primary-steps to have coasted.
fn coasting_matches_sub_stepping(model: Hydrodynamics, n: u32, steps: u64, (least, share): (usize, u64)) {
    let (dx_tol, dv_tol) = (1e-6, 1e-5);
    // The reference cell, sticky and fast-sheared so that contacts form within the run.
    let mut scene = Scene::embedded_default();
    scene.coupling.hydrodynamics = Some(model);
    let so = scene.solids.as_mut().unwrap();
    so.surface_energy = SurfaceEnergy::AdhesionNumber(6e-2);
    so.amount = Amount::Count(n);
    scene.walls.as_mut().unwrap().top = TopWall::Reynolds(50.0);
    scene.sph.sound_speed = SoundSpeed::MachFactor(10.0);
    let run = |coast: bool| {
        let mut w = World::new(&scene).unwrap();
        w.dem.as_mut().unwrap().coast = coast;
        let mut contacts = 0;
        for step in 0..steps {
            if step == steps / 2 {
                // One primary kicked across the flow at 4 U: it runs out of the list's skin
                // within the step, and the rebuild during the sub-steps brings the coasting
                // primaries back to them (a catch-up).
                let i = w.dem.as_ref().unwrap().solids[0];
                w.particles.velocity[i].z += 1.0;
            }
            w.step().unwrap();
            contacts = contacts.max(w.dem.as_ref().unwrap().history.len());
        }
        (w, contacts)
    };
    let ((a, contacts), (b, _)) = (run(true), run(false));
    assert!(
        contacts >= least,
        "{contacts} contacts: the run must exercise contacts"
    );
    let (da, db) = (a.dem.as_ref().unwrap(), b.dem.as_ref().unwrap());
    let n = da.solids.len() as u64;
    assert!(
        da.coasted > steps / share * n,
        "coasted {} primary-steps of {}",
        da.coasted,
        steps * n
    );
    assert!(da.catch_ups > 0 && db.coasted == 0);
    let d = 2.0 * a.particles.radius[da.solids[0]];
    let (mut dx, mut dv) = (0.0f64, 0.0f64);
    let vmax = da
        .solids
        .iter()
        .map(|&i| b.particles.velocity[i].length())
        .fold(0.0, f64::max);
    for &i in &da.solids {
        dx = dx.max(
            a.derived
                .sim_box
                .separation(a.particles.position[i], b.particles.position[i])
                .length(),
        );
        dv = dv.max((a.particles.velocity[i] - b.particles.velocity[i]).length());
    }
    eprintln!("coasted {} of {} primary-steps, {} catch-ups, up to {contacts} contacts; |Δx| ≤ {dx:e} m, |Δv| ≤ {dv:e} m/s", da.coasted, steps * n, da.catch_ups);
    // One move against 34 differs by round-off each step, and the contacts amplify it: a
    // single primary displaced by one ulp at the start ends 2.4e-14 m (4e-9 d) and 1.7e-9 m/s
    // away from the unperturbed run; coasting ends 4.4e-13 m and 3e-8 m/s away. A coasting
    // rule that missed contacts (coasting listed primaries too) ends 2.3e-5 m (4 d) and
    // 0.16 m/s away. The bounds sit between.
    assert!(dx < dx_tol * d, "positions differ by {dx:e} m");
    assert!(dv < dv_tol * vmax, "velocities differ by {dv:e} m/s");
}
