//! Scratch diagnostics for the Stokes coupling (ignored).
use floc_core::scene::*;
use floc_core::{DVec3, ParticleKind, Scene};
use floc_coupling::World;

fn lone(model: Hydrodynamics, c0: f64, periodic_cube: Option<f64>, g: [f64; 3], v0: [f64; 3]) -> Scene {
    let mut s = Scene::default();
    s.coupling.hydrodynamics = Some(model);
    s.sph.sound_speed = SoundSpeed::Fixed(c0);
    let mut pos = [3.0e-5, 1.0e-4, 3.0e-5];
    if let Some(l) = periodic_cube {
        s.domain.size = [l, l, l];
        s.domain.periodic = [true; 3];
        s.walls = None;
        pos = [0.4 * l, 0.5 * l, 0.45 * l];
    } else {
        s.walls.as_mut().unwrap().top = TopWall::AtRest;
    }
    let so = s.solids.as_mut().unwrap();
    so.amount = Amount::Count(1);
    so.placement = Placement::Explicit(vec![Primary {
        position: pos,
        velocity: v0,
        ..Primary::default()
    }]);
    so.body_force = g;
    s.time.end = End::Steps(u64::MAX);
    s
}

#[test]
#[ignore]
fn relaxing() {
    for model in [Hydrodynamics::Stokes, Hydrodynamics::BoundaryParticles] {
        let mut w = World::new(&lone(model, 1.0, None, [0.0; 3], [1e-3, 0.0, 0.0])).unwrap();
        let i = w.particles.indices_of(ParticleKind::Solid)[0];
        let mut t = 0.0;
        let mut out = vec![];
        for _ in 0..200 {
            w.step().unwrap();
            t = w.time();
            out.push((t, w.particles.velocity[i].x));
            if w.particles.velocity[i].x < 1e-3 * (-5.0f64).exp() {
                break;
            }
        }
        // tau from the time velocity falls below e^-1
        let tau = out.iter().find(|o| o.1 < 1e-3 / std::f64::consts::E).map(|o| o.0);
        eprintln!(
            "{model:?}: dt {:.3e}, steps {}, t {t:.3e}, first v {:?}, tau(1/e) {:?}",
            w.dt(),
            out.len(),
            &out[..3.min(out.len())],
            tau
        );
    }
}

#[test]
#[ignore]
fn towed() {
    let l: f64 = std::env::var("L")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(7.5e-5);
    let c0: f64 = std::env::var("C0")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1.0);
    let (mu, a) = (1e-3f64, 3e-6f64);
    let m = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * a.powi(3);
    let vt = 1e-4; // target terminal slip 0.1 mm/s
    let f = 6.0 * std::f64::consts::PI * mu * a * vt;
    let g = f / m;
    let mut s = lone(Hydrodynamics::Stokes, c0, Some(l), [g, 0.0, 0.0], [0.0; 3]);
    // the fluid balances the net force: body force on the fluid -F/M_fluid
    let mut w0 = World::new(&s).unwrap();
    let mf: f64 = (0..w0.particles.len())
        .filter(|&i| w0.particles.kind[i] == ParticleKind::Fluid)
        .map(|i| w0.particles.mass[i])
        .sum();
    s.fluid.as_mut().unwrap().body_force = [-f / mf, 0.0, 0.0];
    w0 = World::new(&s).unwrap();
    let mut w = w0;
    let i = w.particles.indices_of(ParticleKind::Solid)[0];
    let fl = w.particles.indices_of(ParticleKind::Fluid);
    let tend = 3e-3;
    let mut k = 0;
    while w.time() < tend {
        w.step().unwrap();
        k += 1;
        if k % 200 == 0 || w.time() >= tend {
            let p = &w.particles;
            let mean: DVec3 = fl.iter().map(|&j| p.velocity[j] * p.mass[j]).sum::<DVec3>() / mf;
            let slip = p.velocity[i].x - mean.x;
            let c = (4.0 / 3.0 * std::f64::consts::PI * a.powi(3) / l.powi(3)).cbrt();
            let hasimoto = 1.0 - 1.7601 * c;
            eprintln!("L {l:.2e} c0 {c0} t {:.3e} v_p {:.4e} mean fluid {:.4e} slip/vt {:.4} (Hasimoto slip/vt {:.4}); drag/Stokes {:.4}", w.time(), p.velocity[i].x, mean.x, slip / vt, hasimoto, vt/slip * hasimoto);
        }
    }
}

fn sheared(re: f64, c0: SoundSpeed, prim: Vec<Primary>, model: Hydrodynamics, ad: f64) -> Scene {
    let mut s = Scene::default();
    s.coupling.hydrodynamics = Some(model);
    s.sph.sound_speed = c0;
    s.fluid.as_mut().unwrap().initial = InitialFlow::Couette;
    s.walls.as_mut().unwrap().top = TopWall::Reynolds(re);
    let so = s.solids.as_mut().unwrap();
    so.amount = Amount::Count(prim.len() as u32);
    so.placement = Placement::Explicit(prim);
    so.surface_energy = SurfaceEnergy::AdhesionNumber(ad);
    s.time.end = End::Steps(u64::MAX);
    s
}

#[test]
#[ignore]
fn held_torque() {
    let (mu, a) = (1e-3f64, 3e-6f64);
    for model in [Hydrodynamics::Stokes, Hydrodynamics::BoundaryParticles] {
        for re in [1.5, 15.0, 150.0] {
            let u = re * 1e-3 / (1000.0 * 2e-4);
            let gdot = u / 2e-4;
            let prim = vec![Primary {
                position: [3e-5, 1e-4, 3e-5],
                held: true,
                ..Primary::default()
            }];
            let mut w = World::new(&sheared(re, SoundSpeed::MachFactor(10.0), prim, model, 6e-4)).unwrap();
            let i = w.particles.indices_of(ParticleKind::Solid)[0];
            let steps = (2.0 / gdot / w.dt()) as usize; // 2 strains
            let (mut tq, mut fx, mut n) = (0.0, 0.0, 0.0);
            for s in 0..steps {
                w.step().unwrap();
                if s > steps / 2 {
                    let (f, t) = match model {
                        Hydrodynamics::Stokes => {
                            let (j, l) = w.dem.as_ref().unwrap().stokes.as_ref().unwrap().last_impulse[0];
                            (j / w.dt(), l / w.dt())
                        }
                        _ => {
                            let sph = w.sph.as_ref().unwrap();
                            (sph.force[i], sph.torque()[i])
                        }
                    };
                    tq += t.z;
                    fx += f.x;
                    n += 1.0;
                }
            }
            let t_ref = -8.0 * std::f64::consts::PI * mu * a.powi(3) * gdot / 2.0;
            let f_ref = 6.0 * std::f64::consts::PI * mu * a * u / 2.0;
            eprintln!(
                "{model:?} Re {re}: torque/ref {:.4}, drag/ref {:.4}",
                tq / n / t_ref,
                fx / n / f_ref
            );
        }
    }
}

#[test]
#[ignore]
fn doublet() {
    let (mu, a) = (1e-3f64, 3e-6f64);
    let re: f64 = std::env::var("RE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(15.0);
    let model = if std::env::var("BP").is_ok() {
        Hydrodynamics::BoundaryParticles
    } else {
        Hydrodynamics::Stokes
    };
    let u = re * 1e-3 / (1000.0 * 2e-4);
    let gdot = u / 2e-4;
    let c = [3.75e-5, 1e-4, 3.75e-5];
    let d = 2.0 * a;
    let prim = vec![
        Primary {
            position: [c[0] - d / 2.0, c[1], c[2]],
            ..Primary::default()
        },
        Primary {
            position: [c[0] + d / 2.0, c[1], c[2]],
            ..Primary::default()
        },
    ];
    let mut w = World::new(&sheared(re, SoundSpeed::MachFactor(10.0), prim, model, 6e-2)).unwrap();
    let s = w.particles.indices_of(ParticleKind::Solid);
    let b = w.derived.sim_box;
    let steps = (40.0 / gdot / w.dt()) as usize;
    let mut last_phi = 0.0f64;
    let mut unwrapped = 0.0f64;
    let mut tmax = 0.0f64;
    let mut crossings = vec![];
    for k in 0..steps {
        w.step().unwrap();
        let p = &w.particles;
        let r = b.separation(p.position[s[0]], p.position[s[1]]);
        let phi = r.y.atan2(r.x);
        let mut dphi = phi - last_phi;
        if dphi > std::f64::consts::PI {
            dphi -= 2.0 * std::f64::consts::PI;
        }
        if dphi < -std::f64::consts::PI {
            dphi += 2.0 * std::f64::consts::PI;
        }
        unwrapped += dphi;
        last_phi = phi;
        if (unwrapped / std::f64::consts::PI).floor() != ((unwrapped - dphi) / std::f64::consts::PI).floor() {
            crossings.push(w.time());
        }
        let n = r / r.length();
        let f = match model {
            Hydrodynamics::Stokes => {
                let st = w.dem.as_ref().unwrap().stokes.as_ref().unwrap();
                (st.last_impulse[1].0 - st.last_impulse[0].0) / w.dt()
            }
            _ => {
                let sph = w.sph.as_ref().unwrap();
                sph.force[s[1]] - sph.force[s[0]]
            }
        };
        let tension = 0.5 * f.dot(n);
        if k > steps / 4 {
            tmax = tmax.max(tension);
        }
        if k % (steps / 20) == 0 {
            eprintln!("t {:.4e} phi {:.3} dphi/dt/γ̇ {:.3} pred {:.3} spins/γ̇ {:.3} {:.3} dist/d {:.5} tension {:.3e}", w.time(), unwrapped, dphi / w.dt() / gdot, -(3.0 * phi.sin().powi(2) + 2.0) / 7.0, p.angular_velocity[s[0]].z / gdot, p.angular_velocity[s[1]].z / gdot, r.length() / d, tension);
        }
    }
    let periods: Vec<f64> = crossings.windows(3).map(|c| (c[2] - c[0]) * gdot).collect();
    eprintln!(
        "{model:?} Re {re}: half-turn crossings {}, γ̇T {:?}, max tension / 3πμa²γ̇ {:.4}",
        crossings.len(),
        periods,
        tmax / (3.0 * std::f64::consts::PI * mu * a * a * gdot)
    );
}

#[test]
#[ignore]
fn lub_pair() {
    let (mu, a) = (1e-3f64, 3e-6f64);
    let zeta = 6.0 * std::f64::consts::PI * mu * a;
    let f = zeta * 2e-4;
    let h0 = 0.6 * a;
    let off = a + h0 / 2.0;
    let x = 3.75e-5;
    let prims = vec![
        Primary {
            position: [x - off, 1e-4, 3.75e-5],
            force: [f, 0.0, 0.0],
            ..Primary::default()
        },
        Primary {
            position: [x + off, 1e-4, 3.75e-5],
            force: [-f, 0.0, 0.0],
            ..Primary::default()
        },
    ];
    let mut s = sheared(1.0, SoundSpeed::Fixed(1.0), prims, Hydrodynamics::Stokes, 6e-4);
    s.fluid.as_mut().unwrap().initial = InitialFlow::Rest;
    s.walls.as_mut().unwrap().top = TopWall::AtRest;
    s.solids.as_mut().unwrap().adhesion = AdhesionModel::Hertz;
    let mut w = World::new(&s).unwrap();
    let sol = w.particles.indices_of(ParticleKind::Solid);
    let b = w.derived.sim_box;
    let r = a / 2.0;
    let law = |h: f64| std::f64::consts::PI * mu * (3.0 * a * (h0 - h) + 6.0 * r * r * (h0 / h).ln()) / f;
    for k in 0..40000 {
        w.step().unwrap();
        let p = &w.particles;
        let h = b.separation(p.position[sol[0]], p.position[sol[1]]).length() - 2.0 * a;
        if k % 1000 == 0 {
            let st = w.dem.as_ref().unwrap().stokes.as_ref().unwrap();
            eprintln!(
                "t {:.4e} h/a {:.4} t_law {:.4e} v0 {:.3e} v1 {:.3e} seen u0 {:.3e} u1 {:.3e} dist0 {:.3e}",
                w.time(),
                h / a,
                law(h.max(1e-12)),
                p.velocity[sol[0]].x,
                p.velocity[sol[1]].x,
                st.liquid[0].velocity.x,
                st.liquid[1].velocity.x,
                st.disturbance[0].velocity.x
            );
        }
        if h < 0.005 * a {
            break;
        }
    }
}
