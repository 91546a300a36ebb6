//! Coupled cases 10–12 in the reference cell (spec §1): momentum against the wall impulse, a
//! lone primary in Couette flow, and a doublet carried together by the shear.
//!
//! The ladder here is the sound speed: the cheap rung uses c0 = 10 U (Ma = 0.1), the full
//! report adds the literal reference setting c0 = 1 m/s (the LAMMPS cell's).

use floc_core::scene::*;
use floc_core::{DVec3, ParticleKind, Scene};
use floc_coupling::World;

use crate::{timed, Case, CaseError, Mode, Rung};

const D: f64 = 6e-6;
const H: f64 = 2e-4;

fn sound_speeds(mode: Mode) -> Vec<(SoundSpeed, &'static str)> {
    match mode {
        Mode::Quick => vec![(SoundSpeed::MachFactor(10.0), "c0 = 10 U")],
        Mode::Full => vec![
            (SoundSpeed::MachFactor(10.0), "c0 = 10 U"),
            (SoundSpeed::Fixed(1.0), "c0 = 1 m/s (reference)"),
        ],
    }
}

fn momentum(w: &World) -> DVec3 {
    let p = &w.particles;
    (0..p.len())
        .filter(|&i| p.kind[i] != ParticleKind::Wall)
        .map(|i| p.velocity[i] * p.mass[i])
        .sum()
}

/// The reference cell in steady Couette flow at `re` with the given primaries and c0.
pub(crate) fn sheared(name: &str, re: f64, solids: Solids, c0: SoundSpeed) -> Scene {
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
            sound_speed: c0,
            ..Sph::default()
        },
        time: Time {
            end: End::Steps(u64::MAX),
            ..Time::default()
        },
        ..Scene::default()
    }
}

/// Case 10: the reference cell with 60 sticky primaries (Ad = 6e-2) at Re = 50, 400 steps:
/// the momentum change of fluid + solids against the impulse of the wall forces.
pub(crate) fn momentum_case(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let mut c = Case::new(
        "10",
        "Momentum of fluid + solids against the wall impulse",
        "|Δp − J_walls| / max_t Σ|m v| over 400 steps",
        "-",
        1e-11,
    );
    c.note = "Every internal pair force (SPH, coupling, DEM) is applied equal and opposite, so \
              the balance holds to round-off at any resolution: no order."
        .into();
    for (c0, label) in sound_speeds(mode) {
        let (r, s) = timed(|| -> Result<(f64, f64), CaseError> {
            let mut scene = Scene::default();
            if let Some(so) = scene.solids.as_mut() {
                so.amount = Amount::Count(60);
                so.surface_energy = SurfaceEnergy::AdhesionNumber(6e-2);
            }
            if let Some(wa) = scene.walls.as_mut() {
                wa.top = TopWall::Reynolds(50.0);
            }
            scene.sph.sound_speed = c0;
            let mut w = World::new(&scene)?;
            let p0 = momentum(&w);
            let mut scale: f64 = 0.0;
            for _ in 0..400 {
                w.step()?;
                let p = &w.particles;
                scale = scale.max((0..p.len()).map(|i| (p.velocity[i] * p.mass[i]).length()).sum());
            }
            let j = w.wall_impulse();
            Ok(((momentum(&w) - p0 - j).length() / scale, j.length() / scale))
        });
        let (err, j) = r?;
        c.checks.push((
            format!("the walls did work ({label}): |J|/Σ|m v| = {j:.2e}"),
            j > 1e-6,
        ));
        c.rungs.push(Rung {
            setting: label.into(),
            param: 1.0,
            error: err,
            seconds: s,
            detail: format!("|J| / Σ|m v| = {j:.2e}"),
        });
    }
    Ok(vec![c])
}

/// Case 11: one neutrally buoyant primary, started at rest at y = 0.6 H in steady Couette
/// flow at Re = 5, averaged over 10–20 ms: its slip against U y/H, its spin against −γ̇/2.
pub(crate) fn lone_primary_cases(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let mut vel = Case::new(
        "11a",
        "Lone primary in Couette flow: velocity",
        "|u_p − U y_p/H| / (U y_p/H), averaged over 10–20 ms",
        "-",
        0.05,
    );
    vel.note = "At the reference resolution (Δx = 1.11e-5 m, h = 2.6e-5 m ≫ d = 6 µm the primary \
                is one boundary particle of the SPH sums); the ladder is the sound speed."
        .into();
    let mut spin = Case::new(
        "11b",
        "Lone primary in Couette flow: spin",
        "|ω_z / (−γ̇/2) − 1|, averaged over 10–20 ms",
        "-",
        0.05,
    );
    spin.note = "A torque-free sphere in simple shear spins at half the vorticity, −γ̇/2.".into();
    let re = 5.0;
    let u = re * 1e-3 / (1000.0 * H);
    let gdot = u / H;
    for (c0, label) in sound_speeds(mode) {
        let (r, s) = timed(|| -> Result<(f64, f64, f64), CaseError> {
            let solids = Solids {
                amount: Amount::Count(1),
                placement: Placement::Explicit(vec![Primary {
                    position: [3e-5, 0.6 * H, 3e-5],
                    velocity: [0.0; 3],
                }]),
                ..Solids::default()
            };
            let mut w = World::new(&sheared("lone-primary", re, solids, c0))?;
            let s = w.particles.indices_of(ParticleKind::Solid)[0];
            let (mut sum_slip, mut sum_w, mut n) = (0.0, 0.0, 0.0);
            while w.time() < 0.02 {
                w.step()?;
                if w.time() > 0.01 {
                    let p = &w.particles;
                    sum_slip += p.velocity[s].x - u * p.position[s].y / H;
                    sum_w += p.angular_velocity[s].z;
                    n += 1.0;
                }
            }
            Ok((sum_slip / n, sum_w / n, w.particles.position[s].y))
        });
        let (slip, omega, y) = r?;
        let local = u * y / H;
        vel.rungs.push(Rung {
            setting: label.into(),
            param: 1.0,
            error: (slip / local).abs(),
            seconds: s,
            detail: format!(
                "slip {slip:.2e} m/s at y = {:.3} H (local {local:.3e} m/s)",
                y / H
            ),
        });
        spin.rungs.push(Rung {
            setting: label.into(),
            param: 1.0,
            error: (omega / (-gdot / 2.0) - 1.0).abs(),
            seconds: s,
            detail: format!("ω_z = {omega:.3} rad/s, −γ̇/2 = {:.3} rad/s", -gdot / 2.0),
        });
    }
    Ok(vec![vel, spin])
}

/// Two primaries at mid-channel in steady shear at Re = 5, offset in y by 4 µm (< d), the
/// upper one behind: the shear carries it onto the lower one within ≈ 31 ms.
fn doublet(adhesion: AdhesionModel, re: f64, ad: f64, c0: SoundSpeed) -> Scene {
    let u = re * 1e-3 / (1000.0 * H);
    let (ya, yb) = (0.5 * H + 2e-6, 0.5 * H - 2e-6);
    let z = 3.75e-5;
    let solids = Solids {
        amount: Amount::Count(2),
        adhesion,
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
    sheared("pair-in-shear", re, solids, c0)
}

/// The doublet of case 12 at Reynolds number `re` and adhesion number `ad`, run for `t`
/// seconds: (touched at some point, in contact at the end, x_upper − x_lower at the end,
/// |r| / d at the end).
pub fn carry(
    adhesion: AdhesionModel,
    re: f64,
    ad: f64,
    c0: SoundSpeed,
    t: f64,
) -> Result<(bool, bool, f64, f64), CaseError> {
    let mut w = World::new(&doublet(adhesion, re, ad, c0))?;
    let solid = w.particles.indices_of(ParticleKind::Solid);
    let (a, b) = (solid[0], solid[1]);
    let in_contact = |w: &World| {
        w.dem
            .as_ref()
            .is_some_and(|d| !d.contact_pairs(&w.particles).is_empty())
    };
    let mut touched = false;
    while w.time() < t {
        w.step()?;
        touched |= in_contact(&w);
    }
    let sep = w
        .derived
        .sim_box
        .separation(w.particles.position[b], w.particles.position[a]);
    Ok((touched, in_contact(&w), sep.x, sep.length() / D))
}

/// Case 12: the doublet sticks with JKR adhesion (Ad = 6e-2) and passes with Hertz.
pub(crate) fn doublet_case(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let mut c = Case::new(
        "12",
        "Two primaries carried together: stick with adhesion, pass without",
        "checks only (Re = 5, Ad = 6e-2, 80 ms)",
        "-",
        0.0,
    );
    c.note = "Measured on the coupling issue: at Re = 5 a JKR doublet holds from Ad = 6e-2, at \
              Re = 1.5 from 6e-3; at Re = 50 it breaks even at Ad = 0.6."
        .into();
    for (c0, label) in sound_speeds(mode) {
        let ((jkr, hertz), s) = timed(|| -> (Result<_, CaseError>, Result<_, CaseError>) {
            (
                carry(AdhesionModel::Jkr, 5.0, 6e-2, c0, 0.08),
                carry(AdhesionModel::Hertz, 5.0, 6e-2, c0, 0.08),
            )
        });
        let (jt, js, _, jr) = jkr?;
        let (ht, hs, hdx, hr) = hertz?;
        c.checks.push((
            format!("{label}: with JKR the pair touches and stays in contact (|r| = {jr:.3} d at the end)"),
            jt && js,
        ));
        c.checks.push((
            format!("{label}: with Hertz the pair touches, parts and the upper one overtakes (|r| = {hr:.2} d, Δx = {hdx:.2e} m)"),
            ht && !hs && hdx > 0.0,
        ));
        c.note.push_str(&format!(" Both runs at {label}: {s:.1} s."));
    }
    Ok(vec![c])
}
