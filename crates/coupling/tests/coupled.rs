//! Coupled SPH–DEM checks (spec verification.md cases 10 and 12).

use floc_core::scene::*;
use floc_core::{DVec3, ParticleKind, Scene};
use floc_coupling::World;

const D: f64 = 6e-6;
const H: f64 = 2e-4;

fn momentum(w: &World) -> DVec3 {
    let p = &w.particles;
    (0..p.len())
        .filter(|&i| p.kind[i] != ParticleKind::Wall)
        .map(|i| p.velocity[i] * p.mass[i])
        .sum()
}

#[test]
fn fluid_and_solids_gain_exactly_the_wall_impulse() {
    // The reference cell with 60 sticky primaries at Re = 50: SPH wall forces and solid–wall
    // contacts are the only external forces.
    let mut s = Scene::default();
    s.solids.as_mut().unwrap().amount = Amount::Count(60);
    s.solids.as_mut().unwrap().surface_energy = SurfaceEnergy::AdhesionNumber(6e-2);
    s.walls.as_mut().unwrap().top = TopWall::Reynolds(50.0);
    s.sph.sound_speed = SoundSpeed::MachFactor(10.0);
    let mut w = World::new(&s).unwrap();
    let p0 = momentum(&w);
    let mut scale: f64 = 0.0;
    for _ in 0..400 {
        w.step().unwrap();
        let p = &w.particles;
        scale = scale.max((0..p.len()).map(|i| (p.velocity[i] * p.mass[i]).length()).sum());
    }
    let change = momentum(&w) - p0;
    let j = w.wall_impulse();
    eprintln!("momentum change {change:?}, wall impulse {j:?}, Σ|m v| {scale:e}");
    assert!(j.length() > 1e-6 * scale, "the walls did work: {j:?}");
    assert!(
        (change - j).length() < 1e-11 * scale,
        "imbalance {:?}",
        change - j
    );
}

/// Two primaries at mid-channel, offset in y by less than a diameter, the upper one behind:
/// the steady shear carries the upper one onto the lower one.
fn two_primaries(adhesion: AdhesionModel) -> Scene {
    two_primaries_at(adhesion, 5.0, 6e-2)
}

/// The reference cell in steady Couette flow at `re` (c0 = 10 U) with the given primaries.
fn sheared(name: &str, re: f64, solids: Solids) -> Scene {
    Scene {
        name: name.into(),
        fluid: Some(Fluid {
            initial: InitialFlow::Couette,
            ..Fluid::default()
        }),
        walls: Some(Walls {
            layers: None,
            top: TopWall::Reynolds(re),
        }),
        solids: Some(solids),
        sph: Sph {
            sound_speed: SoundSpeed::MachFactor(10.0),
            ..Sph::default()
        },
        time: Time {
            end: End::Steps(u64::MAX),
            ..Time::default()
        },
        ..Scene::default()
    }
}

fn two_primaries_at(adhesion: AdhesionModel, re: f64, ad: f64) -> Scene {
    let u = re * 1e-3 / (1000.0 * H);
    let (ya, yb) = (0.5 * H + 2e-6, 0.5 * H - 2e-6);
    let z = 3.75e-5;
    let solids = Solids {
        amount: Amount::Count(2),
        adhesion,
        // Measured: at Re = 5 a JKR doublet holds from Ad = 6e-2 (at Re = 1.5 from 6e-3);
        // at Re = 50 it breaks even at Ad = 0.6 (see the note on the coupling issue).
        surface_energy: SurfaceEnergy::AdhesionNumber(ad),
        placement: Placement::Explicit(vec![
            Primary {
                position: [1.5e-5, ya, z],
                velocity: [u * ya / H, 0.0, 0.0],
            },
            Primary {
                position: [3.5e-5, yb, z],
                velocity: [u * yb / H, 0.0, 0.0],
            },
        ]),
        ..Solids::default()
    };
    sheared("pair-in-shear", re, solids)
}

/// Runs the pair for `t` seconds: (touched at some point, in contact at the end, x_upper − x_lower at the end).
fn carry(adhesion: AdhesionModel, t: f64) -> (bool, bool, f64) {
    let mut w = World::new(&two_primaries(adhesion)).unwrap();
    let (a, b) = (
        w.particles.indices_of(ParticleKind::Solid)[0],
        w.particles.indices_of(ParticleKind::Solid)[1],
    );
    let mut touched = false;
    while w.time() < t {
        w.step().unwrap();
        touched |= !w.dem.as_ref().unwrap().contact_pairs(&w.particles).is_empty();
    }
    let sep = w
        .derived
        .sim_box
        .separation(w.particles.position[b], w.particles.position[a]);
    let contact = !w.dem.as_ref().unwrap().contact_pairs(&w.particles).is_empty();
    eprintln!("{adhesion:?}: touched {touched}, in contact at the end {contact}, separation {sep:?} (|r| = {:.3} d)", sep.length() / D);
    (touched, contact, sep.x)
}

#[test]
fn two_primaries_carried_together_stick_with_adhesion_and_pass_without() {
    // Re = 5: relative speed γ̇ Δy = (U/H)·4 µm = 0.5 mm/s; they meet after ≈ 31 ms.
    let t = 0.08;
    let (touched, stuck, _) = carry(AdhesionModel::Jkr, t);
    assert!(touched && stuck, "with adhesion the pair must stick");
    let (touched, stuck, dx) = carry(AdhesionModel::Hertz, t);
    assert!(touched, "the shear must bring them into contact");
    assert!(!stuck, "without adhesion they must part again");
    assert!(
        dx > 0.0,
        "the upper primary overtakes the lower one (x_upper − x_lower = {dx:e})"
    );
}

#[test]
#[ignore]
fn explore_sticking() {
    for (re, ad) in [(5.0, 0.6), (5.0, 6e-2), (1.5, 6e-2), (1.5, 6e-3), (50.0, 6.0)] {
        let mut w = World::new(&two_primaries_at(AdhesionModel::Jkr, re, ad)).unwrap();
        let gdot = re * 1e-3 / (1000.0 * H) / H;
        let t = 10.0 * (2e-5 / (gdot * 4e-6));
        let mut touched = false;
        let mut first_touch = None;
        while w.time() < t {
            w.step().unwrap();
            let c = !w.dem.as_ref().unwrap().contact_pairs(&w.particles).is_empty();
            if c && !touched {
                first_touch = Some(w.time());
            }
            touched |= c;
        }
        let c = !w.dem.as_ref().unwrap().contact_pairs(&w.particles).is_empty();
        eprintln!("Re {re} Ad {ad}: touched {touched} at {first_touch:?}, contact at end ({t:.2e} s) {c}");
    }
}

#[test]
fn a_lone_primary_follows_the_shear_and_spins_at_half_the_shear_rate() {
    // Verification case 11: one neutrally buoyant primary, started at rest at y = 0.6 H in
    // steady Couette flow (Re = 5), relaxes to the local fluid velocity U y/H and spins at
    // ω_z = −γ̇/2 (the vorticity of simple shear is −γ̇).
    let re = 5.0;
    let u = re * 1e-3 / (1000.0 * H);
    let gdot = u / H;
    let y0 = 0.6 * H;
    let solids = Solids {
        amount: Amount::Count(1),
        placement: Placement::Explicit(vec![Primary {
            position: [3e-5, y0, 3e-5],
            velocity: [0.0; 3],
        }]),
        ..Solids::default()
    };
    let scene = sheared("lone-primary", re, solids);
    let mut w = World::new(&scene).unwrap();
    let s = w.particles.indices_of(ParticleKind::Solid)[0];
    let (mut sum_slip, mut sum_w, mut n) = (0.0, 0.0, 0.0);
    while w.time() < 0.02 {
        w.step().unwrap();
        if w.time() > 0.01 {
            let p = &w.particles;
            sum_slip += p.velocity[s].x - u * p.position[s].y / H;
            sum_w += p.angular_velocity[s].z;
            n += 1.0;
        }
    }
    let (slip, spin) = (sum_slip / n, sum_w / n);
    let y = w.particles.position[s].y;
    eprintln!(
        "lone primary at y = {:.3} H: velocity error {:.3e} m/s ({:.2} % of the local {:.3e}), spin {:.4e} rad/s vs −γ̇/2 = {:.4e} ({:.1} %)",
        y / H,
        slip,
        100.0 * slip / (u * y / H),
        u * y / H,
        spin,
        -gdot / 2.0,
        100.0 * (spin / (-gdot / 2.0) - 1.0)
    );
    assert!(slip.abs() < 0.05 * u * y / H, "velocity error {slip:e}");
    assert!(
        (spin / (-gdot / 2.0) - 1.0).abs() < 0.25,
        "spin {spin:e} vs {:e}",
        -gdot / 2.0
    );
}
