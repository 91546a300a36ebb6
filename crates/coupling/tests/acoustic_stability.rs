//! The time integration of the density against the acoustic modes of the weakly compressible
//! fluid (docs/model.md, "Time integration").
//!
//! The sums at the end of a step need the density before their own rate exists. Taken at the
//! half-step density (the LAMMPS `fix sph` scheme, floc's before), the pressure lags the
//! motion by half a step and every acoustic mode grows by 1 + (ωΔt)²/4 a step, which only the
//! physical viscosity holds back: the scheme is stable while c0² Δt ≲ 2ν, and the reference
//! cell at Re 150 with c0 = 10 U (c0² Δt ≈ 22 ν) blew up in 900 steps. The Adams–Bashforth
//! predictor of [`floc_coupling::density_predictor`] adds no energy to any mode with ωΔt
//! below about 0.75.

use floc_core::scene::*;
use floc_core::{ParticleKind, Scene};
use floc_coupling::{density_predictor, World};

/// Steps a linear acoustic mode, ρ̇ = −ω v, v̇ = ω ρ (ρ and v scaled to one amplitude), in
/// the stepper's order: kick and velocity estimate, the density the sums see, the sums (the
/// rate from the velocity estimate, the force from that density), kick, the step's end
/// density. `predict(ρ, ρ̇, ρ̇_before, Δt)` gives (half-step density, density of the sums).
/// Returns the largest amplitude √(ρ² + v²) over `steps` steps from amplitude 1.
fn largest_amplitude(omega_dt: f64, steps: usize, predict: impl Fn(f64, f64, f64, f64) -> (f64, f64)) -> f64 {
    let (dt, w) = (1.0, omega_dt);
    let (mut rho, mut v) = (1.0, 0.0);
    let (mut force, mut rate) = (w * rho, -w * v);
    let mut previous = rate;
    let mut largest: f64 = 1.0;
    for _ in 0..steps {
        let v_est = v + force * dt;
        v += 0.5 * dt * force;
        let (half, seen) = predict(rho, rate, previous, dt);
        previous = rate;
        force = w * seen;
        rate = -w * v_est;
        v += 0.5 * dt * force;
        rho = half + 0.5 * dt * rate;
        largest = largest.max((rho * rho + v * v).sqrt());
    }
    largest
}

/// The half-step density of the LAMMPS scheme: the sums see ρ + (Δt/2) ρ̇.
fn half_step(rho: f64, rate: f64, _previous: f64, dt: f64) -> (f64, f64) {
    let half = rho + 0.5 * dt * rate;
    (half, half)
}

#[test]
fn the_predictor_adds_no_energy_to_an_acoustic_mode_and_the_half_step_density_does() {
    // At ωΔt from 0.05 to 0.7 (the fluid's acoustic step puts its modes there).
    // Predictor, 20 000 steps: neutral (its spectral radius is 1 to 1e-10 below ωΔt = 0.75), so the
    // amplitude stays within the round-off and the bounded oscillation of the scheme's
    // non-normal start-up (at most 1.19, at ωΔt = 0.7). Half step: it grows by
    // (1 + (ωΔt)²/4) a step: over 2 000 steps by 3.5 at ωΔt = 0.05, by 1e100 at 0.7.
    for omega_dt in [0.05, 0.1, 0.3, 0.5, 0.7] {
        let predicted = largest_amplitude(omega_dt, 20_000, density_predictor);
        assert!(
            predicted < 1.3,
            "ωΔt = {omega_dt}: the predictor's mode grew to {predicted}"
        );
        let lagged = largest_amplitude(omega_dt, 2_000, half_step);
        let growth = (2_000.0 * (omega_dt * omega_dt / 4.0_f64).ln_1p()).exp();
        assert!(
            lagged > 0.5 * growth,
            "ωΔt = {omega_dt}: the half-step scheme's mode reached only {lagged}, theory {growth:e}"
        );
    }
}

#[test]
fn the_predictor_is_second_order_and_integrates_the_trapezoidal_density() {
    // With ρ̇ linear in time (ρ̇(t) = a + b t), the extrapolated density at t + Δt is exact and
    // the half-step density is ρ(t) + (Δt/2) ρ̇(t), so that adding (Δt/2) ρ̇(t + Δt) at the
    // step's end gives the trapezoidal rule.
    let (rho, a, b, dt) = (1003.0, 2.5e3, -4.0e8, 3e-6);
    let (half, predicted) = density_predictor(rho, a, a - b * dt, dt);
    let exact = rho + a * dt + 0.5 * b * dt * dt;
    assert!(
        (predicted - exact).abs() < 1e-12 * rho,
        "{predicted} against {exact}"
    );
    let end = half + 0.5 * dt * (a + b * dt);
    assert!((end - exact).abs() < 1e-12 * rho, "{end} against {exact}");
}

/// The reference cell without solids at Reynolds number `re`, c0 = 10 U (Ma = 0.1), from rest.
fn fluid_cell(re: f64) -> Scene {
    Scene {
        walls: Some(Walls {
            layers: None,
            top: TopWall::Reynolds(re),
        }),
        solids: None,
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

#[test]
fn the_reference_cell_at_re_150_and_mach_0_1_stays_bounded() {
    // It stopped at step 900 (a fluid particle through the bottom wall, Mach 0.78) with the
    // half-step density. 3 000 steps are 1.2 ms, the start-up transient of the impulsive wall
    // and its acoustic wave (about 40 crossings of the gap). Bounds: the largest speed stays
    // within 1.2 U, Mach 0.12, (the wall speed and the transient's overshoot; measured 0.095);
    // the densities stay within Ma = 0.1 of ρ0, the amplitude of the start-up wave U/c0
    // (measured: 0.0065 at most over the first 0.003 s).
    let mut w = World::new(&fluid_cell(150.0)).unwrap();
    let rho0 = w.scene.fluid.as_ref().unwrap().density;
    let mut mach: f64 = 0.0;
    let mut deviation: f64 = 0.0;
    for _ in 0..3000 {
        w.step().unwrap();
        let s = w.sample().fluid.unwrap();
        mach = mach.max(s.max_mach);
        let p = &w.particles;
        for i in 0..p.len() {
            if p.kind[i] == ParticleKind::Fluid {
                deviation = deviation.max((p.density[i] / rho0 - 1.0).abs());
            }
        }
    }
    assert!(mach < 0.12, "largest Mach {mach}");
    assert!(deviation < 0.1, "largest |ρ/ρ0 − 1| = {deviation}");
}
