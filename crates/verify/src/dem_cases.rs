//! DEM cases 6–9: Hertz impact, the quasi-static JKR curve, viscoelastic damping, tangential
//! friction and rolling. Primaries of the reference scene (d = 6 µm, ρ = 1000 kg/m³,
//! E = 1e5 Pa, ν = 0.33) unless a case says otherwise.

use std::f64::consts::PI;

use floc_core::scene::*;
use floc_core::{DVec3, Scene};
use floc_coupling::World;
use floc_dem_contact::dmt::dmt_pull_off_force;
use floc_dem_contact::hertz::{hertz_contact_radius, hertz_contact_time};
use floc_dem_contact::jkr::*;
use floc_dem_contact::{
    effective_modulus, effective_shear_modulus, Body, ContactLaw, ContactState, NormalModel,
};

use crate::{timed, Case, CaseError, Mode, Rung};

const D: f64 = 6e-6;
const E: f64 = 1e5;
const NU: f64 = 0.33;

/// Reduced mass, effective radius and effective modulus of two reference primaries.
fn pair_params() -> (f64, f64, f64) {
    let m = 1000.0 * PI * D * D * D / 6.0;
    (m / 2.0, D / 4.0, effective_modulus(E, NU, E, NU))
}

/// Two primaries meeting head-on along x at relative speed `v`, `gap` apart, with the DEM
/// step `fraction` of the contact time.
pub(crate) fn pair_scene(
    model: AdhesionModel,
    gamma: f64,
    damping: f64,
    v: f64,
    fraction: f64,
    gap: f64,
) -> Scene {
    let c = 1.5e-5;
    Scene {
        name: "pair".into(),
        domain: Domain {
            size: [6e-5, 3e-5, 3e-5],
            periodic: [true; 3],
        },
        fluid: None,
        walls: None,
        solids: Some(Solids {
            amount: Amount::Count(2),
            young_modulus: E,
            poisson_ratio: NU,
            adhesion: model,
            surface_energy: SurfaceEnergy::Gamma(gamma),
            normal_damping: damping,
            friction: 0.0,
            placement: Placement::Explicit(vec![
                Primary {
                    position: [3e-5 - D / 2.0 - gap / 2.0, c, c],
                    velocity: [v / 2.0, 0.0, 0.0],
                    ..Primary::default()
                },
                Primary {
                    position: [3e-5 + D / 2.0 + gap / 2.0, c, c],
                    velocity: [-v / 2.0, 0.0, 0.0],
                    ..Primary::default()
                },
            ]),
            ..Solids::default()
        }),
        dem: Dem {
            contact_step_fraction: fraction,
            impact_velocity: Some(v),
            rotation: true,
        },
        time: Time {
            end: End::Steps(u64::MAX),
            ..Time::default()
        },
        ..Scene::default()
    }
}

/// What a head-on impact measured.
pub(crate) struct Impact {
    /// Contact duration from the overlap's zero crossings (linear interpolation), s.
    pub duration: f64,
    /// |v_rel after| / |v_rel before|.
    pub restitution: f64,
    /// Relative kinetic-energy change over the whole impact.
    pub energy_error: f64,
    /// Largest |KE + U_Hertz − E0| / E0 during the impact (U = (8/15) E √R δ^{5/2}).
    pub max_energy_error: f64,
    /// Work of the normal damping force, ∫ η_n0 a m v_n² dt (trapezoid over the steps), J.
    pub damping_work: f64,
    /// Kinetic energy before the impact, J.
    pub kinetic_energy: f64,
    /// DEM step, s.
    pub dt: f64,
}

/// Runs the pair of `scene` through one impact.
pub(crate) fn impact(scene: &Scene) -> Result<Impact, CaseError> {
    let mut w = World::new(scene)?;
    let dt = w.dt();
    let damping = scene.solids.as_ref().map_or(0.0, |s| s.normal_damping);
    let ke = |w: &World| -> f64 {
        (0..2)
            .map(|i| 0.5 * w.particles.mass[i] * w.particles.velocity[i].length_squared())
            .sum()
    };
    let overlap = |w: &World| {
        D - w
            .derived
            .sim_box
            .separation(w.particles.position[0], w.particles.position[1])
            .length()
    };
    let vrel = |w: &World| (w.particles.velocity[0] - w.particles.velocity[1]).x;
    let (m_eff, r_eff, e_eff) = pair_params();
    let damping_power = |w: &World| -> f64 {
        let o = overlap(w);
        if o <= 0.0 {
            return 0.0;
        }
        let a = hertz_contact_radius(r_eff, o);
        damping * a * m_eff * vrel(w).powi(2)
    };
    let (ke0, v0) = (ke(&w), vrel(&w));
    let mut prev = overlap(&w);
    let (mut t_in, mut t_out) = (None, None);
    let mut max_err: f64 = 0.0;
    let mut work = 0.0;
    let mut p_prev = damping_power(&w);
    for _ in 0..2_000_000 {
        w.step()?;
        let o = overlap(&w);
        let u = 8.0 / 15.0 * e_eff * r_eff.sqrt() * o.max(0.0).powf(2.5);
        max_err = max_err.max(((ke(&w) + u) - ke0).abs() / ke0);
        let p = damping_power(&w);
        work += 0.5 * (p + p_prev) * dt;
        p_prev = p;
        let t = w.time();
        if prev < 0.0 && o >= 0.0 && t_in.is_none() {
            t_in = Some(t - dt * o / (o - prev));
        }
        if prev >= 0.0 && o < 0.0 && t_in.is_some() {
            t_out = Some(t - dt * o / (o - prev));
        }
        prev = o;
        // Stop well after separation (and past any JKR neck).
        if t_out.is_some() && w.dem.as_ref().is_some_and(|d| d.history.is_empty()) {
            break;
        }
    }
    let (Some(t_in), Some(t_out)) = (t_in, t_out) else {
        return Err("the pair never completed its impact".into());
    };
    Ok(Impact {
        duration: t_out - t_in,
        restitution: (vrel(&w) / v0).abs(),
        energy_error: (ke(&w) - ke0) / ke0,
        max_energy_error: max_err,
        damping_work: work,
        kinetic_energy: ke0,
        dt,
    })
}

/// Case 6: Hertz head-on impact without damping at 0.1 m/s over a ladder of DEM steps.
pub(crate) fn hertz_cases(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let v = 0.1;
    let (m, r, e) = pair_params();
    let tc = hertz_contact_time(m, r, e, v);
    let mut duration = Case::new(
        "6a",
        "Hertz impact: contact duration",
        "|t_c / (2.868 (m²/(R E² v))^{1/5}) − 1|",
        "Δt / t_c",
        0.01,
    );
    duration.note = "The duration comes from the overlap's zero crossings, interpolated \
                     linearly between steps; below Δt = t_c/50 it sits at the 1e-4 level of \
                     the analytic constant 2.868 (quoted to four figures), so no order is \
                     expected."
        .into();
    let mut energy = Case::new(
        "6b",
        "Hertz impact: energy during contact",
        "max over the impact of |KE + U_Hertz − E0| / E0",
        "Δt / t_c",
        1e-3,
    );
    energy.expected_order = Some((1.8, 2.3));
    energy.monotone = true;
    energy.note = "Velocity Verlet is symplectic and second order: the energy error during \
                   contact falls as Δt², and the restitution is 1 after it."
        .into();
    let fractions: &[f64] = match mode {
        Mode::Quick => &[0.05, 0.02, 0.01, 0.005],
        Mode::Full => &[0.05, 0.02, 0.01, 0.005, 0.0025],
    };
    for &f in fractions {
        let (imp, s) = timed(|| impact(&pair_scene(AdhesionModel::Hertz, 0.0, 0.0, v, f, 1e-8)));
        let imp = imp?;
        let setting = format!("Δt = {:.3e} s (t_c/{:.0})", imp.dt, tc / imp.dt);
        duration.rungs.push(Rung {
            setting: setting.clone(),
            param: imp.dt / tc,
            error: (imp.duration / tc - 1.0).abs(),
            seconds: s,
            detail: format!("restitution {:.6}", imp.restitution),
        });
        energy.rungs.push(Rung {
            setting,
            param: imp.dt / tc,
            error: imp.max_energy_error,
            seconds: s,
            detail: format!("KE change after the impact {:.2e}", imp.energy_error),
        });
        energy.checks.push((
            format!(
                "restitution 1 within 1e-3 at Δt = t_c/{:.0} ({:.6})",
                tc / imp.dt,
                imp.restitution
            ),
            (imp.restitution - 1.0).abs() < 1e-3,
        ));
    }
    Ok(vec![duration, energy])
}

/// Case 7: the quasi-static JKR curve in closed form over 27 materials (R 1e-7…1e-3 m,
/// E 1e2…1e11 Pa, γ 1e-9…1e-1 J/m²) and 400 overlaps each from δ_c to 100 |δ_c|.
pub(crate) fn jkr_curve_case(_mode: Mode) -> Result<Vec<Case>, CaseError> {
    let mut c = Case::new(
        "7",
        "Quasi-static JKR curve",
        "max relative residual of δ = a²/R − 2√(πγa/E), of F(δ_c) = −3πγR, of F(a0) = 0 and of the DMT pull-off 4πγR",
        "-",
        1e-9,
    );
    c.note = "Closed form (no ladder): the contact radius is the real root of the JKR quartic in \
              scaled units, so the residuals are round-off."
        .into();
    let ((err, breaks, forms), s) = timed(|| {
        let mut err: f64 = 0.0;
        let (mut breaks, mut forms) = (true, true);
        for r in [1e-7, 1.5e-6, 1e-3] {
            for e in [1e2, 1e5, 1e11] {
                for g in [1e-9, 1e-3, 1e-1] {
                    let dc = jkr_critical_overlap(e, r, g);
                    for k in 0..400 {
                        // From δ_c to 100 |δ_c|, denser near δ_c.
                        let x = k as f64 / 399.0;
                        let delta = dc + (101.0 * x * x * x) * dc.abs();
                        let a = jkr_contact_radius(e, r, g, delta);
                        let back = a * a / r - 2.0 * (PI * g * a / e).sqrt();
                        err = err.max((back - delta).abs() / delta.abs().max(dc.abs()));
                    }
                    let pull = jkr_force(e, r, g, dc).0;
                    err = err.max((pull + 3.0 * PI * g * r).abs() / (3.0 * PI * g * r));
                    let a0 = jkr_zero_force_radius(e, r, g);
                    err = err.max((a0 / (9.0 * PI * g * r * r / e).powf(1.0 / 3.0) - 1.0).abs());
                    err = err.max(jkr_force_from_radius(e, r, g, a0).abs() / (3.0 * PI * g * r));
                    err = err.max((dmt_pull_off_force(g, r) / (4.0 * PI * g * r) - 1.0).abs());
                    // The law: a new pair forms only at δ ≥ 0; a formed one holds to δ_c.
                    let law = ContactLaw {
                        model: NormalModel::Jkr,
                        e_eff: e,
                        gamma: g,
                        damping: 0.0,
                        friction: 0.0,
                        tangential_stiffness: 0.0,
                        rolling_friction: 0.0,
                        jkr_reference: None,
                    };
                    forms &= law.normal_contact(r, 0.5 * dc, false).is_none()
                        && law.normal_contact(r, 0.0, false).is_some();
                    breaks &= law.normal_contact(r, 0.999 * dc, true).is_some()
                        && law.normal_contact(r, 1.001 * dc, true).is_none();
                }
            }
        }
        (err, breaks, forms)
    });
    c.rungs.push(Rung {
        setting: "closed form, 27 materials × 400 overlaps".into(),
        param: 1.0,
        error: err,
        seconds: s,
        detail: String::new(),
    });
    c.checks
        .push(("a new contact forms only at δ ≥ 0 (not at δ_c/2)".into(), forms));
    // Through the stepper: a slow impact traverses the tensile branch δ_c < δ < 0 only when
    // separating, so the hysteresis costs ∫_{δc}^{0} −F dδ (Simpson quadrature of the law).
    let (gamma, v) = (1e-7, 1e-3);
    let (m, r, e) = pair_params();
    let dc = jkr_critical_overlap(e, r, gamma);
    let loss = crate::exact::simpson(|d| -jkr_force(e, r, gamma, d).0, dc, 0.0, 2000);
    let mut last_error = f64::INFINITY;
    for fraction in [0.002, 0.0005] {
        let imp = impact(&pair_scene(AdhesionModel::Jkr, gamma, 0.0, v, fraction, 1e-8))?;
        let measured = -imp.energy_error * 0.5 * m * v * v;
        // The force jumps at δ = 0 (to −8/3 πγR) and at δ_c (from −3πγR): a step resolves each
        // jump only to the distance v·dt, which bounds the discrete error of the loss.
        let tol = (8.0 / 3.0 + 3.0) * PI * gamma * r * v * imp.dt;
        let err = (measured - loss).abs();
        c.checks.push((
            format!(
                "a slow JKR impact (1 mm/s, Δt = {:.1e} s) loses {measured:.4e} J against the tensile branch's {loss:.4e} J, within the jump bound {tol:.1e} J and closer than at the coarser step",
                imp.dt
            ),
            err < tol && err < last_error,
        ));
        last_error = err;
    }
    c.checks.push((
        "a formed contact holds at 0.999 δ_c and breaks at 1.001 δ_c".into(),
        breaks,
    ));
    Ok(vec![c])
}

/// Case 8: viscoelastic damping. The kinetic energy an impact loses against the work of the
/// damping force over a ladder of steps; restitution monotone in η_n0 as a check.
pub(crate) fn damping_case(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let v = 0.1;
    let (m, r, e) = pair_params();
    let tc = hertz_contact_time(m, r, e, v);
    let mut c = Case::new(
        "8",
        "Viscoelastic damping: energy lost equals the damping work",
        "|ΔKE − W_damp| / ΔKE at η_n0 = 1e12 1/(m·s) (restitution ≈ 0.5)",
        "Δt / t_c",
        5e-3,
    );
    c.monotone = true;
    c.expected_order = Some((0.8, 1.2));
    c.note = "W_damp = ∫ η_n0 a m v_n² dt is measured by the trapezoid rule over the steps from \
              the end-of-step velocities, while the integrator evaluates the damping force with \
              the half-step velocity: the measured balance converges at first order in Δt (the \
              integrator itself is second order, case 6b). The tolerance 5e-3 is the first-order \
              error bound at Δt = t_c/200."
        .into();
    let fractions: &[f64] = match mode {
        Mode::Quick => &[0.05, 0.02, 0.01, 0.005],
        Mode::Full => &[0.05, 0.02, 0.01, 0.005, 0.0025],
    };
    for &f in fractions {
        let (imp, s) = timed(|| impact(&pair_scene(AdhesionModel::Hertz, 0.0, 1e12, v, f, 1e-8)));
        let imp = imp?;
        let lost = -imp.energy_error * imp.kinetic_energy;
        c.rungs.push(Rung {
            setting: format!("Δt = {:.3e} s (t_c/{:.0})", imp.dt, tc / imp.dt),
            param: imp.dt / tc,
            error: (lost - imp.damping_work).abs() / lost,
            seconds: s,
            detail: format!(
                "restitution {:.4}, ΔKE {lost:.4e} J, W_damp {:.4e} J",
                imp.restitution, imp.damping_work
            ),
        });
    }
    let mut last = f64::INFINITY;
    let mut seq = Vec::new();
    let mut monotone = true;
    for eta in [0.0, 1e10, 1e11, 1e12, 1e13] {
        let e = impact(&pair_scene(AdhesionModel::Hertz, 0.0, eta, v, 0.01, 1e-8))?.restitution;
        monotone &= e < last && e > 0.0 && e <= 1.0 + 1e-3;
        last = e;
        seq.push(format!("{e:.4}"));
    }
    c.checks.push((
        format!(
            "restitution falls monotonically for η_n0 = 0, 1e10 … 1e13: {}",
            seq.join(", ")
        ),
        monotone,
    ));
    Ok(vec![c])
}

/// Case 9: the Coulomb cap of a sliding contact (law level, Hertz and JKR), and a sphere
/// sliding on a wall reaching the rolling speed (through the stepper).
pub(crate) fn tangential_cases(mode: Mode) -> Result<Vec<Case>, CaseError> {
    let mut cap = Case::new(
        "9a",
        "Tangential: a sliding contact obeys the Coulomb cap",
        "max over a loading history of (|F_t| − μ_t F_n0)⁺ / (μ_t F_n0), and |F_t − μ_t F_n0| / (μ_t F_n0) once sliding",
        "-",
        1e-12,
    );
    cap.note = "Law level: a fixed overlap, a constant tangential velocity; the spring loads \
                until the cap F_n0 = |F_ne + 2 F_pull-off| and then slides at it."
        .into();
    let ((err, stuck_first), s) = timed(|| {
        let (m, r, e) = pair_params();
        let g_eff = effective_shear_modulus(E, NU, E, NU);
        let mut err: f64 = 0.0;
        let mut stuck_first = true;
        for model in [NormalModel::Hertz, NormalModel::Jkr] {
            let law = ContactLaw {
                model,
                e_eff: e,
                gamma: 1e-4,
                damping: 0.0,
                friction: 0.3,
                tangential_stiffness: 8.0 * g_eff,
                rolling_friction: 0.0,
                jkr_reference: None,
            };
            let delta = 2e-8;
            let body = |v: DVec3| Body {
                velocity: v,
                angular_velocity: DVec3::ZERO,
                radius: D / 2.0,
                mass: 2.0 * m,
            };
            let (bi, bj) = (body(DVec3::new(0.0, 0.0, 1e-3)), body(DVec3::ZERO));
            let r_ij = DVec3::new(D - delta, 0.0, 0.0);
            let mut state = ContactState {
                touching: true,
                ..ContactState::default()
            };
            let normal = law.normal_contact(r, delta, true).map_or(f64::NAN, |n| n.force);
            let limit = law.friction * (normal + 2.0 * law.pull_off_force(r)).abs();
            let mut first = None;
            for k in 0..4000 {
                let f = law.pair_forces(&mut state, r_ij, &bi, &bj, 1e-7);
                let ft = (f.force - f.force.dot(DVec3::X) * DVec3::X).length();
                err = err.max((ft - limit).max(0.0) / limit);
                if first.is_none() && ft >= limit * (1.0 - 1e-12) {
                    first = Some(k);
                }
                if k == 3999 {
                    err = err.max((ft - limit).abs() / limit);
                }
            }
            // It must stick (load elastically) before it slides.
            stuck_first &= first.is_some_and(|k| k > 10);
        }
        (err, stuck_first)
    });
    cap.rungs.push(Rung {
        setting: "Hertz and JKR, μ_t = 0.3, 4000 steps of 0.1 µs at 1 mm/s".into(),
        param: 1.0,
        error: err,
        seconds: s,
        detail: String::new(),
    });
    cap.checks.push((
        "the contact sticks (loads elastically) before it slides".into(),
        stuck_first,
    ));

    let mut roll = Case::new(
        "9b",
        "A sphere sliding on a plane reaches 5/7 of its speed",
        "|v / v_pred − 1|, v_pred = v0/(1 + I/(m l²)) with the lever l = R − δ_eq (5/7 at l = R)",
        "Δt / t_c",
        1e-3,
    );
    roll.note = "The sphere is held on the wall by DMT adhesion at its equilibrium overlap; \
                 angular momentum about the contact point is conserved through the sliding \
                 phase, so the final speed is exact up to the lever. What remains (a few 1e-6) is \
                 the residual oscillation of the damped tangential spring inside the averaging \
                 window (the mean slip is of the same size), not a discretisation error: it does \
                 not fall with Δt, and no order is expected."
        .into();
    let fractions: &[f64] = match mode {
        Mode::Quick => &[0.05],
        Mode::Full => &[0.05, 0.02, 0.01],
    };
    for &f in fractions {
        let (res, s) = timed(|| rolling(f));
        let (v_ratio, want_ratio, slip, dt_over_tc) = res?;
        roll.rungs.push(Rung {
            setting: format!("Δt = t_c/{:.0}", 1.0 / dt_over_tc),
            param: dt_over_tc,
            error: (v_ratio / want_ratio - 1.0).abs(),
            seconds: s,
            detail: format!(
                "v/v0 = {v_ratio:.5} (5/7 = {:.5}, with the lever {want_ratio:.5}), slip {slip:.1e} v0",
                5.0 / 7.0
            ),
        });
        roll.checks.push((
            format!(
                "rolling without slip (|slip| < 1e-3 v0) at t_c/{:.0}",
                1.0 / dt_over_tc
            ),
            slip.abs() < 1e-3,
        ));
        roll.checks.push((
            format!("v/v0 within 0.01 of 5/7 at t_c/{:.0}", 1.0 / dt_over_tc),
            (v_ratio - 5.0 / 7.0).abs() < 0.01,
        ));
    }
    Ok(vec![cap, roll])
}

/// The sliding sphere at DEM step `fraction` of the contact time:
/// (v/v0, predicted v/v0, slip/v0, Δt/t_c).
fn rolling(fraction: f64) -> Result<(f64, f64, f64, f64), CaseError> {
    let r = D / 2.0;
    let v0 = 1e-3;
    let gamma = 1e-5;
    // DMT wall adhesion loads the contact; start at the equilibrium overlap, where the Hertz
    // force balances the pull-off 4πγR: δ_eq = (3πγ√R/E)^{2/3}, lever l = R − δ_eq.
    let e_wall = effective_modulus(E, NU, E, NU);
    let delta_eq = floc_dem_contact::dmt::dmt_zero_force_overlap(e_wall, r, gamma);
    let l = r - delta_eq;
    let scene = Scene {
        name: "slide".into(),
        domain: Domain {
            size: [6e-5, 3e-5, 6e-5],
            periodic: [true, false, true],
        },
        fluid: None,
        walls: Some(Walls {
            layers: None,
            top: TopWall::AtRest,
        }),
        solids: Some(Solids {
            amount: Amount::Count(1),
            young_modulus: E,
            poisson_ratio: NU,
            adhesion: AdhesionModel::Dmt,
            surface_energy: SurfaceEnergy::Gamma(gamma),
            normal_damping: 1e12,
            friction: 0.3,
            wall_contact: WallContact {
                enabled: true,
                adhesion: true,
                young_modulus: None,
            },
            placement: Placement::Explicit(vec![Primary {
                position: [3e-5, l, 3e-5],
                velocity: [v0, 0.0, 0.0],
                ..Primary::default()
            }]),
            ..Solids::default()
        }),
        dem: Dem {
            contact_step_fraction: fraction,
            impact_velocity: Some(v0),
            rotation: true,
        },
        time: Time {
            end: End::Steps(u64::MAX),
            ..Time::default()
        },
        ..Scene::default()
    };
    let mut w = World::new(&scene)?;
    let m = 1000.0 * PI * D * D * D / 6.0;
    let tc = hertz_contact_time(m, r, e_wall, v0);
    // Sliding ends after (2/7) v0 / (μ F_n0 / m) ≈ 1e-7 s; average over 20 to 40 µs.
    let (mut sum_v, mut sum_slip, mut n) = (0.0, 0.0, 0.0);
    while w.time() < 4e-5 {
        w.step()?;
        if w.time() > 2e-5 {
            let v = w.particles.velocity[0].x;
            let y = w.particles.position[0].y;
            sum_v += v;
            sum_slip += v + w.particles.angular_velocity[0].z * y;
            n += 1.0;
        }
    }
    let (v, slip) = (sum_v / n, sum_slip / n);
    // Angular momentum about the contact point is conserved: v = v0 / (1 + I/(m l²)).
    let want = v0 / (1.0 + 0.4 * r * r / (l * l));
    Ok((v / v0, want / v0, slip / v0, w.dt() / tc))
}
