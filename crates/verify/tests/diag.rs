//! Diagnostics (by hand, ignored): resume a checkpoint and watch the lowest fluid density,
//! follow one fluid particle, or watch the mean densities of a run.

use floc_core::{ParticleKind, ParticleStore};
use floc_coupling::{World, WorldState};

/// The fluid particle of lowest density: its index and density.
fn lowest_fluid_density(p: &ParticleStore) -> (usize, f64) {
    p.indices_of(ParticleKind::Fluid)
        .iter()
        .map(|&i| (i, p.density[i]))
        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
}

/// The world of a run's checkpoint file.
fn resume(path: &str) -> World {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let state: WorldState = serde_json::from_value(v["world"].clone()).unwrap();
    World::from_state(state).unwrap()
}

#[test]
#[ignore]
fn watch_lowest_density() {
    let path = std::env::var("FLOC_DIAG_CHECKPOINT").unwrap_or("/tmp/fail10u/checkpoint.json".into());
    let mut w = resume(&path);
    let h = w.derived.support.unwrap();
    let b = w.derived.sim_box;
    for k in 0..4000 {
        if let Err(e) = w.step() {
            eprintln!("stopped: {e}");
            break;
        }
        if k % 100 == 0 || k > 1400 {
            let p = &w.particles;
            let (i, rho) = lowest_fluid_density(p);
            let mut count = [0usize; 3];
            let mut split = [0.0f64; 3];
            let kern = floc_sph::Lucy::new(h);
            let mut solid_v = Vec::new();
            for j in 0..p.len() {
                if j != i && b.separation(p.position[i], p.position[j]).length() < h {
                    count[p.kind[j] as usize] += 1;
                    let r = b.separation(p.position[j], p.position[i]);
                    let d = r.length();
                    if d > 0.0 {
                        use floc_sph::Kernel;
                        let grad = r / d * kern.derivative(d);
                        split[p.kind[j] as usize] += p.mass[j] * (p.velocity[i] - p.velocity[j]).dot(grad);
                    }
                    if p.kind[j] == ParticleKind::Solid {
                        solid_v.push(p.velocity[j] - p.velocity[i]);
                    }
                }
            }
            let rate = w.sph.as_ref().unwrap().density_rate[i];
            eprintln!(
                "step {}: min fluid ρ = {rho:.2} at #{i} y = {:.2e}, rate {rate:.3e}, v = {:?}, neighbours (fluid, wall, solid) = {count:?}, rate split {:.3e} {:.3e} {:.3e}",
                w.step_count(),
                p.position[i].y,
                p.velocity[i],
                split[0],
                split[1],
                split[2]
            );
        }
        if k > 1700 {
            break;
        }
    }
}

/// Resume a checkpoint and follow one fluid particle (stable id `FLOC_DIAG_ID`) until the run
/// stops: its height, velocity, density and what surrounds it.
#[test]
#[ignore]
fn follow_particle() {
    let path = std::env::var("FLOC_DIAG_CHECKPOINT").unwrap_or("/tmp/run1s-b/checkpoint.json".into());
    let id: u64 = std::env::var("FLOC_DIAG_ID").map_or(835, |s| s.parse().unwrap());
    let mut w = resume(&path);
    let h = w.derived.support.unwrap();
    let b = w.derived.sim_box;
    for k in 0..20000 {
        let stop = w.step().err();
        let p = &w.particles;
        let i = (0..p.len()).find(|&i| p.id[i] == id).unwrap();
        if k % 200 == 0 || stop.is_some() || p.position[i].y > 2.0e-4 || p.position[i].y < 0.0 {
            let mut count = [0usize; 3];
            let (mut wall_rho, mut solid_near) = (f64::INFINITY, f64::INFINITY);
            for j in 0..p.len() {
                let d = b.separation(p.position[i], p.position[j]).length();
                if j != i && d < h {
                    count[p.kind[j] as usize] += 1;
                    if p.kind[j] == ParticleKind::Wall {
                        wall_rho = wall_rho.min(p.density[j]);
                    }
                    if p.kind[j] == ParticleKind::Solid {
                        solid_near = solid_near.min(d);
                    }
                }
            }
            let sph = w.sph.as_ref().unwrap();
            eprintln!(
                "step {}: y = {:.4e}, v = ({:.3e}, {:.3e}, {:.3e}), ρ = {:.2}, F/m = {:.3e}, nb (f, w, s) = {count:?}, min wall ρ {wall_rho:.2}, nearest solid {solid_near:.2e}",
                w.step_count(),
                p.position[i].y,
                p.velocity[i].x,
                p.velocity[i].y,
                p.velocity[i].z,
                p.density[i],
                sph.force[i].y / p.mass[i],
            );
        }
        if let Some(e) = stop {
            eprintln!("stopped: {e}");
            break;
        }
    }
}

/// Run the default scene (with `FLOC_DIAG_SET`, `;`-separated overrides) for `FLOC_DIAG_STEPS`
/// steps and print the mean densities of fluid, walls and solids and ⟨n⟩ every 5 000 steps.
#[test]
#[ignore]
fn watch_mean_density() {
    let mut scene = floc_core::Scene::embedded_default();
    for a in std::env::var("FLOC_DIAG_SET")
        .unwrap_or_default()
        .split(';')
        .filter(|s| !s.is_empty())
    {
        scene = scene.with_override(a).unwrap();
    }
    let steps: u64 = std::env::var("FLOC_DIAG_STEPS").map_or(100_000, |s| s.parse().unwrap());
    // Or resume `FLOC_DIAG_CHECKPOINT` (its own scene).
    let mut w = match std::env::var("FLOC_DIAG_CHECKPOINT") {
        Ok(path) => resume(&path),
        Err(_) => World::new(&scene).unwrap(),
    };
    let mean = |w: &World, k: ParticleKind| {
        let p = &w.particles;
        let idx = p.indices_of(k);
        idx.iter().map(|&i| p.density[i]).sum::<f64>() / idx.len().max(1) as f64
    };
    for s in 0..steps {
        if let Err(e) = w.step() {
            eprintln!("stopped: {e}");
            break;
        }
        if s % 5000 == 0 {
            let n = w
                .dem
                .as_ref()
                .map(|d| d.sample(&w.derived.sim_box, &w.particles).summary.n_mean);
            eprintln!(
                "t = {:.4} s: mean ρ fluid {:.2}, walls {:.2}, solids {:.2}, ⟨n⟩ {:?}",
                w.time(),
                mean(&w, ParticleKind::Fluid),
                mean(&w, ParticleKind::Wall),
                mean(&w, ParticleKind::Solid),
                n
            );
        }
    }
}

/// Resume `FLOC_DIAG_CHECKPOINT` and print the contact count, the largest aggregate and the
/// mean fluid density every 10 steps for `FLOC_DIAG_STEPS` steps.
#[test]
#[ignore]
fn watch_contacts() {
    let path = std::env::var("FLOC_DIAG_CHECKPOINT").unwrap_or("/tmp/run1s-c/checkpoint.json".into());
    let steps: u64 = std::env::var("FLOC_DIAG_STEPS").map_or(3000, |s| s.parse().unwrap());
    let mut w = resume(&path);
    for s in 0..steps {
        w.step().unwrap();
        if s % 10 == 0 {
            let d = w.dem.as_ref().unwrap().sample(&w.derived.sim_box, &w.particles);
            let p = &w.particles;
            let fl = p.indices_of(ParticleKind::Fluid);
            let rho = fl.iter().map(|&i| p.density[i]).sum::<f64>() / fl.len() as f64;
            eprintln!(
                "t = {:.6} s: contacts {}, largest {}, aggregates {}, mean fluid ρ {rho:.3}",
                w.time(),
                d.contacts,
                d.summary.largest,
                d.summary.aggregates
            );
        }
    }
}

/// Resumes a Stokes-coupled run's checkpoint and, near step FLOC_DIAG_FROM, prints each step
/// the lowest fluid density, where it is, and the primaries and drag impulses around it.
#[test]
#[ignore]
fn watch_stokes_density() {
    let path = std::env::var("FLOC_DIAG_CHECKPOINT").unwrap_or("/tmp/diag/fail15/checkpoint.json".into());
    let from: u64 = std::env::var("FLOC_DIAG_FROM")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let mut w = resume(&path);
    let b = w.derived.sim_box;
    let h = w.derived.support.unwrap();
    while w.step_count() < from {
        w.step().unwrap();
    }
    for _ in 0..400 {
        let r = w.step();
        let p = &w.particles;
        let (i, rho) = lowest_fluid_density(p);
        let dem = w.dem.as_ref().unwrap();
        let st = dem.stokes.as_ref().unwrap();
        let near: Vec<String> = dem
            .solids
            .iter()
            .enumerate()
            .filter(|&(_, &s)| b.separation(p.position[i], p.position[s]).length() < h)
            .map(|(k, &s)| {
                format!(
                    "k{k} y={:.3e} J={:.2e} L={:.2e} d={:.2e} v={:.2e}",
                    p.position[s].y,
                    st.last_impulse[k].0.length(),
                    st.last_impulse[k].1.length(),
                    st.disturbance[k].velocity.length(),
                    p.velocity[s].length()
                )
            })
            .collect();
        eprintln!(
            "step {} rho_min {:.4} at {} y={:.3e} v={:.3e} | {}",
            w.step_count(),
            rho / 1000.0,
            i,
            p.position[i].y,
            p.velocity[i].length(),
            near.join("; ")
        );
        if r.is_err() {
            eprintln!("{r:?}");
            break;
        }
    }
}
