//! Diagnostic (by hand): resume a checkpoint and watch the lowest fluid density.

use floc_core::ParticleKind;
use floc_coupling::{World, WorldState};

#[test]
#[ignore]
fn watch_lowest_density() {
    let path = std::env::var("FLOC_DIAG_CHECKPOINT").unwrap_or("/tmp/fail10u/checkpoint.json".into());
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let state: WorldState = serde_json::from_value(v["world"].clone()).unwrap();
    let mut w = World::from_state(state).unwrap();
    let h = w.derived.support.unwrap();
    let b = w.derived.sim_box;
    for k in 0..4000 {
        if let Err(e) = w.step() {
            eprintln!("stopped: {e}");
            break;
        }
        if k % 100 == 0 || k > 1400 {
            let p = &w.particles;
            let fl = p.indices_of(ParticleKind::Fluid);
            let (i, rho) = fl
                .iter()
                .map(|&i| (i, p.density[i]))
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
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
