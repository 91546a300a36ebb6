//! SPH cases 1–5: kernels, fluid at rest, Couette and Poiseuille start-up, effective viscosity.
//!
//! The channel: gap H = 1e-4 m, 8 Δx wide in x and z (periodic), Re = 1.5 with c0 = 10 U
//! (Ma = 0.1). Plane Couette and Poiseuille flows have no convective term, so their exact
//! solutions do not depend on Re; the ladder refines the fluid spacing Δx with h = 2.34 Δx,
//! and the automatic time step follows.

use floc_core::scene::*;
use floc_core::{DVec3, ParticleKind, Scene};
use floc_coupling::World;
use floc_sph::{Kernel, Lucy, WendlandC2};

use crate::exact::{couette_start_up, fit_couette_viscosity, poiseuille_start_up, simpson};
use crate::{timed, Case, CaseError, Mode, Rung};

/// Channel gap, m.
const H: f64 = 1e-4;
/// Kinematic viscosity of water, m²/s.
const NU: f64 = 1e-6;
/// Spacings of the ladder, coarse to fine (5, 8, 10, 15 and 20 layers across H).
const LADDER: [f64; 5] = [2.0e-5, 1.25e-5, 1.0e-5, 6.667e-6, 5.0e-6];

fn ladder(mode: Mode) -> &'static [f64] {
    match mode {
        Mode::Quick => &LADDER[..3],
        Mode::Full => &LADDER,
    }
}

/// The channel scene at spacing `sc` (m).
pub(crate) fn channel(sc: f64, top: TopWall, body_force: f64) -> Scene {
    let w = 8.0 * sc;
    Scene {
        name: "channel".into(),
        domain: Domain {
            size: [w, H, w],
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
            ..Sph::default()
        },
        time: Time {
            end: End::Steps(u64::MAX),
            ..Time::default()
        },
        ..Scene::default()
    }
}

/// Steps until `t` (s), to the nearest step.
pub(crate) fn run_to(w: &mut World, t: f64) -> Result<(), CaseError> {
    while w.time() < t - 0.5 * w.dt() {
        w.step()?;
    }
    Ok(())
}

/// Relative L2 error of the fluid x-velocity against `exact(y)` at the particles.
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

/// (y, u_x) of every fluid particle.
fn profile(w: &World) -> Vec<(f64, f64)> {
    let p = &w.particles;
    p.indices_of(ParticleKind::Fluid)
        .into_iter()
        .map(|i| (p.position[i].y, p.velocity[i].x))
        .collect()
}

fn max_speed(w: &World) -> f64 {
    w.particles
        .velocity
        .iter()
        .map(|v| v.length())
        .fold(0.0, f64::max)
}

fn sc_label(sc: f64) -> String {
    format!("Δx = {sc:.3e} m ({:.0} layers)", H / sc)
}

/// Case 1: ∫W dV = 1 (Simpson over the support, ladder in the number of intervals) and the
/// analytic gradient against a central difference (ladder in the difference step), for Lucy
/// and Wendland C2; compact support and antisymmetry as checks.
pub(crate) fn kernel_cases(_mode: Mode) -> Result<Vec<Case>, CaseError> {
    let h = 2.6e-5;
    let (lucy, wendland) = (Lucy::new(h), WendlandC2::new(h));
    fn integral<K: Kernel>(k: &K, n: usize) -> f64 {
        let four_pi = 4.0 * std::f64::consts::PI;
        simpson(|r| four_pi * r * r * k.value(r), 0.0, k.support(), n)
    }
    let mut norm = Case::new(
        "1a",
        "Kernel normalisation ∫W dV = 1",
        "max over Lucy and Wendland C2 of |∫W dV − 1| (composite Simpson in r)",
        "Simpson step / h",
        1e-6,
    );
    norm.expected_order = Some((3.8, 4.2));
    norm.monotone = true;
    norm.note = "The radial integrands r²W(r) are polynomials of degree 6 (Lucy) and 7 \
                 (Wendland C2): Simpson's rule converges at exactly fourth order, so the \
                 order measures the quadrature, and its limit (1 to round-off) the kernel."
        .into();
    for n in [8usize, 16, 32, 64, 128] {
        let ((el, ew), s) = timed(|| {
            (
                (integral(&lucy, n) - 1.0).abs(),
                (integral(&wendland, n) - 1.0).abs(),
            )
        });
        norm.rungs.push(Rung {
            setting: format!("n = {n} intervals"),
            param: 1.0 / n as f64,
            error: el.max(ew),
            seconds: s,
            detail: format!("Lucy {el:.2e}, Wendland {ew:.2e}"),
        });
    }
    let mut grad = Case::new(
        "1b",
        "Kernel gradient against a central difference",
        "max over q ∈ {0.02 … 0.95} and both kernels of |FD − dW/dr| / (W(0)/h)",
        "difference step / h",
        1e-5,
    );
    grad.expected_order = Some((1.8, 2.2));
    grad.monotone = true;
    grad.note = "A central difference is second order; the analytic derivative is exact, so \
                 the error is the difference's alone."
        .into();
    fn grad_error<K: Kernel>(k: &K, eps: f64) -> f64 {
        let h = k.support();
        let scale = k.value(0.0) / h;
        [0.02, 0.1, 0.3, 0.5, 0.77, 0.95]
            .iter()
            .map(|q| {
                let r = q * h;
                let e = eps * h;
                let fd = (k.value(r + e) - k.value(r - e)) / (2.0 * e);
                (fd - k.derivative(r)).abs() / scale
            })
            .fold(0.0, f64::max)
    }
    for eps in [1.6e-2, 8e-3, 4e-3, 2e-3, 1e-3, 5e-4] {
        let (e, s) = timed(|| grad_error(&lucy, eps).max(grad_error(&wendland, eps)));
        grad.rungs.push(Rung {
            setting: format!("ε = {eps:.1e} h"),
            param: eps,
            error: e,
            seconds: s,
            detail: String::new(),
        });
    }
    fn compact<K: Kernel>(k: &K) -> bool {
        let h = k.support();
        [1.0, 1.0 + 1e-12, 1.5, 10.0]
            .iter()
            .all(|q| k.value(q * h) == 0.0 && k.derivative(q * h) == 0.0)
            && k.value(0.999999 * h) < 1e-12 * k.value(0.0)
    }
    fn antisymmetric<K: Kernel>(k: &K) -> bool {
        // ∇_i W(r_ij) = W'(r) r_ij/r: swapping i and j flips it exactly.
        let r_ij = DVec3::new(0.31, -0.22, 0.17) * k.support();
        let g = |d: DVec3| d / d.length() * k.derivative(d.length());
        g(r_ij) == -g(-r_ij) && k.derivative(0.5 * k.support()) < 0.0
    }
    grad.checks.push((
        "W and ∇W vanish at and beyond the support (both kernels)".into(),
        compact(&lucy) && compact(&wendland),
    ));
    grad.checks.push((
        "∇W is antisymmetric in i, j and points inward (both kernels)".into(),
        antisymmetric(&lucy) && antisymmetric(&wendland),
    ));
    Ok(vec![norm, grad])
}

/// Case 2: fluid at rest between still walls with a ±0.2 % density disturbance (c0 = 1 m/s):
/// the largest speed after 1e4 steps, against c0.
pub(crate) fn rest_case(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let mut c = Case::new(
        "2",
        "Fluid at rest stays at rest",
        "largest particle speed after 10⁴ steps / c0 (c0 = 1 m/s, density disturbed by ±0.2 %)",
        "Δx (m)",
        1e-3,
    );
    c.note = "Not a convergence study: a lattice at rest density feels no force, so the fluid is \
              disturbed and the case measures how the scheme damps the acoustic noise. No order \
              is expected; the tolerance is the issue's 1e-3 c0."
        .into();
    let spacings: &[f64] = match mode {
        Mode::Quick => &[1e-5],
        Mode::Full => &[2e-5, 1e-5, 5e-6],
    };
    for &sc in spacings {
        let (r, s) = timed(|| -> Result<(f64, f64), CaseError> {
            let mut scene = channel(sc, TopWall::AtRest, 0.0);
            scene.sph.sound_speed = SoundSpeed::Fixed(1.0);
            let mut w = World::new(&scene)?;
            let mut rng = floc_core::PortableRng::new(11);
            for i in w.particles.indices_of(ParticleKind::Fluid) {
                w.particles.density[i] *= 1.0 + 0.004 * (rng.uniform() - 0.5);
            }
            let mut peak: f64 = 0.0;
            for _ in 0..10_000 {
                w.step()?;
                peak = peak.max(max_speed(&w));
            }
            Ok((max_speed(&w), peak))
        });
        let (v, peak) = r?;
        c.checks.push((
            format!("the disturbance moved the fluid at {}", sc_label(sc)),
            peak > 0.0,
        ));
        c.rungs.push(Rung {
            setting: sc_label(sc),
            param: sc,
            error: v / 1.0,
            seconds: s,
            detail: format!("peak speed during the run {peak:.2e} m/s"),
        });
    }
    Ok(vec![c])
}

/// Cases 3 and 5a: Couette start-up against the series at t = 0.1, 0.3, 1 and 3 H²/ν over the
/// spacing ladder; the steady profile; and ν fitted from the transient at 0.1 H²/ν.
pub(crate) fn couette_cases(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let u = 1.5 * NU / H;
    let t_visc = H * H / NU;
    let mut transient = Case::new(
        "3a",
        "Couette start-up (transient)",
        "max over t = 0.1, 0.3, 1 H²/ν of the relative L2 error of u_x at the fluid particles",
        "Δx (m)",
        0.05,
    );
    transient.monotone = true;
    transient.note = "Refining Δx refines h = 2.34 Δx and the step with it. The error is \
                      largest early (t = 0.1 H²/ν), where the profile has the steepest \
                      gradients near the moving wall."
        .into();
    let mut steady = Case::new(
        "3b",
        "Couette steady profile is linear",
        "relative L2 error of u_x against U y/H at t = 3 H²/ν",
        "Δx (m)",
        0.02,
    );
    steady.note = "An error floor, not a convergence: SPH reproduces a linear field exactly on a \
                   lattice, so what remains is the wall boundary (where the no-slip plane sits \
                   within a fraction of Δx) and sub-per-mille acoustic noise."
        .into();
    let mut viscosity = Case::new(
        "5a",
        "Effective viscosity from the Couette transient (Morris viscosity)",
        "|ν_eff/ν − 1|, ν_eff fitted to the profile at t = 0.1 H²/ν",
        "Δx (m)",
        0.05,
    );
    viscosity.monotone = true;
    viscosity.note = "The coarsest rung has five layers across H; the fitted viscosity \
                      approaches the physical one as the channel is resolved."
        .into();
    for &sc in ladder(mode) {
        let (r, s) = timed(|| -> Result<(Vec<f64>, f64), CaseError> {
            let mut w = World::new(&channel(sc, TopWall::Reynolds(1.5), 0.0))?;
            let mut at = Vec::new();
            let mut nu_eff = 0.0;
            for frac in [0.1, 0.3, 1.0, 3.0] {
                run_to(&mut w, frac * t_visc)?;
                let t = w.time();
                at.push(l2_error(&w, |y| couette_start_up(y, t, u, H, NU)));
                if frac == 0.1 {
                    nu_eff = fit_couette_viscosity(&profile(&w), t, u, H, NU);
                }
            }
            Ok((at, nu_eff))
        });
        let (at, nu_eff) = r?;
        transient.rungs.push(Rung {
            setting: sc_label(sc),
            param: sc,
            error: at[..3].iter().copied().fold(0.0, f64::max),
            seconds: s,
            detail: format!(
                "at 0.1/0.3/1/3 H²/ν: {:.2e} / {:.2e} / {:.2e} / {:.2e}",
                at[0], at[1], at[2], at[3]
            ),
        });
        steady.rungs.push(Rung {
            setting: sc_label(sc),
            param: sc,
            error: at[3],
            seconds: s,
            detail: String::new(),
        });
        viscosity.rungs.push(Rung {
            setting: sc_label(sc),
            param: sc,
            error: (nu_eff / NU - 1.0).abs(),
            seconds: s,
            detail: format!("ν_eff/ν = {:.4}", nu_eff / NU),
        });
    }
    Ok(vec![transient, steady, viscosity])
}

/// Case 4: Poiseuille start-up under a body force (centre-line speed 0.015 m/s) against the
/// series at t = 0.1, 0.3 and 1 H²/ν.
pub(crate) fn poiseuille_case(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let g = 8.0 * NU * 0.015 / (H * H);
    let t_visc = H * H / NU;
    let mut c = Case::new(
        "4",
        "Poiseuille start-up",
        "max over t = 0.1, 0.3, 1 H²/ν of the relative L2 error of u_x",
        "Δx (m)",
        0.02,
    );
    c.monotone = true;
    c.note = "Still walls (extrapolated no-slip), body force along x; by t = H²/ν the series \
              has decayed to e^{−π²} ≈ 5e-5 of its start, so the last time is the steady parabola."
        .into();
    for &sc in ladder(mode) {
        let (r, s) = timed(|| -> Result<Vec<f64>, CaseError> {
            let mut w = World::new(&channel(sc, TopWall::AtRest, g))?;
            let mut at = Vec::new();
            for frac in [0.1, 0.3, 1.0] {
                run_to(&mut w, frac * t_visc)?;
                let t = w.time();
                at.push(l2_error(&w, |y| poiseuille_start_up(y, t, g, H, NU)));
            }
            Ok(at)
        });
        let at = r?;
        c.rungs.push(Rung {
            setting: sc_label(sc),
            param: sc,
            error: at.iter().copied().fold(0.0, f64::max),
            seconds: s,
            detail: format!("at 0.1/0.3/1 H²/ν: {:.2e} / {:.2e} / {:.2e}", at[0], at[1], at[2]),
        });
    }
    Ok(vec![c])
}

/// Case 5b: artificial viscosity alone (no Morris term): ν_eff fitted from the Couette
/// transient, reported against β h c0; ν_eff ∝ β checked between β = 0.5 and 1.
pub(crate) fn artificial_viscosity_case(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let u = 1.5 * NU / H;
    let mut c = Case::new(
        "5b",
        "Effective viscosity of artificial viscosity alone",
        "|k(β = 1)/k(β = 0.5) − 1| with k = ν_eff/(β h c0)",
        "Δx (m)",
        0.25,
    );
    c.note = "No exact value: Monaghan's term acts as a viscosity ν_eff = k β h c0 whose \
              coefficient k depends on the kernel, the support convention and the lattice. The \
              case checks ν_eff ∝ β and reports k."
        .into();
    let spacings: &[f64] = match mode {
        Mode::Quick => &[1.25e-5],
        Mode::Full => &[1.25e-5, 1e-5],
    };
    for &sc in spacings {
        let (r, s) = timed(|| -> Result<Vec<f64>, CaseError> {
            let mut ks = Vec::new();
            for beta in [0.5, 1.0] {
                let mut scene = channel(sc, TopWall::Reynolds(1.5), 0.0);
                scene.sph.viscosity = Viscosity::Artificial(beta);
                let mut w = World::new(&scene)?;
                let (h, c0) = (
                    w.derived.support.unwrap_or(f64::NAN),
                    w.derived.sound_speed.unwrap_or(f64::NAN),
                );
                // Fit where the transient is developed: t = 0.1 H²/ν_AV with ν_AV ≈ β h c0/40.
                run_to(&mut w, 0.1 * H * H / (beta * h * c0 / 40.0))?;
                let nu_eff = fit_couette_viscosity(&profile(&w), w.time(), u, H, NU);
                ks.push(nu_eff / (beta * h * c0));
            }
            Ok(ks)
        });
        let ks = r?;
        c.checks
            .push((format!("k > 0 at {}", sc_label(sc)), ks.iter().all(|&k| k > 0.0)));
        c.rungs.push(Rung {
            setting: sc_label(sc),
            param: sc,
            error: (ks[1] / ks[0] - 1.0).abs(),
            seconds: s,
            detail: format!("k = {:.4} (β = 0.5), {:.4} (β = 1)", ks[0], ks[1]),
        });
    }
    Ok(vec![c])
}

/// Case 16: plane Couette flow from rest in the reference cell itself (fluid only, H = 2e-4 m,
/// Δx = 1.11e-5 m) at every Re of the study's grid and both sound-speed policies, over 100
/// shear strains: the profile against the start-up series, the largest |ρ/ρ0 − 1| and the
/// largest Mach. One case per policy, one rung per Re.
pub(crate) fn grid_couette_cases(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let policies: &[(&str, SoundSpeed, &str)] = &[
        ("16a", SoundSpeed::MachFactor(10.0), "c0 = 10 U (Ma = 0.1)"),
        ("16b", SoundSpeed::Fixed(1.0), "c0 = 1 m/s (the study's)"),
    ];
    let res: &[f64] = &[1.5, 5.0, 15.0, 50.0, 150.0];
    let mut out = Vec::new();
    for &(id, c0, label) in policies {
        let grid: Vec<f64> = match (mode, id) {
            (Mode::Full, _) => res.to_vec(),
            (Mode::Quick, "16a") => vec![50.0, 150.0],
            (Mode::Quick, _) => vec![150.0],
        };
        let mut c = Case::new(
            id,
            &format!("Plane Couette in the reference cell at the study's Re, {label}, 100 strains from rest"),
            "relative L2 error of u_x at the fluid particles against the start-up series at t = 100 H/U",
            "Re",
            0.05,
        );
        c.note = "Not a convergence ladder: one rung per Re of the grid at the reference \
                  resolution (18 layers across H). The flow is the start-up from rest, still \
                  transient at high Re (t = 100 H/U is 100/Re viscous times), so the series is the \
                  reference. Tolerance: case 3a's (5 % for the Couette start-up). The error grows \
                  with Re at c0 = 10 U and not at c0 = 1 m/s: it is the fluid's acoustic noise, \
                  whose velocity is c0 times the density noise of the sheared lattice, and which \
                  less viscosity damps less. Checks at every Re: the error within the tolerance; \
                  the largest |ρ/ρ0 − 1| below U/c0, the density jump of the acoustic wave the \
                  impulsive wall sends; the largest speed below 1.2 U (Mach below 1.2 U/c0). \
                  Before the density predictor (docs/model.md §6) the Re 50 and Re 150 rungs at \
                  c0 = 10 U stopped at steps 2 028 and 900."
            .into();
        for &re in &grid {
            // The sheared reference cell of cases 10–12, without solids and from rest.
            let mut scene = crate::coupled_cases::sheared("couette-grid", re, Solids::default(), c0);
            scene.solids = None;
            if let Some(f) = scene.fluid.as_mut() {
                f.initial = InitialFlow::Rest;
            }
            let (r, s) = timed(|| -> Result<_, CaseError> {
                let mut w = World::new(&scene)?;
                let f = scene.fluid.as_ref().expect("the reference cell has a fluid");
                let (rho0, h) = (f.density, scene.domain.size[1]);
                let nu = f.viscosity / rho0;
                let u = re * nu / h;
                let c0 = w.sph.as_ref().expect("a fluid").params.sound_speed;
                let (mut rho_dev, mut speed): (f64, f64) = (0.0, 0.0);
                let end = 100.0 * h / u;
                while w.time() < end - 0.5 * w.dt() {
                    w.step()?;
                    let p = &w.particles;
                    for i in 0..p.len() {
                        if p.kind[i] == ParticleKind::Fluid {
                            rho_dev = rho_dev.max((p.density[i] / rho0 - 1.0).abs());
                            speed = speed.max(p.velocity[i].length());
                        }
                    }
                }
                let t = w.time();
                let error = l2_error(&w, |y| couette_start_up(y, t, u, h, nu));
                Ok((error, rho_dev, speed / c0, u / c0, w.step_count(), w.dt()))
            });
            let (error, rho_dev, mach, ma, steps, dt) = r?;
            c.checks.push((
                format!("Re {re}: error {error:.2e} within {:.0e}", c.tolerance),
                error <= c.tolerance,
            ));
            c.checks.push((
                format!("Re {re}: largest |ρ/ρ0 − 1| = {rho_dev:.2e} below U/c0 = {ma:.3}"),
                rho_dev < ma,
            ));
            c.checks.push((
                format!("Re {re}: largest Mach {mach:.3} below 1.2 U/c0 = {:.3}", 1.2 * ma),
                mach < 1.2 * ma,
            ));
            c.rungs.push(Rung {
                setting: format!("Re = {re}"),
                param: re,
                error,
                seconds: s,
                detail: format!(
                    "{steps} steps of {dt:.3e} s; largest |ρ/ρ0 − 1| {rho_dev:.2e}, largest Mach {mach:.3}"
                ),
            });
        }
        out.push(c);
    }
    Ok(out)
}
