//! Pair-force throughput of the contact laws alone (no neighbour search, no history map):
//! 1000 JKR and Hertz contacts at random overlaps and velocities, with Mindlin friction.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use floc_core::PortableRng;
use floc_dem_contact::{Body, ContactLaw, ContactState, NormalModel};
use glam::DVec3;

fn bench(c: &mut Criterion) {
    let mut rng = PortableRng::new(5);
    let mut u = || rng.uniform() - 0.5;
    let r = 3e-6;
    let cases: Vec<(DVec3, Body, Body)> = (0..1000)
        .map(|_| {
            let dir = DVec3::new(u(), u(), u()).normalize();
            let rij = dir * (2.0 * r - 2e-9 * (u() + 0.5));
            let body = |v: DVec3| Body {
                velocity: v,
                angular_velocity: DVec3::ZERO,
                radius: r,
                mass: 1.13e-13,
            };
            (rij, body(DVec3::new(u(), u(), u()) * 1e-3), body(DVec3::ZERO))
        })
        .collect();
    let mut g = c.benchmark_group("contact_law");
    g.throughput(Throughput::Elements(cases.len() as u64));
    for model in [NormalModel::Hertz, NormalModel::Jkr] {
        let law = ContactLaw {
            model,
            e_eff: 5.6e4,
            gamma: 1e-7,
            damping: 1e11,
            friction: 0.5,
            tangential_stiffness: 1.7e5,
            rolling_friction: 0.0,
            jkr_reference: Some(floc_dem_contact::JkrScale::new(5.6e4, r / 2.0, 1e-7)),
        };
        let mut states = vec![
            ContactState {
                touching: true,
                xi: DVec3::new(1e-10, 0.0, 0.0),
                contact_radius: 0.0
            };
            cases.len()
        ];
        g.bench_function(format!("{model:?}_mindlin"), |b| {
            b.iter(|| {
                let mut sum = DVec3::ZERO;
                for ((rij, bi, bj), st) in cases.iter().zip(states.iter_mut()) {
                    sum += law.pair_forces(st, *rij, bi, bj, 1e-8).force;
                }
                sum
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
