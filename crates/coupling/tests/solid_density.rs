//! `sph.solid_density: Continuity`: a primary of the boundary-particle coupling integrates its
//! SPH density as the fluid does, dρ_s/dt = Σ_fluid j m_j v_sj·∇W_sj. That rate is the time
//! derivative of the fluid's kernel sum at the primary, Σ_s = Σ_j m_j W(|x_s − x_j|), so
//! ρ_s − Σ_s keeps its initial value along the primary's path, up to the time integration's
//! error, which falls with the step. The default, `Extrapolated`, holds ρ_s at the fluid's
//! Shepard average instead.

use floc_core::{ParticleKind, Scene};
use floc_coupling::World;

/// The reference cell with the boundary-particle coupling, `density` the primaries' key and
/// the step `dt` (s); run to `t_end` (s).
fn run(density: &str, dt: f64, t_end: f64) -> (World, Vec<f64>) {
    let scene = Scene::embedded_default()
        .with_override("coupling.hydrodynamics=Some(BoundaryParticles)")
        .unwrap()
        .with_override(&format!("sph.solid_density={density}"))
        .unwrap()
        .with_override(&format!("time.dt=Fixed({dt:e})"))
        .unwrap();
    let mut w = World::new(&scene).unwrap();
    let start = offsets(&w);
    while w.time() < t_end - 0.5 * dt {
        w.step().unwrap();
    }
    (w, start)
}

/// ρ_s − Σ_s of every primary, kg/m³.
fn offsets(w: &World) -> Vec<f64> {
    let p = &w.particles;
    let b = &w.derived.sim_box;
    let sph = w.sph.as_ref().unwrap();
    let h = sph.support();
    let fluid = p.indices_of(ParticleKind::Fluid);
    p.indices_of(ParticleKind::Solid)
        .into_iter()
        .map(|s| {
            let sum: f64 = fluid
                .iter()
                .map(|&j| (b.separation(p.position[s], p.position[j]).length(), j))
                .filter(|&(r, _)| r < h)
                .map(|(r, j)| p.mass[j] * sph.kernel_value(r))
                .sum();
            p.density[s] - sum
        })
        .collect()
}

/// The largest change of ρ_s − Σ_s over the primaries, kg/m³, and the largest change of ρ_s.
fn drift(w: &World, start: &[f64], rho0: f64) -> (f64, f64) {
    let p = &w.particles;
    let solids = p.indices_of(ParticleKind::Solid);
    let d = offsets(w)
        .iter()
        .zip(start)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let r = solids
        .iter()
        .map(|&s| (p.density[s] - rho0).abs())
        .fold(0.0, f64::max);
    (d, r)
}

#[test]
fn a_continuity_density_follows_the_fluid_kernel_sum_along_the_path() {
    // 0.01 s is about 2 strains of the reference cell: every primary has moved through the
    // lattice by a good part of a spacing, which changes Σ_s by percents.
    let (t_end, rho0) = (0.01, 1000.0);
    let dt = 3.0e-6;
    let (coarse, start) = run("Continuity", dt, t_end);
    let (fine, start_fine) = run("Continuity", dt / 2.0, t_end);
    let (d1, r1) = drift(&coarse, &start, rho0);
    let (d2, _) = drift(&fine, &start_fine, rho0);
    eprintln!("ρ_s − Σ_s drift: {d1:.3e} kg/m³ at Δt, {d2:.3e} at Δt/2; largest |ρ_s − ρ0| {r1:.3e}");
    // The density moves with Σ_s (by far more than it drifts from it) …
    assert!(
        r1 > 1.0,
        "the primaries' density hardly moved ({r1} kg/m³): the test shows nothing"
    );
    assert!(
        d1 < 0.05 * r1,
        "ρ_s − Σ_s drifted by {d1} kg/m³ against a change of ρ_s of {r1}"
    );
    // … and what drift there is is the integration's: halving the step shrinks it by at
    // least 1.5 (first order or better).
    assert!(
        d2 < d1 / 1.5,
        "the drift does not converge with the step: {d1} at Δt, {d2} at Δt/2"
    );
}

#[test]
fn an_extrapolated_density_is_not_integrated() {
    let (w, _) = run("Extrapolated", 3.0e-6, 2e-3);
    let (c, _) = run("Continuity", 3.0e-6, 2e-3);
    let solids = w.particles.indices_of(ParticleKind::Solid);
    let differ = solids
        .iter()
        .filter(|&&s| w.particles.density[s] != c.particles.density[s])
        .count();
    assert_eq!(differ, solids.len(), "the key changed no primary's density");
}

#[test]
fn a_continuity_density_needs_the_primaries_in_the_sums() {
    let scene = Scene::embedded_default()
        .with_override("coupling.hydrodynamics=Some(Stokes)")
        .unwrap()
        .with_override("sph.solid_density=Continuity")
        .unwrap();
    let e = match World::new(&scene) {
        Ok(_) => panic!("a continuity density with the Stokes coupling was accepted"),
        Err(e) => e,
    };
    assert!(e.to_string().contains("sph.solid_density"), "{e}");
}
