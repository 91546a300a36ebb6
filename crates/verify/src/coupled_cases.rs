//! Coupled cases 10–12 in the reference cell (model §1): momentum against the wall impulse, a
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
    spin.note = "A torque-free sphere in simple shear spins at half the vorticity, −γ̇/2. The \
                 deficit at the literal c0 = 1 m/s is close to the tolerance; δ-SPH density \
                 diffusion (sph.density_diffusion = 0.1, off by default) would add 6 % to it, \
                 its coefficient δ (h/2) c0 being about ν there."
        .into();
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
                    ..Primary::default()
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

/// How a doublet approaches: two primaries at mid-channel in steady shear, the upper one
/// `dy` above and `head_start` behind the lower one, so that the shear carries it onto it
/// (relative speed γ̇ dy).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Approach {
    /// Reynolds number of the cell.
    pub re: f64,
    /// Adhesion number.
    pub ad: f64,
    /// Sound speed setting.
    pub c0: SoundSpeed,
    /// y offset, m (below d = 6 µm for a collision course).
    pub dy: f64,
    /// x distance the upper one starts behind, m.
    pub head_start: f64,
    /// Simulated time, s.
    pub time: f64,
    /// The coupling.
    pub hydrodynamics: Hydrodynamics,
}

fn doublet(adhesion: AdhesionModel, ap: &Approach) -> Scene {
    let u = ap.re * 1e-3 / (1000.0 * H);
    let (ya, yb) = (0.5 * H + ap.dy / 2.0, 0.5 * H - ap.dy / 2.0);
    let (z, x) = (3.75e-5, 2.5e-5);
    let solids = Solids {
        amount: Amount::Count(2),
        adhesion,
        surface_energy: SurfaceEnergy::AdhesionNumber(ap.ad),
        placement: Placement::Explicit(vec![
            Primary {
                position: [x - ap.head_start / 2.0, ya, z],
                velocity: [u * ya / H, 0.0, 0.0],
                ..Primary::default()
            },
            Primary {
                position: [x + ap.head_start / 2.0, yb, z],
                velocity: [u * yb / H, 0.0, 0.0],
                ..Primary::default()
            },
        ]),
        ..Solids::default()
    };
    let mut scene = sheared("pair-in-shear", ap.re, solids, ap.c0);
    scene.coupling.hydrodynamics = Some(ap.hydrodynamics);
    scene
}

/// What a doublet run showed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Carried {
    /// The pair touched at some point.
    pub touched: bool,
    /// The pair is in contact at the end.
    pub in_contact: bool,
    /// x_upper − x_lower at the end, m (starts at −head_start).
    pub dx: f64,
    /// |r| / d at the end.
    pub distance: f64,
    /// The smallest |r| / d during the run.
    pub closest: f64,
    /// |y_upper − y_lower| / d at the closest approach (starts at dy/d).
    pub dy_at_closest: f64,
    /// Simulated time at the end, s.
    pub end_time: f64,
}

/// The separation (in diameters) beyond which a pair that touched counts as parted.
pub const PARTED: f64 = 1.5;

/// Runs a doublet on its approach with the given adhesion model for the approach's time.
pub fn carry(adhesion: AdhesionModel, ap: &Approach) -> Result<Carried, CaseError> {
    carry_until(adhesion, ap, false)
}

/// [`carry`]; with `until_parted` the run instead stops once the pair has touched and parted
/// more than [`PARTED`] d, or at twice the approach's time.
pub fn carry_until(adhesion: AdhesionModel, ap: &Approach, until_parted: bool) -> Result<Carried, CaseError> {
    let t = if until_parted { 2.0 * ap.time } else { ap.time };
    let mut w = World::new(&doublet(adhesion, ap))?;
    let solid = w.particles.indices_of(ParticleKind::Solid);
    let (a, b) = (solid[0], solid[1]);
    let in_contact = |w: &World| {
        w.dem
            .as_ref()
            .is_some_and(|d| !d.contact_pairs(&w.particles).is_empty())
    };
    let separation = |w: &World| {
        w.derived
            .sim_box
            .separation(w.particles.position[b], w.particles.position[a])
    };
    let mut touched = false;
    let (mut closest, mut dy_at_closest) = (f64::INFINITY, f64::NAN);
    while w.time() < t {
        w.step()?;
        touched |= in_contact(&w);
        let r = separation(&w);
        if r.length() / D < closest {
            closest = r.length() / D;
            dy_at_closest = r.y.abs() / D;
        }
        if until_parted && touched && r.length() / D > PARTED && !in_contact(&w) {
            break;
        }
    }
    let sep = separation(&w);
    Ok(Carried {
        touched,
        in_contact: in_contact(&w),
        dx: sep.x,
        distance: sep.length() / D,
        closest,
        dy_at_closest,
        end_time: w.time(),
    })
}

/// Case 12: the doublet sticks with JKR adhesion (Ad = 6e-2) and passes with Hertz.
pub(crate) fn doublet_case(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let mut c = Case::new(
        "12",
        "Two primaries carried together: stick with adhesion, pass without",
        "checks only (Re = 5, Ad = 6e-2)",
        "-",
        0.0,
    );
    c.note = "With the boundary-particle coupling, measured on the coupling issue: at Re = 5 a JKR \
              doublet holds from Ad = 6e-2, at Re = 1.5 from 6e-3; at Re = 50 it breaks even at \
              Ad = 0.6. With the Stokes coupling the squeeze film turns aside the 4 µm approach \
              (closest 1.05 d, no contact: collisions need a smaller offset, case 22), so its \
              pairs start 1 µm apart across the flow."
        .into();
    let base = Approach {
        re: 5.0,
        ad: 6e-2,
        c0: SoundSpeed::MachFactor(10.0),
        dy: 1e-6,
        head_start: 8e-6,
        // The relative speed γ̇ dy = 1.25e-4 m/s covers the head start in 64 ms.
        time: 0.2,
        hydrodynamics: Hydrodynamics::Stokes,
    };
    let boundary = Approach {
        dy: 4e-6,
        head_start: 2e-5,
        time: 0.08,
        hydrodynamics: Hydrodynamics::BoundaryParticles,
        ..base
    };
    let mut approaches = vec![(base, "Stokes, c0 = 10 U, Δy = 1 µm")];
    if mode == Mode::Full {
        approaches.push((
            Approach {
                c0: SoundSpeed::Fixed(1.0),
                ..base
            },
            "Stokes, c0 = 1 m/s, Δy = 1 µm",
        ));
        approaches.push((boundary, "boundary particles, c0 = 10 U, Δy = 4 µm"));
        // At the literal c0 the approach deflects the pair apart in y (below), so the collision
        // course needs a smaller offset; a shorter head start keeps the run short.
        approaches.push((
            Approach {
                c0: SoundSpeed::Fixed(1.0),
                dy: 2e-6,
                head_start: 1e-5,
                // Half the relative speed of the 4 µm approach: meeting after ≈ 40 ms, rolling
                // over each other for as long again before they part. A closer encounter can
                // swap the pair across the centre line (the upper primary ends below and
                // behind), which takes longer: measured at 0.506 d offset, in contact at 0.16 s
                // and 4.8 d apart at 0.24 s. The JKR pair must hold for this window; the Hertz
                // pair runs until it has parted (at most twice the window), since in a fixed
                // window a parted pair can meet again across the periodic x boundary.
                time: 0.24,
                ..boundary
            },
            "boundary particles, c0 = 1 m/s (reference), Δy = 2 µm",
        ));
    }
    for (ap, label) in approaches {
        // With Hertz the run stops once the pair has parted (or at twice the JKR window): at
        // a fixed end time a pair that parted can be in a second encounter across the
        // periodic x boundary, and where round-off puts it then varies (measured at the
        // reference c0 at 0.24 s: 6.78 d apart with the AVX-512 lanes, 2.88 d with the scalar
        // loop, 1.01 d with the AVX2 lanes, which parted to 1.5 d at 0.054 s).
        let ((jkr, hertz), s) = timed(|| -> (Result<_, CaseError>, Result<_, CaseError>) {
            (
                carry(AdhesionModel::Jkr, &ap),
                carry_until(AdhesionModel::Hertz, &ap, true),
            )
        });
        let (j, h) = (jkr?, hertz?);
        c.checks.push((
            format!(
                "{label}: with JKR the pair touches and stays in contact (|r| = {:.3} d at the end; closest {:.3} d with |Δy| = {:.3} d)",
                j.distance, j.closest, j.dy_at_closest
            ),
            j.touched && j.in_contact,
        ));
        c.checks.push((
            format!(
                "{label}: with Hertz the pair touches and parts again, more than {PARTED} d apart within {:.2} s (|r| = {:.2} d, x_upper − x_lower = {:.2e} m at t = {:.3} s; closest {:.3} d with |Δy| = {:.3} d)",
                2.0 * ap.time, h.distance, h.dx, h.end_time, h.closest, h.dy_at_closest
            ),
            h.touched && !h.in_contact && h.distance > PARTED,
        ));
        c.note.push_str(&format!(" Both runs at {label}: {s:.1} s."));
    }
    if mode == Mode::Full {
        // The finding: the same approach as the boundary particles' cheap rung, at the
        // literal c0.
        let ap = Approach {
            c0: SoundSpeed::Fixed(1.0),
            ..boundary
        };
        let j = carry(AdhesionModel::Jkr, &ap)?;
        c.note.push_str(&format!(
            " Finding: at c0 = 1 m/s the Δy = 4 µm approach of the cheap rung does not collide: the pair is pushed apart \
             to |Δy| = {:.3} d at its closest ({:.3} d) and passes (touched: {}). At c0 = 10 U the same approach narrows to \
             |Δy| ≈ 0.59 d. The deflection is a fluid-mediated interaction at the kernel scale h = 26 µm ≫ d, whose strength \
             depends on c0: it sets how often primaries meet, so n* maps at the literal and at the reduced c0 can differ.",
            j.dy_at_closest, j.closest, j.touched
        ));
    }
    Ok(vec![c])
}
