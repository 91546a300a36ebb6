//! DEM verification (spec verification.md cases 6–9, 13) through the real stepper.

use std::f64::consts::PI;

use floc_core::scene::*;
use floc_core::{DVec3, Scene};
use floc_coupling::World;
use floc_dem_contact::jkr::{jkr_critical_overlap, jkr_force};
use floc_dem_contact::{effective_modulus, hertz::hertz_contact_time};

const D: f64 = 6e-6;
const E: f64 = 1e5;
const NU: f64 = 0.33;

/// Two primaries meeting head-on along x at relative speed `v`.
fn pair_scene(model: AdhesionModel, gamma: f64, damping: f64, v: f64, fraction: f64, gap: f64) -> Scene {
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
                },
                Primary {
                    position: [3e-5 + D / 2.0 + gap / 2.0, c, c],
                    velocity: [-v / 2.0, 0.0, 0.0],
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

struct Impact {
    /// Contact duration from the overlap's zero crossings (linear interpolation), s.
    duration: f64,
    /// |v_rel after| / |v_rel before|.
    restitution: f64,
    /// Relative kinetic-energy change over the whole impact.
    energy_error: f64,
    /// Largest |KE + U_Hertz − E0| / E0 during the impact (U = (8/15) E √R δ^{5/2}).
    max_energy_error: f64,
    dt: f64,
}

fn impact(scene: &Scene) -> Impact {
    let mut w = World::new(scene).unwrap();
    let dt = w.dt();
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
    let (ke0, v0) = (ke(&w), vrel(&w));
    let mut prev = overlap(&w);
    let (mut t_in, mut t_out) = (None, None);
    let (_, r_eff, e_eff) = pair_params();
    let mut max_err: f64 = 0.0;
    for _ in 0..2_000_000 {
        w.step().unwrap();
        let o = overlap(&w);
        let u = 8.0 / 15.0 * e_eff * r_eff.sqrt() * o.max(0.0).powf(2.5);
        max_err = max_err.max(((ke(&w) + u) - ke0).abs() / ke0);
        let t = w.time();
        if prev < 0.0 && o >= 0.0 && t_in.is_none() {
            t_in = Some(t - dt * o / (o - prev));
        }
        if prev >= 0.0 && o < 0.0 && t_in.is_some() {
            t_out = Some(t - dt * o / (o - prev));
        }
        prev = o;
        // Stop well after separation (and past any JKR neck).
        if t_out.is_some() && w.dem.as_ref().unwrap().history.is_empty() {
            break;
        }
    }
    Impact {
        duration: t_out.unwrap() - t_in.unwrap(),
        restitution: (vrel(&w) / v0).abs(),
        energy_error: (ke(&w) - ke0) / ke0,
        max_energy_error: max_err,
        dt,
    }
}

fn pair_params() -> (f64, f64, f64) {
    let m = 1000.0 * PI * D * D * D / 6.0;
    (m / 2.0, D / 4.0, effective_modulus(E, NU, E, NU))
}

#[test]
fn hertz_impact_duration_restitution_and_second_order_energy() {
    let v = 0.1;
    let (m, r, e) = pair_params();
    let tc = hertz_contact_time(m, r, e, v);
    let mut errors = Vec::new();
    for fraction in [0.02, 0.01, 0.005] {
        let imp = impact(&pair_scene(AdhesionModel::Hertz, 0.0, 0.0, v, fraction, 1e-8));
        assert!(
            (imp.duration - tc).abs() < 0.01 * tc,
            "fraction {fraction}: t_c {} vs {tc}",
            imp.duration
        );
        assert!(
            (imp.restitution - 1.0).abs() < 1e-3,
            "restitution {}",
            imp.restitution
        );
        errors.push((imp.dt, imp.max_energy_error));
        eprintln!(
            "dt = {:.3e} s: t_c error {:.2e}, energy error during contact {:.3e}, after {:.3e}",
            imp.dt,
            imp.duration / tc - 1.0,
            imp.max_energy_error,
            imp.energy_error
        );
    }
    // Velocity Verlet: the energy error during contact is second order in dt.
    for w in errors.windows(2) {
        let order = (w[0].1 / w[1].1).ln() / (w[0].0 / w[1].0).ln();
        assert!(
            order > 1.8 && order < 2.3,
            "energy error order {order:.2} (errors {errors:?})"
        );
    }
}

#[test]
fn restitution_falls_monotonically_with_damping() {
    let mut last = f64::INFINITY;
    for eta in [0.0, 1e10, 1e11, 1e12, 1e13] {
        let e = impact(&pair_scene(AdhesionModel::Hertz, 0.0, eta, 0.1, 0.01, 1e-8)).restitution;
        eprintln!("eta_n0 = {eta:e}: restitution {e:.5}");
        assert!(e < last, "restitution {e} at η_n0 = {eta:e} is not below {last}");
        assert!(e > 0.0 && e <= 1.0 + 1e-3);
        last = e;
    }
}

#[test]
fn jkr_hysteresis_costs_the_area_of_the_tensile_branch() {
    // Slow impact: the adhesive loss is a visible part of the kinetic energy.
    let (gamma, v) = (1e-7, 1e-3);
    let (m, r, e) = pair_params();
    let ke0 = 0.5 * m * v * v;
    // Energy lost: the tensile branch δ_c < δ < 0 is traversed only when separating, so the
    // loss is ∫_{δc}^{0} −F dδ (Simpson quadrature of the law itself).
    let dc = jkr_critical_overlap(e, r, gamma);
    let n = 2000;
    let h = -dc / n as f64;
    let loss: f64 = (0..=n)
        .map(|k| {
            let w = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            -w * jkr_force(e, r, gamma, dc + k as f64 * h).0
        })
        .sum::<f64>()
        * h
        / 3.0;
    let mut last_error = f64::INFINITY;
    for fraction in [0.002, 0.0005] {
        let imp = impact(&pair_scene(AdhesionModel::Jkr, gamma, 0.0, v, fraction, 1e-8));
        let measured = -imp.energy_error * ke0;
        // The force jumps at δ = 0 (to −8/3 πγR) and at δ_c (from −3πγR): a step resolves each
        // jump only to the distance v·dt, which bounds the discrete error of the loss.
        let tol = (8.0 / 3.0 + 3.0) * PI * gamma * r * v * imp.dt;
        eprintln!(
            "dt = {:.2e}: JKR loss measured {measured:.4e} J, predicted {loss:.4e} J ({:.2} % of KE), bound {tol:.2e}",
            imp.dt,
            100.0 * loss / ke0
        );
        assert!(
            (measured - loss).abs() < tol,
            "measured {measured:e} vs {loss:e} ± {tol:e}"
        );
        assert!(
            (measured - loss).abs() < last_error,
            "the error must fall with the step"
        );
        last_error = (measured - loss).abs();
    }
}

#[test]
fn sliding_sphere_on_a_wall_reaches_five_sevenths_of_its_speed() {
    let r = D / 2.0;
    let v0 = 1e-3;
    let gamma = 1e-5;
    // DMT wall adhesion loads the contact; start at the equilibrium overlap, where the Hertz
    // force balances the pull-off 4πγR: δ_eq = (3πγ√R/E)^{2/3}, lever l = R − δ_eq.
    let e_wall = effective_modulus(E, NU, E, NU);
    let delta_eq = (3.0 * PI * gamma * r.sqrt() / e_wall).powf(2.0 / 3.0);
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
            }]),
            ..Solids::default()
        }),
        dem: Dem {
            contact_step_fraction: 0.02,
            impact_velocity: Some(v0),
            rotation: true,
        },
        time: Time {
            end: End::Steps(u64::MAX),
            ..Time::default()
        },
        ..Scene::default()
    };
    let mut w = World::new(&scene).unwrap();
    // Sliding ends after (2/7) v0 / (μ F_n0 / m) ≈ 1e-7 s; average over 20 to 40 µs.
    let (mut sum_v, mut sum_slip, mut n) = (0.0, 0.0, 0.0);
    while w.time() < 4e-5 {
        w.step().unwrap();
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
    eprintln!(
        "rolling: v/v0 = {:.5} (5/7 = {:.5}, with lever l: {:.5}), slip {:.2e} m/s",
        v / v0,
        5.0 / 7.0,
        want / v0,
        slip
    );
    assert!((v - want).abs() < 1e-3 * v0, "v/v0 = {} vs {}", v / v0, want / v0);
    assert!((v / v0 - 5.0 / 7.0).abs() < 0.01);
    assert!(slip.abs() < 1e-3 * v0, "still slipping: {slip:e}");
}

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
            w.derived.binding,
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
        },
        Primary {
            position: [D / 2.0 - 1e-9, 2e-5, 2e-5],
            velocity: [0.0; 3],
        },
        Primary {
            position: [2e-5, 1e-5, 3.5e-5],
            velocity: [0.0; 3],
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
