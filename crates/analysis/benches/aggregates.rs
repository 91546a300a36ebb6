//! Clusters + radius of gyration (+ shape) for 1e5 primaries in aggregates of 1 to 40.

use criterion::{criterion_group, criterion_main, Criterion};
use floc_analysis::{contacts_by_distance, find_aggregates};
use floc_core::{DVec3, PortableRng, SimBox};

fn bench(c: &mut Criterion) {
    let n = 100_000usize;
    let d = 6e-6;
    let side = 2.0 * d * (n as f64).cbrt() * 1.6;
    let b = SimBox::new(DVec3::ZERO, DVec3::splat(side), [true; 3]);
    let mut rng = PortableRng::new(3);
    let mut x = Vec::with_capacity(n);
    let mut contacts = Vec::new();
    while x.len() < n {
        let len = 1 + (rng.uniform() * 40.0) as usize;
        let mut p = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * side;
        for k in 0..len.min(n - x.len()) {
            if k > 0 {
                let dir =
                    DVec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5).normalize();
                p += dir * d;
                contacts.push((x.len() - 1, x.len()));
            }
            x.push(b.wrap(p));
        }
    }
    let radii = vec![d / 2.0; n];
    let masses = vec![1.0; n];
    let mut g = c.benchmark_group("analysis");
    g.sample_size(20);
    g.bench_function("aggregates_1e5_from_contacts", |bench| {
        bench.iter(|| find_aggregates(&b, &x, &radii, &masses, &contacts))
    });
    g.bench_function("contacts_by_distance_1e5", |bench| {
        bench.iter(|| contacts_by_distance(&b, &x, &radii, 0.02))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
