//! Cases 17–22: the liquid's force on a primary (model §5), for both hydrodynamic models on
//! the same setups. `coupling.hydrodynamics: Stokes` (floc's settings) is held to each
//! tolerance; `BoundaryParticles` (the reference study's coupling) is run beside it and
//! reported (`-ref` cases), not held.
//!
//! The primaries are those of the reference cell (d = 6 µm, ρp = 1 000 kg/m³) in its liquid
//! (water) and box, where on every cell of the study's grid the particle Reynolds number
//! γ̇a²/ν is at most 0.034: the flow around a primary is Stokes flow, and each reference is
//! a Stokes-flow result (for the Stokes model's own laws where the model departs from the
//! full two-sphere hydrodynamics, stated case by case).

use floc_core::scene::*;
use floc_core::{DVec3, ParticleKind, Scene};
use floc_coupling::World;
use floc_sph::{linear_velocity_fit, Kernel as _, LinearFit, Lucy};
use std::f64::consts::PI;

use crate::{exact, timed, Case, CaseError, Mode, Rung};

const A: f64 = 3e-6;
const D: f64 = 6e-6;
const H: f64 = 2e-4;
const L: f64 = 7.5e-5;
const MU: f64 = 1e-3;
const RHO: f64 = 1000.0;

fn primary_mass() -> f64 {
    RHO * 4.0 / 3.0 * PI * A.powi(3)
}

/// The Stokes drag coefficient 6πμa of a primary, N·s/m.
fn zeta() -> f64 {
    6.0 * PI * MU * A
}

fn wall_speed(re: f64) -> f64 {
    re * MU / (RHO * H)
}

/// The two models, each with the suffix of its case ids and whether it is held.
fn models(mode: Mode) -> Vec<(Hydrodynamics, &'static str)> {
    match mode {
        // CI holds the model floc uses; the reference coupling is reported in the full run.
        Mode::Quick => vec![(Hydrodynamics::Stokes, "")],
        Mode::Full => vec![
            (Hydrodynamics::Stokes, ""),
            (Hydrodynamics::BoundaryParticles, "-ref"),
        ],
    }
}

/// A case for `model`: the held one, or its reported twin (`-ref`).
fn case_for(model: Hydrodynamics, suffix: &str, id: &str, title: &str, metric: &str, tolerance: f64) -> Case {
    let mut c = Case::new(&format!("{id}{suffix}"), title, metric, "-", tolerance);
    if model == Hydrodynamics::BoundaryParticles {
        c.title = format!("{title} — the reference study's coupling (BoundaryParticles)");
        c.reported_only = true;
    } else {
        c.title = format!("{title} — Stokes coupling");
    }
    c
}

/// The reference cell with the `primaries` placed, its liquid at rest between still walls
/// (`re` = 0) or in steady Couette flow at `re`, with sound speed `c0`, the model `model`
/// and JKR adhesion of number `ad`.
fn cell(model: Hydrodynamics, re: f64, c0: SoundSpeed, primaries: Vec<Primary>, ad: f64) -> Scene {
    let mut s = Scene {
        name: "hydrodynamics".into(),
        ..Scene::default()
    };
    s.coupling.hydrodynamics = Some(model);
    s.sph.sound_speed = c0;
    let (f, w) = (s.fluid.as_mut().unwrap(), s.walls.as_mut().unwrap());
    if re > 0.0 {
        f.initial = InitialFlow::Couette;
        w.top = TopWall::Reynolds(re);
    } else {
        w.top = TopWall::AtRest;
    }
    let so = s.solids.as_mut().unwrap();
    so.amount = Amount::Count(primaries.len() as u32);
    so.placement = Placement::Explicit(primaries);
    so.surface_energy = SurfaceEnergy::AdhesionNumber(ad);
    s.time.end = End::Steps(u64::MAX);
    s
}

/// The liquid's force and torque on primary `k` (of the solids) over the last step, N and
/// N·m: the Stokes drag's impulses over the step, or the SPH force and torque of the
/// boundary particle.
fn liquid_force(w: &World, k: usize) -> (DVec3, DVec3) {
    let dem = w.dem.as_ref().expect("primaries");
    match &dem.stokes {
        Some(st) => (st.last_impulse[k].0 / w.dt(), st.last_impulse[k].1 / w.dt()),
        None => {
            let sph = w.sph.as_ref().expect("a liquid");
            let i = dem.solids[k];
            (sph.force[i], sph.torque().get(i).copied().unwrap_or_default())
        }
    }
}

/// The fluid's velocity at `x` by the linear fit of the fluid particles within the support
/// (what either model's primary would see there, before any correction).
fn liquid_at(w: &World, x: DVec3) -> LinearFit {
    let h = w.derived.support.expect("a liquid");
    let kernel = Lucy::new(h);
    let (p, b) = (&w.particles, &w.derived.sim_box);
    let near = (0..p.len())
        .filter(|&j| p.kind[j] == ParticleKind::Fluid)
        .filter_map(|j| {
            let r = b.separation(x, p.position[j]);
            (r.length() < h).then(|| {
                (
                    r,
                    p.velocity[j],
                    p.mass[j] / p.density[j] * kernel.value(r.length()),
                )
            })
        })
        .collect::<Vec<_>>();
    linear_velocity_fit(near.into_iter(), h).unwrap_or_default()
}

fn c0_label(c0: SoundSpeed) -> String {
    match c0 {
        SoundSpeed::MachFactor(k) => format!("c0 = {k} U"),
        SoundSpeed::Fixed(c) => format!("c0 = {c} m/s"),
    }
}

/// Case 17a: a lone primary relaxing to the liquid's velocity, τ = m/(6πμa).
fn relaxing(mode: Mode, model: Hydrodynamics, suffix: &str) -> Result<Case, CaseError> {
    let mut c = case_for(
        model,
        suffix,
        "17a",
        "Drag on a lone primary: velocity relaxation",
        "|τ/τ_Stokes − 1|, τ = ∫(u − v) dt / (u − v0) from the lag of its displacement",
        0.1,
    );
    c.note = "τ_Stokes = m/(6πμa) = 2.0e-6 s. At rest the primary starts at 1 mm/s; in steady Couette \
              flow it starts at rest at y = 0.6 H. τ is the lag of its displacement behind the liquid \
              as it was before the primary moved it (the linear fit of the fluid velocities around \
              it at the start) over the initial slip, ∫(u − v) dt/(u − v0), run until its velocity \
              changes by less than 1e-4 of the slip in a step: for an exponential relaxation, τ. \
              The model's drag is quasi-steady: it leaves out the added mass (half the displaced \
              liquid's, which would make the relaxation 1.5 τ for a neutrally buoyant sphere) and \
              the Basset history force, both of which act only over the first microseconds of a \
              change, at the primaries' Stokes numbers (≤ 0.0075 on the study's grid)."
        .into();
    let mut rungs: Vec<(f64, SoundSpeed)> = vec![(0.0, SoundSpeed::Fixed(1.0))];
    match mode {
        Mode::Quick => rungs.push((15.0, SoundSpeed::MachFactor(10.0))),
        Mode::Full => {
            rungs.push((0.0, SoundSpeed::Fixed(0.75)));
            for re in [1.5, 15.0, 150.0] {
                rungs.push((re, SoundSpeed::MachFactor(10.0)));
                rungs.push((re, SoundSpeed::Fixed(1.0)));
            }
        }
    }
    let tau_ref = primary_mass() / zeta();
    for (re, c0) in rungs {
        let (r, s) = timed(|| -> Result<(f64, f64, usize), CaseError> {
            let y = 0.6 * H;
            let v0 = if re > 0.0 { 0.0 } else { 1e-3 };
            let p = Primary {
                position: [3e-5, y, 3e-5],
                velocity: [v0, 0.0, 0.0],
                ..Primary::default()
            };
            let mut w = World::new(&cell(model, re, c0, vec![p], 6e-4))?;
            let i = w.particles.indices_of(ParticleKind::Solid)[0];
            let x0 = w.particles.position[i].x;
            let u = liquid_at(&w, w.particles.position[i]).velocity.x;
            let mut steps = 0;
            loop {
                let before = w.particles.velocity[i].x;
                w.step()?;
                steps += 1;
                let v = w.particles.velocity[i].x;
                if ((v - before) / (u - v0)).abs() < 1e-4 || steps > 100_000 {
                    let dx = w.particles.position[i].x - x0;
                    // Unwrap a crossing of the periodic x.
                    let dx = dx - (dx / L).round() * L;
                    let lag = u * w.time() - dx;
                    return Ok((lag / (u - v0), w.time(), steps));
                }
            }
        });
        let (tau, t, steps) = r?;
        let liquid = if re > 0.0 {
            format!("Couette Re = {re}")
        } else {
            "liquid at rest".into()
        };
        c.rungs.push(Rung {
            setting: format!("{liquid}, {}", c0_label(c0)),
            param: 1.0,
            error: (tau / tau_ref - 1.0).abs(),
            seconds: s,
            detail: format!(
                "τ = {tau:.3e} s ({:.3} τ_Stokes) over {steps} steps ({t:.2e} s)",
                tau / tau_ref
            ),
        });
    }
    Ok(c)
}

/// Case 17b: a primary towed at constant force, or held in the Couette flow: its velocity
/// (the drag on it) against Stokes's with the box's corrections.
fn towed(mode: Mode, model: Hydrodynamics, suffix: &str) -> Result<Case, CaseError> {
    let mut c = case_for(
        model,
        suffix,
        "17b",
        "Drag on a lone primary: towed at constant force, and held in shear",
        "|v/v_ref − 1| of the primary's mean velocity (held: of the drag on it) over the run's last quarter",
        0.1,
    );
    c.note = format!(
        "A force F = 6πμa × 0.1 mm/s tows the primary. In a periodic cube of edge L (no walls, the \
         liquid given the opposite force per unit mass so that it stays at rest on average) the \
         reference is Hasimoto's: v = F K/(6πμa), K = 1 − 1.7601 φ^(1/3) + φ − 1.5593 φ² (0.8868 at \
         L = 75 µm). In the channel, towed along x at mid-height (liquid at rest) or along z across \
         the Couette flow at Re 15, v = F [1/(6πμa) + H/(4μL²) + C/(μL)]: the sheet of towed \
         primaries drives a mean flow between the walls (exact, the second term: half the Stokes \
         velocity in the reference cell) and has periodic images, C = {:.5} (computed by lattice sum \
         against the Fourier integral, exact.rs). Held at mid-height in Couette flow at Re 15, the \
         drag is U/2 over the same mobility.",
        exact::SHEET_IMAGE_COEFFICIENT
    );
    // (edge, kernel, support over the requested spacing)
    let cubes: &[(f64, Kernel, f64)] = match mode {
        Mode::Quick => &[(7.5e-5, Kernel::Lucy, 2.6 / 1.11)],
        Mode::Full => &[
            (7.5e-5, Kernel::Lucy, 2.6 / 1.11),
            (1.5e-4, Kernel::Lucy, 2.6 / 1.11),
            (1.5e-4, Kernel::Lucy, 3.0),
            (7.5e-5, Kernel::WendlandC2, 2.6 / 1.11),
        ],
    };
    let f = zeta() * 1e-4;
    for &(l, kernel, ratio) in cubes {
        let (r, s) = timed(|| -> Result<(f64, f64), CaseError> {
            let p = Primary {
                position: [0.4 * l, 0.5 * l, 0.45 * l],
                force: [f, 0.0, 0.0],
                ..Primary::default()
            };
            let mut scene = cell(model, 0.0, SoundSpeed::Fixed(1.0), vec![p], 6e-4);
            scene.sph.kernel = kernel;
            scene.sph.support = Support::Ratio(ratio);
            scene.domain.size = [l; 3];
            scene.domain.periodic = [true; 3];
            scene.walls = None;
            let probe = World::new(&scene)?;
            let fluid = probe.particles.indices_of(ParticleKind::Fluid);
            let m_fluid: f64 = fluid.iter().map(|&j| probe.particles.mass[j]).sum();
            scene.fluid.as_mut().unwrap().body_force = [-f / m_fluid, 0.0, 0.0];
            let mut w = World::new(&scene)?;
            let i = w.particles.indices_of(ParticleKind::Solid)[0];
            let end = 3e-3 * (l / 7.5e-5).powi(2).max(1.0);
            let (mut sum, mut n) = (0.0, 0.0);
            while w.time() < end {
                w.step()?;
                if w.time() > 0.75 * end {
                    let p = &w.particles;
                    let mean: f64 = fluid.iter().map(|&j| p.velocity[j].x * p.mass[j]).sum::<f64>() / m_fluid;
                    sum += p.velocity[i].x - mean;
                    n += 1.0;
                }
            }
            let phi = 4.0 / 3.0 * PI * A.powi(3) / l.powi(3);
            Ok((sum / n, f * exact::hasimoto_factor(phi) / zeta()))
        });
        let (v, v_ref) = r?;
        c.rungs.push(Rung {
            setting: format!(
                "periodic cube L = {:.0} µm, {kernel:?}, h = {:.2} Δx",
                l * 1e6,
                ratio * 1.11e-5 / (l / (l / 1.11e-5).round())
            ),
            param: l,
            error: (v / v_ref - 1.0).abs(),
            seconds: s,
            detail: format!(
                "v = {v:.4e} m/s, Hasimoto {v_ref:.4e} m/s (Stokes alone {:.4e})",
                f / zeta()
            ),
        });
    }
    if mode == Mode::Full {
        let mobility = exact::towed_in_channel_mobility(MU, A, H, L);
        // (label, Re, towed along, held)
        let channel: [(&str, f64, usize, bool); 3] = [
            ("channel at rest, towed along x at H/2", 0.0, 0, false),
            (
                "channel in Couette flow at Re 15 (c0 = 10 U), towed along z at H/2",
                15.0,
                2,
                false,
            ),
            (
                "channel in Couette flow at Re 15 (c0 = 10 U), held at H/2",
                15.0,
                0,
                true,
            ),
        ];
        for (label, re, axis, held) in channel {
            let (r, s) = timed(|| -> Result<(f64, f64), CaseError> {
                let mut force = [0.0; 3];
                if !held {
                    force[axis] = f;
                }
                let p = Primary {
                    position: [3.75e-5, 0.5 * H, 3.75e-5],
                    force,
                    held,
                    ..Primary::default()
                };
                let c0 = if re > 0.0 {
                    SoundSpeed::MachFactor(10.0)
                } else {
                    SoundSpeed::Fixed(1.0)
                };
                let mut w = World::new(&cell(model, re, c0, vec![p], 6e-4))?;
                let i = w.particles.indices_of(ParticleKind::Solid)[0];
                // Five times the slowest viscous mode of the channel, H²/(π²ν).
                let end = 5.0 * H * H / (PI * PI * MU / RHO);
                let (mut sum, mut n) = (0.0, 0.0);
                while w.time() < end {
                    w.step()?;
                    if w.time() > 0.75 * end {
                        sum += match held {
                            true => liquid_force(&w, 0).0[axis],
                            false => w.particles.velocity[i][axis],
                        };
                        n += 1.0;
                    }
                }
                let want = match held {
                    true => 0.5 * wall_speed(re) / mobility,
                    false => f * mobility,
                };
                Ok((sum / n, want))
            });
            let (v, want) = r?;
            c.rungs.push(Rung {
                setting: label.into(),
                param: 1.0,
                error: (v / want - 1.0).abs(),
                seconds: s,
                detail: match held {
                    true => format!(
                        "drag {v:.4e} N, reference {want:.4e} N (Stokes in the undisturbed flow {:.4e} N)",
                        zeta() * 0.5 * wall_speed(re)
                    ),
                    false => format!(
                        "v = {v:.4e} m/s, reference {want:.4e} m/s (Stokes alone {:.4e})",
                        f / zeta()
                    ),
                },
            });
        }
    }
    Ok(c)
}

/// Case 18: the torque on a primary held from turning (and moving) in shear, 8πμa³ γ̇/2.
fn torque(mode: Mode, model: Hydrodynamics, suffix: &str) -> Result<Case, CaseError> {
    let mut c = case_for(
        model,
        suffix,
        "18",
        "Torque on a primary held in shear",
        "|T_z / (−8πμa³ γ̇/2) − 1|, averaged over the second strain",
        0.1,
    );
    c.note = "Held at mid-height in steady Couette flow (`held: true`: it neither moves nor turns), \
              a sphere feels the torque 8πμa³ (ω/2 − Ω) = −8πμa³ γ̇/2 ẑ of the liquid's vorticity; its \
              own rotation being held, its reaction on the liquid is a steady couple."
        .into();
    let rungs: Vec<(f64, SoundSpeed)> = match mode {
        Mode::Quick => vec![(15.0, SoundSpeed::MachFactor(10.0))],
        Mode::Full => [1.5, 15.0, 150.0]
            .iter()
            .flat_map(|&re| [(re, SoundSpeed::MachFactor(10.0)), (re, SoundSpeed::Fixed(1.0))])
            .collect(),
    };
    for (re, c0) in rungs {
        let (r, s) = timed(|| -> Result<f64, CaseError> {
            let p = Primary {
                position: [3.75e-5, 0.5 * H, 3.75e-5],
                held: true,
                ..Primary::default()
            };
            let mut w = World::new(&cell(model, re, c0, vec![p], 6e-4))?;
            let gdot = wall_speed(re) / H;
            let (mut sum, mut n) = (0.0, 0.0);
            while w.time() * gdot < 2.0 {
                w.step()?;
                if w.time() * gdot > 1.0 {
                    sum += liquid_force(&w, 0).1.z;
                    n += 1.0;
                }
            }
            Ok(sum / n / (-8.0 * PI * MU * A.powi(3) * gdot / 2.0))
        });
        let ratio = r?;
        c.rungs.push(Rung {
            setting: format!("Re = {re}, {}", c0_label(c0)),
            param: 1.0,
            error: (ratio - 1.0).abs(),
            seconds: s,
            detail: format!("T/T_Stokes = {ratio:.4}"),
        });
    }
    Ok(c)
}

/// What a bonded doublet in shear did: its revolutions' periods γ̇T and its largest tension
/// over 3πμa²γ̇.
struct Doublet {
    periods: Vec<f64>,
    tension: f64,
    broke: bool,
}

/// Two primaries in contact at mid-height in steady Couette flow at `re`, their axis at
/// `angle` to the flow in the plane of shear, JKR of adhesion number `ad`, run for `strains`
/// strains.
fn run_doublet(
    model: Hydrodynamics,
    (re, c0): (f64, SoundSpeed),
    ad: f64,
    angle: f64,
    strains: f64,
) -> Result<Doublet, CaseError> {
    let c = [3.75e-5, 0.5 * H, 3.75e-5];
    let u = wall_speed(re);
    let p = |sign: f64| {
        let (x, y) = (c[0] + sign * A * angle.cos(), c[1] + sign * A * angle.sin());
        Primary {
            position: [x, y, c[2]],
            velocity: [u * y / H, 0.0, 0.0],
            ..Primary::default()
        }
    };
    let mut w = World::new(&cell(model, re, c0, vec![p(-1.0), p(1.0)], ad))?;
    let s = w.particles.indices_of(ParticleKind::Solid);
    let b = w.derived.sim_box;
    let gdot = u / H;
    let (mut angle, mut last) = (0.0f64, 0.0f64);
    let mut half_turns = Vec::new();
    let mut tension: f64 = 0.0;
    while w.time() * gdot < strains {
        w.step()?;
        let p = &w.particles;
        let r = b.separation(p.position[s[0]], p.position[s[1]]);
        let phi = r.y.atan2(r.x);
        let step = (phi - last + PI).rem_euclid(2.0 * PI) - PI;
        let before = (angle / PI).floor();
        angle += step;
        last = phi;
        if (angle / PI).floor() != before {
            half_turns.push(w.time());
        }
        // The tension: half the difference of the liquid's forces along the axis (inertia is
        // negligible at the primaries' Stokes numbers, so the contact carries it).
        // After the first two strains: the JKR contact's snap into its equilibrium and the
        // start of the rotation are over.
        if w.time() * gdot > 2.0 {
            let n = r / r.length();
            let f = liquid_force(&w, 1).0 - liquid_force(&w, 0).0;
            tension = tension.max(0.5 * f.dot(n));
        }
    }
    let broke = w.dem.as_ref().unwrap().contact_pairs(&w.particles).is_empty();
    let periods = half_turns.windows(3).map(|t| (t[2] - t[0]) * gdot).collect();
    Ok(Doublet {
        periods,
        tension: tension / exact::free_draining_doublet_tension(MU, A, gdot),
        broke,
    })
}

/// Case 19: a bonded doublet in shear, its revolution and its tension.
fn doublet(mode: Mode, model: Hydrodynamics, suffix: &str) -> Result<Vec<Case>, CaseError> {
    let mut period = case_for(
        model,
        suffix,
        "19a",
        "A bonded doublet in shear: its period of revolution",
        "|γ̇T / 13.908 − 1|, the mean over the revolutions run",
        0.15,
    );
    period.note = "Two touching primaries held by JKR adhesion (Ad = 6e-2, never broken at these \
                   shear rates), started along the flow at mid-height. The Stokes model acts on each \
                   sphere alone (free draining: no hydrodynamic interaction between them); then the \
                   torque balance of the rigid doublet, with each sphere's rotational drag, gives \
                   dφ/dt = −γ̇ (3 sin²φ + 2)/7 and γ̇T = 14π/√10 = 13.908 per revolution, against \
                   Jeffery's 15.6 with the interactions: the model turns the doublet 11 % fast."
        .into();
    let mut tension = case_for(
        model,
        suffix,
        "19b",
        "A bonded doublet in shear: its peak tension",
        "|T_max / (3πμa²γ̇) − 1|, T the axial tension the liquid puts on the contact",
        0.15,
    );
    tension.note = "Free draining, the axial drag on each sphere of the doublet at angle φ to the flow \
                    is 3πμa²γ̇ sin 2φ, peaking at 45°; with the full two-sphere interactions it is \
                    6.12πμa²γ̇ (Batchelor & Green 1972; Arp & Mason 1977). The Stokes model is free \
                    draining by construction, so its reference is 3πμa²γ̇: its doublet breaks at about \
                    twice the shear rate the full hydrodynamics would break it at (case 20)."
        .into();
    let rungs: Vec<(f64, SoundSpeed)> = match mode {
        Mode::Quick => vec![(15.0, SoundSpeed::MachFactor(10.0))],
        Mode::Full => vec![
            (1.5, SoundSpeed::MachFactor(10.0)),
            (15.0, SoundSpeed::MachFactor(10.0)),
            (15.0, SoundSpeed::Fixed(1.0)),
        ],
    };
    let strains = match mode {
        Mode::Quick => 30.0,
        Mode::Full => 45.0,
    };
    let want = exact::free_draining_doublet_period(1.0);
    for (re, c0) in rungs {
        let (r, s) = timed(|| run_doublet(model, (re, c0), 6e-2, 0.0, strains));
        let d = r?;
        let mean = if d.periods.is_empty() {
            f64::INFINITY
        } else {
            d.periods.iter().sum::<f64>() / d.periods.len() as f64
        };
        let setting = format!("Re = {re}, {}", c0_label(c0));
        period.rungs.push(Rung {
            setting: setting.clone(),
            param: 1.0,
            error: (mean / want - 1.0).abs(),
            seconds: s,
            detail: format!(
                "γ̇T = {} ({} revolutions in {strains} strains)",
                d.periods
                    .iter()
                    .map(|t| format!("{t:.2}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                d.periods.len()
            ),
        });
        tension.rungs.push(Rung {
            setting,
            param: 1.0,
            error: (d.tension - 1.0).abs(),
            seconds: s,
            detail: format!(
                "T_max = {:.3} × 3πμa²γ̇{}",
                d.tension,
                if d.broke { ", the contact broke" } else { "" }
            ),
        });
        period
            .checks
            .push((format!("the doublet held at Re {re}"), !d.broke));
    }
    Ok(vec![period, tension])
}

/// The ratio of the free-draining doublet tension to the JKR pull-off at Re and Ad:
/// S = 3πμa²γ̇ / (3πγ R), R = a/2, γ = Ad μ²/(d ρp), γ̇ = Re μ/(ρ H²).
fn force_ratio(re: f64, ad: f64) -> f64 {
    let gamma = ad * MU * MU / (D * RHO);
    let gdot = wall_speed(re) / H;
    exact::free_draining_doublet_tension(MU, A, gdot) / (3.0 * PI * gamma * A / 2.0)
}

/// Case 20: the shear rate at which a bonded doublet breaks, by bisection.
fn break_up(mode: Mode, model: Hydrodynamics, suffix: &str) -> Result<Case, CaseError> {
    let mut c = case_for(
        model,
        suffix,
        "20",
        "Break-up of a bonded doublet in shear",
        "|ln S_c|: S_c = 3πμa²γ̇_c / (3πγR) at the critical shear rate, found by bisection",
        1.4f64.ln(),
    );
    c.note = "A JKR doublet (E = 1e5 Pa), started touching at 45° to the flow (where its tension \
              peaks) at mid-height in steady Couette flow, breaks within 4 strains or not; the \
              bisection on the wall speed brackets the critical Re to 2.2 %. S is the peak free-draining \
              tension of case 19b over the JKR pull-off 3πγR (R = a/2): S = 9e-4 Re/Ad in the \
              reference cell, so cells of equal Re/Ad share it. A contact under a slowly rising \
              tension lets go at the pull-off force, so S_c = 1 for the model; the study's \
              doublets, with the full hydrodynamics (6.12πμa²γ̇), would break at S = 0.49 of this \
              measure."
        .into();
    // The reference coupling's doublets break far below S = 1, where a run of 4 strains is
    // long: it is reported at the two larger Ad.
    let ads: &[f64] = match (mode, model) {
        (Mode::Quick, _) => &[6e-3],
        (Mode::Full, Hydrodynamics::Stokes) => &[6e-4, 2e-3, 6e-3],
        (Mode::Full, Hydrodynamics::BoundaryParticles) => &[2e-3, 6e-3],
    };
    let c0 = SoundSpeed::MachFactor(10.0);
    let mut found = Vec::new();
    for &ad in ads {
        // Re at S = 1.
        let re1 = 1.0 / force_ratio(1.0, ad);
        let (r, s) = timed(|| -> Result<(f64, f64, u32), CaseError> {
            let breaks = |re: f64| run_doublet(model, (re, c0), ad, PI / 4.0, 4.0).map(|d| d.broke);
            if mode == Mode::Quick {
                // Held below S = 0.7, broken above S = 1.4.
                let low = breaks(0.7 * re1)?;
                let high = breaks(1.4 * re1)?;
                return Ok((if !low && high { 1.0 } else { f64::NAN }, 0.0, 2));
            }
            let (mut lo, mut hi) = match model {
                Hydrodynamics::Stokes => (0.25 * re1, 4.0 * re1),
                Hydrodynamics::BoundaryParticles => (0.05 * re1, 4.0 * re1),
            };
            let mut trials = 0;
            if breaks(lo)? || !breaks(hi)? {
                return Ok((f64::NAN, f64::NAN, 2));
            }
            while hi / lo > 1.045 {
                let mid = (lo * hi).sqrt();
                trials += 1;
                if breaks(mid)? {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let re_c = (lo * hi).sqrt();
            Ok((force_ratio(re_c, ad), re_c, trials + 2))
        });
        let (s_c, re_c, trials) = r?;
        found.push(s_c);
        c.rungs.push(Rung {
            setting: format!("Ad = {ad:.0e}"),
            param: ad,
            error: s_c.ln().abs(),
            seconds: s,
            detail: match mode {
                Mode::Quick => format!("held at S = 0.7 and broken at S = 1.4: {}", !s_c.is_nan()),
                Mode::Full => format!(
                    "S_c = {s_c:.3} at Re_c = {re_c:.3} ({trials} runs); with the full interactions' tension, {:.3}",
                    s_c * 6.12 / 3.0
                ),
            },
        });
    }
    if found.len() > 1 {
        let mean = found.iter().sum::<f64>() / found.len() as f64;
        let spread = found.iter().map(|s| (s / mean - 1.0).abs()).fold(0.0, f64::max);
        c.checks.push((
            format!("S_c equal within ±20 % across Ad (largest departure from the mean {spread:.3})"),
            spread <= 0.2 || c.reported_only,
        ));
    }
    Ok(c)
}

/// Case 21: the squeeze film: two primaries pushed together, and one pushed against a wall.
fn lubrication(mode: Mode, model: Hydrodynamics, suffix: &str) -> Result<Case, CaseError> {
    let mut c = case_for(
        model,
        suffix,
        "21",
        "Lubrication: gaps closing under a constant force",
        "max over h/a ∈ {0.25, 0.1, 0.05, 0.02, 0.01} of |t(h) / t_ref(h) − 1|, times from h = a/2",
        0.1,
    );
    c.note = "In liquid at rest, two primaries are pushed together along their line of centres by \
              opposite forces F (or one towards the bottom wall by F), from a gap of 0.6 a. The model's \
              law, its own Stokes drag and the film 6πμR²/h (R = a/2 between equal spheres, a against \
              a wall), integrates to t = [3πμa (h0 − h) + 6πμR² ln(h0/h)]/F for the pair and \
              [6πμa (h0 − h) + 6πμa² ln(h0/h)]/F at the wall; the film alone gives \
              h = h0 exp(−F t/(6πμR²)), reported beside it. At the wall the model's resistance \
              6πμa (1 + a/h) lies within 6.4 % below Brenner's exact one over the range (3.21 at \
              h = a/2, a/h + ln(a/h)/5 + 0.97 as h → 0; `exact::brenner_wall_factor`); between two \
              spheres its 1 + a/2h is the leading term of Jeffrey & Onishi's."
        .into();
    let setups: &[bool] = match mode {
        Mode::Quick => &[false],
        Mode::Full => &[false, true],
    };
    let gaps = [0.25, 0.1, 0.05, 0.02, 0.01];
    for &wall in setups {
        let (r, s) = timed(|| -> Result<(f64, f64, String), CaseError> {
            let v = 2e-4;
            let f = zeta() * v;
            let h0 = 0.6 * A;
            let prims = if wall {
                vec![Primary {
                    position: [3.75e-5, A + h0, 3.75e-5],
                    force: [0.0, -f, 0.0],
                    ..Primary::default()
                }]
            } else {
                let x = 3.75e-5;
                let off = A + h0 / 2.0;
                vec![
                    Primary {
                        position: [x - off, 0.5 * H, 3.75e-5],
                        force: [f, 0.0, 0.0],
                        ..Primary::default()
                    },
                    Primary {
                        position: [x + off, 0.5 * H, 3.75e-5],
                        force: [-f, 0.0, 0.0],
                        ..Primary::default()
                    },
                ]
            };
            let mut scene = cell(model, 0.0, SoundSpeed::Fixed(1.0), prims, 6e-4);
            scene.solids.as_mut().unwrap().adhesion = AdhesionModel::Hertz;
            let mut w = World::new(&scene)?;
            let s = w.particles.indices_of(ParticleKind::Solid);
            let b = w.derived.sim_box;
            let gap = |w: &World| {
                let p = &w.particles;
                match wall {
                    true => p.position[s[0]].y - A,
                    false => b.separation(p.position[s[0]], p.position[s[1]]).length() - 2.0 * A,
                }
            };
            let law = |h: f64| match wall {
                true => exact::wall_closing_time(MU, A, f, 0.5 * A, h),
                false => exact::pair_closing_time(MU, A, f, 0.5 * A, h),
            };
            let r_film = if wall { A } else { A / 2.0 };
            let film = |h: f64| 6.0 * PI * MU * r_film * r_film * (0.5 * A / h).ln() / f;
            let mut t_half = None;
            let mut k = 0;
            let (mut worst, mut worst_film) = (0.0f64, 0.0f64);
            let mut times = Vec::new();
            // Closing from a/2 to a/100 takes about t_ref(0.01 a); the guard allows three times it.
            let limit = 3.0 * law(0.01 * A);
            while k < gaps.len() {
                w.step()?;
                let h = gap(&w);
                if t_half.is_none() && h <= 0.5 * A {
                    t_half = Some(w.time());
                }
                if let Some(t0) = t_half {
                    if h <= gaps[k] * A {
                        let t = w.time() - t0;
                        worst = worst.max((t / law(h) - 1.0).abs());
                        worst_film = worst_film.max((t / film(h) - 1.0).abs());
                        times.push(format!("{:.3}", t / law(h)));
                        k += 1;
                    }
                    if w.time() - t0 > limit {
                        return Ok((
                            f64::INFINITY,
                            worst_film,
                            format!("gap {:.3} a after {limit:.2e} s", h / A),
                        ));
                    }
                }
            }
            Ok((worst, worst_film, times.join(", ")))
        });
        let (err, err_film, times) = r?;
        c.rungs.push(Rung {
            setting: if wall {
                "a primary against the bottom wall".into()
            } else {
                "two primaries".into()
            },
            param: 1.0,
            error: err,
            seconds: s,
            detail: format!("t/t_ref at h/a = 0.25 … 0.01: {times}; against the film alone {err_film:.3}"),
        });
    }
    Ok(c)
}

/// Case 22: the rate at which shear brings primaries into their first contacts, against
/// Smoluchowski's orthokinetic rate.
fn collisions(mode: Mode, model: Hydrodynamics, suffix: &str) -> Result<Case, CaseError> {
    let mut c = case_for(
        model,
        suffix,
        "22",
        "Collisions in shear: the rate of first contacts",
        "largest |E/E_0 − 1| of the collision efficiency E over the rungs, E_0 that of the first",
        0.2,
    );
    c.note = "400 primaries (4.1 % of the channel by volume) at random in the reference cell in steady \
              Couette flow at Re 15, JKR with Ad = 6e-2 (doublets hold: S = 0.23), three seeds a \
              rung (one for the reference coupling), 20 strains. Each contact between two primaries that had not touched anything \
              before counts; the efficiency E is their number over Smoluchowski's (2/3) d³ n_f² per \
              unit volume and strain, n_f the untouched primaries' number density between the \
              planes y = d and H − d where they start. Rungs: the sound speed and the fluid spacing \
              (with the support at 2.34 spacings)."
        .into();
    let rungs: Vec<(SoundSpeed, f64)> = match mode {
        Mode::Quick => vec![(SoundSpeed::MachFactor(10.0), 1.11e-5)],
        Mode::Full => vec![
            (SoundSpeed::MachFactor(10.0), 1.11e-5),
            (SoundSpeed::Fixed(1.0), 1.11e-5),
            (SoundSpeed::MachFactor(10.0), 8.33e-6),
        ],
    };
    // The reference coupling is reported from one seed a rung.
    let seeds: &[u64] = match (mode, model) {
        (Mode::Quick, _) | (Mode::Full, Hydrodynamics::BoundaryParticles) => &[1],
        (Mode::Full, Hydrodynamics::Stokes) => &[1, 2, 3],
    };
    let strains = match mode {
        Mode::Quick => 10.0,
        Mode::Full => 20.0,
    };
    let mut first = None;
    let mut worst: f64 = 0.0;
    for (c0, spacing) in rungs {
        let (r, s) = timed(|| efficiency(model, c0, spacing, seeds, strains, |_| {}));
        let (e, events, expected) = r?;
        let e0 = *first.get_or_insert(e);
        worst = worst.max((e / e0 - 1.0).abs());
        c.rungs.push(Rung {
            setting: format!("{}, Δx = {:.3} µm", c0_label(c0), spacing * 1e6),
            param: spacing,
            error: worst,
            seconds: s,
            detail: format!("E = {e:.3} ({events} first contacts against {expected:.1} expected)"),
        });
    }
    if mode == Mode::Full && model == Hydrodynamics::Stokes {
        // What the film does to it: one seed each, off and with other minimum gaps.
        let mut films = Vec::new();
        for (label, film) in [
            ("without lubrication", None),
            ("h_min = 0.001 a", Some(0.001)),
            ("h_min = 0.1 a", Some(0.1)),
        ] {
            let (e, events, _) = efficiency(
                model,
                SoundSpeed::MachFactor(10.0),
                1.11e-5,
                &[1],
                strains,
                |s| match film {
                    None => s.coupling.lubrication = false,
                    Some(g) => s.coupling.lubrication_min_gap = g,
                },
            )?;
            films.push(format!("{label} E = {e:.3} ({events} contacts)"));
        }
        c.note.push_str(&format!(
            " The film sets it: at c0 = 10 U, one seed, {} (h_min = 0.01 a is floc's default).",
            films.join(", ")
        ));
    }
    Ok(c)
}

/// The collision efficiency (and the first contacts and their expected number) of 400 sticky
/// primaries at random in the reference cell in Couette flow at Re 15 over `strains` strains,
/// summed over `seeds`, with the scene changed by `edit`.
fn efficiency(
    model: Hydrodynamics,
    c0: SoundSpeed,
    spacing: f64,
    seeds: &[u64],
    strains: f64,
    edit: impl Fn(&mut Scene),
) -> Result<(f64, f64, f64), CaseError> {
    let (n, re) = (400u32, 15.0);
    let (mut events, mut expected) = (0.0, 0.0);
    for &seed in seeds {
        let mut scene = cell(model, re, c0, vec![], 6e-2);
        scene.seed = seed;
        let so = scene.solids.as_mut().unwrap();
        so.amount = Amount::Count(n);
        so.placement = Placement::Random;
        scene.fluid.as_mut().unwrap().spacing = spacing;
        scene.sph.support = Support::Ratio(2.6e-5 / 1.11e-5);
        edit(&mut scene);
        let mut w = World::new(&scene)?;
        let gdot = wall_speed(re) / H;
        let volume = L * L * (H - 2.0 * D);
        let mut touched = vec![false; n as usize];
        let mut fresh = n as f64;
        let mut last_strain = 0.0;
        while w.time() * gdot < strains {
            w.step()?;
            let strain = w.time() * gdot;
            expected += exact::smoluchowski_collisions_per_strain(fresh, D, volume) * (strain - last_strain);
            last_strain = strain;
            let pairs = w.dem.as_ref().unwrap().contact_pairs(&w.particles);
            let mut now = touched.clone();
            for &(a, b) in &pairs {
                if !touched[a] && !touched[b] {
                    events += 1.0;
                }
                now[a] = true;
                now[b] = true;
            }
            touched = now;
            fresh = touched.iter().filter(|t| !**t).count() as f64;
        }
    }
    Ok((events / expected, events, expected))
}

/// The cases of one number (17–22) for both models (the reference coupling only in the full
/// report).
pub(crate) fn group(id: &'static str) -> fn(Mode) -> Result<Vec<Case>, CaseError> {
    match id {
        "17" => |m| {
            let mut v = Vec::new();
            for (model, s) in models(m) {
                v.push(relaxing(m, model, s)?);
                v.push(towed(m, model, s)?);
            }
            Ok(v)
        },
        "18" => |m| {
            models(m)
                .into_iter()
                .map(|(model, s)| torque(m, model, s))
                .collect()
        },
        "19" => |m| {
            let mut v = Vec::new();
            for (model, s) in models(m) {
                v.extend(doublet(m, model, s)?);
            }
            Ok(v)
        },
        "20" => |m| {
            models(m)
                .into_iter()
                .map(|(model, s)| break_up(m, model, s))
                .collect()
        },
        "21" => |m| {
            models(m)
                .into_iter()
                .map(|(model, s)| lubrication(m, model, s))
                .collect()
        },
        _ => |m| {
            models(m)
                .into_iter()
                .map(|(model, s)| collisions(m, model, s))
                .collect()
        },
    }
}
