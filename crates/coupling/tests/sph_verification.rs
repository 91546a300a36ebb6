//! SPH verification (spec verification.md cases 2–5) through the real stepper, at cheap
//! settings: a channel of H = 1e-4 m at Re = 1.5 with c0 = 10 U (Ma = 0.1). Plane Couette and
//! Poiseuille flows have no convective term, so their solutions do not depend on Re.

use std::f64::consts::PI;

use floc_core::scene::*;
use floc_core::{ParticleKind, Scene};
use floc_coupling::World;

const H: f64 = 1e-4;
/// The reference gap and spacing (spec §1), for the checks at the reference resolution.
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

/// Couette start-up with kinematic viscosity `nu`,
/// u(y, t) = U y/H + Σ 2U/(nπ) (−1)ⁿ sin(nπy/H) exp(−n²π²νt/H²).
fn couette_nu(y: f64, t: f64, u: f64, nu: f64) -> f64 {
    let mut s = u * y / H;
    for n in 1..400 {
        let nf = n as f64;
        s += 2.0 * u / (nf * PI)
            * (-1f64).powi(n)
            * (nf * PI * y / H).sin()
            * (-nf * nf * PI * PI * nu * t / (H * H)).exp();
    }
    s
}

fn couette(y: f64, t: f64, u: f64) -> f64 {
    couette_nu(y, t, u, NU)
}

/// (y, u_x) of every fluid particle.
fn profile(w: &World) -> Vec<(f64, f64)> {
    let p = &w.particles;
    p.indices_of(ParticleKind::Fluid)
        .into_iter()
        .map(|i| (p.position[i].y, p.velocity[i].x))
        .collect()
}

/// The viscosity whose Couette start-up fits the profile at time t best (golden section on
/// the relative L2 error, ν in [0.005, 3] × the physical one).
fn fit_viscosity(data: &[(f64, f64)], t: f64, u: f64) -> f64 {
    let err = |nu: f64| -> f64 {
        data.iter()
            .map(|&(y, v)| (v - couette_nu(y, t, u, nu)).powi(2))
            .sum()
    };
    let (mut a, mut b) = (0.005 * NU, 3.0 * NU);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if err(c) < err(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

/// Poiseuille start-up from rest (Morris, Fox & Zhu 1997): steady g y (H − y)/(2ν) minus
/// Σ 4gH²/(νπ³(2n+1)³) sin((2n+1)πy/H) exp(−(2n+1)²π²νt/H²).
fn poiseuille(y: f64, t: f64, g: f64, h: f64) -> f64 {
    let mut s = g * y * (h - y) / (2.0 * NU);
    for n in 0..200 {
        let k = (2 * n + 1) as f64;
        s -= 4.0 * g * h * h / (NU * PI.powi(3) * k.powi(3))
            * (k * PI * y / h).sin()
            * (-k * k * PI * PI * NU * t / (h * h)).exp();
    }
    s
}

/// Relative L2 error of the fluid x-velocity against `exact(y)` at the particles' positions.
fn l2_error(w: &World, exact: impl Fn(f64) -> f64) -> f64 {
    let p = &w.particles;
    let (mut num, mut den) = (0.0, 0.0);
    for i in p.indices_of(ParticleKind::Fluid) {
        let e = exact(p.position[i].y);
        num += (p.velocity[i].x - e).powi(2);
        den += e * e;
    }
    (num / den).sqrt()
}

fn run_to(w: &mut World, t: f64) {
    while w.time() < t - 0.5 * w.dt() {
        w.step().unwrap();
    }
}

#[test]
fn fluid_at_rest_between_still_walls_stays_at_rest() {
    let mut scene = channel(1e-5, TopWall::AtRest, 0.0, WallVelocity::Extrapolated);
    scene.sph.sound_speed = SoundSpeed::Fixed(1.0);
    let mut w = World::new(&scene).unwrap();
    // A lattice at rest density feels no force at all (and the continuity equation ignores
    // positional disorder): disturb the density by up to ±0.2 %, a pressure noise whose
    // acoustic waves the scheme must damp rather than amplify.
    let mut rng = floc_core::PortableRng::new(11);
    for i in w.particles.indices_of(ParticleKind::Fluid) {
        w.particles.density[i] *= 1.0 + 0.004 * (rng.uniform() - 0.5);
    }
    let mut peak: f64 = 0.0;
    for _ in 0..10_000 {
        w.step().unwrap();
        peak = peak.max(
            w.particles
                .velocity
                .iter()
                .map(|v| v.length())
                .fold(0.0, f64::max),
        );
    }
    let vmax = w
        .particles
        .velocity
        .iter()
        .map(|v| v.length())
        .fold(0.0, f64::max);
    eprintln!(
        "spurious speed after 1e4 steps ({:.3e} s): {vmax:.3e} m/s (peak {peak:.3e}), c0 = 1 m/s",
        w.time()
    );
    assert!(peak > 0.0, "the disturbance did nothing");
    assert!(vmax < 1e-3 * 1.0, "spurious speed {vmax:e} m/s");
}

#[test]
fn couette_start_up_matches_the_series_solution_and_converges() {
    let u = 1.5 * 1e-3 / (1000.0 * H);
    let t_visc = H * H / NU;
    let mut errors = Vec::new();
    for sc in [2.0e-5, 1.25e-5, 1.0e-5] {
        let mut w = World::new(&channel(
            sc,
            TopWall::Reynolds(1.5),
            0.0,
            WallVelocity::Extrapolated,
        ))
        .unwrap();
        let mut at = Vec::new();
        let mut nu_eff = 0.0;
        for frac in [0.1, 0.3, 1.0, 3.0] {
            run_to(&mut w, frac * t_visc);
            let t = w.time();
            at.push(l2_error(&w, |y| couette(y, t, u)));
            if frac == 0.1 {
                nu_eff = fit_viscosity(&profile(&w), t, u);
            }
        }
        eprintln!(
            "sc = {sc:.2e} m: relative L2 error at t = 0.1, 0.3, 1, 3 H²/ν: {at:.4?}; fitted ν_eff/ν = {:.4}",
            nu_eff / NU
        );
        // Morris viscosity (normalised): the effective viscosity is the physical one, once the
        // channel is resolved (the coarsest rung has only 5 layers across H).
        if sc < 1.5e-5 {
            assert!((nu_eff / NU - 1.0).abs() < 0.05, "ν_eff/ν = {}", nu_eff / NU);
        }
        errors.push(at);
    }
    // Steady state (t = 3 H²/ν) linear to within 2 %.
    for e in &errors {
        assert!(e[3] < 0.02, "steady profile error {}", e[3]);
    }
    // The transient error falls with resolution.
    for k in 0..2 {
        assert!(
            errors[2][k] < errors[1][k] && errors[1][k] < errors[0][k],
            "t index {k}: {errors:?}"
        );
    }
}

#[test]
fn artificial_viscosity_alone_acts_like_a_viscosity_proportional_to_beta_h_c0() {
    // β-only runs (no Morris term): fit ν_eff from the Couette transient and report it
    // against β h c0 (verification case 5).
    let u = 1.5 * 1e-3 / (1000.0 * H);
    let mut ratios = Vec::new();
    for beta in [0.5, 1.0] {
        let mut scene = channel(1.25e-5, TopWall::Reynolds(1.5), 0.0, WallVelocity::Extrapolated);
        scene.sph.viscosity = Viscosity::Artificial(beta);
        let mut w = World::new(&scene).unwrap();
        let (h, c0) = (w.derived.support.unwrap(), w.derived.sound_speed.unwrap());
        // Fit where the transient is developed: t = 0.1 H²/ν_AV with the expected ν_AV ≈ β h c0/40.
        run_to(&mut w, 0.1 * H * H / (beta * h * c0 / 40.0));
        let nu_eff = fit_viscosity(&profile(&w), w.time(), u);
        let k = nu_eff / (beta * h * c0);
        eprintln!(
            "β = {beta}: ν_eff = {nu_eff:.4e} m²/s, β h c0 = {:.4e} m²/s, ν_eff/(β h c0) = {k:.4}",
            beta * h * c0
        );
        ratios.push(k);
    }
    // ν_eff ∝ β: the coefficient agrees within 25 % between β = 0.5 and 1.
    assert!(ratios.iter().all(|&k| k > 0.0));
    assert!((ratios[1] / ratios[0] - 1.0).abs() < 0.25, "{ratios:?}");
}

#[test]
fn frozen_walls_slip_and_extrapolated_walls_do_not() {
    // The measured LAMMPS behaviour (spec §6): with the wall velocity prescribed on the frozen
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
fn poiseuille_flow_reaches_the_parabola_at_the_reference_resolution() {
    // Body force giving a centre-line speed of 0.015 m/s: g = 8 ν u_max / H².
    let g = 8.0 * NU * 0.015 / (H_REF * H_REF);
    let mut w = World::new(&channel_h(
        H_REF,
        SC_REF,
        TopWall::AtRest,
        g,
        WallVelocity::Extrapolated,
    ))
    .unwrap();
    let t_visc = H_REF * H_REF / NU;
    let mut at = Vec::new();
    for frac in [0.1, 0.3, 1.0] {
        run_to(&mut w, frac * t_visc);
        let t = w.time();
        at.push(l2_error(&w, |y| poiseuille(y, t, g, H_REF)));
    }
    eprintln!("Poiseuille relative L2 error at t = 0.1, 0.3, 1 H²/ν: {at:.4?}");
    assert!(at[2] < 0.02, "steady Poiseuille error {}", at[2]);
    assert!(at.iter().all(|&e| e < 0.05), "{at:?}");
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
    assert_eq!(w.derived.binding, "viscous");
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
