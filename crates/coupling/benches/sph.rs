//! One SPH step (density rate, forces, integration, neighbour upkeep) of the fluid-only
//! reference cell (`scenes/couette.ron`, 1 176 particles) and of a cell 10 × 10 times wider
//! (117 600 particles), on 1 and 2 threads, run as `floc run` runs them (inside the pool,
//! with a worker awake). Throughput is in particle-steps (every particle,
//! walls included, as LAMMPS counts them).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use floc_core::Scene;
use floc_coupling::World;

fn bench(c: &mut Criterion) {
    let base = Scene::from_ron(include_str!("../../../scenes/couette.ron")).unwrap();
    let mut big = base.clone();
    big.domain.size[0] *= 10.0;
    big.domain.size[2] *= 10.0;
    let mut g = c.benchmark_group("sph_step");
    g.sample_size(10);
    // On a shared virtual machine one disturbed second moved the large cell's 5-second
    // median by 15 % (54.5 against 47.2 ms in two runs): a longer window steadies it.
    g.measurement_time(std::time::Duration::from_secs(15));
    for (name, scene) in [("reference_cell", base), ("cell_x100", big)] {
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut world = World::new(&scene).unwrap();
            for _ in 0..20 {
                world.step().unwrap();
            }
            g.throughput(Throughput::Elements(world.particles.len() as u64));
            // The whole measurement inside the pool, with a worker awake as in `floc run`:
            // entering the pool each step (waking a worker) took longer than a step of the
            // reference cell.
            g.bench_function(format!("{name}_{threads}_threads"), |b| {
                pool.install(|| floc_coupling::with_pool_awake(|| b.iter(|| world.step().unwrap())))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
