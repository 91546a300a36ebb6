//! Cell-list build and pair-list rebuild at SPH density (about 70 neighbours within the cutoff)
//! for 1e3 to 1e6 particles. Criterion reports time per iteration; divide by N for the cost
//! per particle (`cargo xtask bench` prints that table).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use floc_core::{DVec3, PortableRng, SimBox};
use floc_neighbour::{CellList, PairList};

/// A jittered cubic lattice of ~n particles with spacing 1 in a periodic cube, and the cutoff
/// giving 70 neighbours on average: (4/3)π h³ = 70.
pub fn sph_cloud(n: usize) -> (SimBox, Vec<DVec3>, f64) {
    let side = (n as f64).cbrt().round().max(6.0) as usize;
    let b = SimBox::new(DVec3::ZERO, DVec3::splat(side as f64), [true; 3]);
    let mut rng = PortableRng::new(1);
    let mut x = Vec::with_capacity(side * side * side);
    for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                let jitter = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 0.2 - 0.1;
                x.push(b.wrap(DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) + jitter));
            }
        }
    }
    let h = (70.0 * 3.0 / (4.0 * std::f64::consts::PI)).cbrt();
    (b, x, h)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("neighbour");
    g.sample_size(10);
    for n in [1_000usize, 10_000, 100_000, 1_000_000] {
        let (b, x, h) = sph_cloud(n);
        let skin = 0.1 * h;
        g.throughput(Throughput::Elements(x.len() as u64));
        g.bench_with_input(BenchmarkId::new("cell_list_build", n), &x, |bench, x| {
            let mut cl = CellList::default();
            bench.iter(|| cl.rebuild(&b, x, h + skin));
        });
        g.bench_with_input(BenchmarkId::new("pair_list_rebuild", n), &x, |bench, x| {
            let mut list = PairList::new(skin);
            bench.iter(|| list.build(&b, x, h, |_, _| h).unwrap());
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
