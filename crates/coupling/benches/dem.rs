//! The DEM contact force loop (JKR + Mindlin with history) on `scenes/dem-box.ron` after the
//! primaries have aggregated, and one full DEM step. Throughput is in contacts (touching
//! pairs) per second: divide the contact count printed first by the time per iteration.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use floc_core::Scene;
use floc_coupling::World;

fn bench(c: &mut Criterion) {
    let scene = Scene::from_ron(include_str!("../../../scenes/dem-box.ron")).unwrap();
    let mut world = World::new(&scene).unwrap();
    for _ in 0..20_000 {
        world.step().unwrap();
    }
    let b = world.derived.sim_box;
    let contacts = world.dem.as_ref().unwrap().history.len();
    eprintln!(
        "dem-box after 20000 steps: {contacts} contacts, {} primaries",
        world.particles.len()
    );
    let mut g = c.benchmark_group("dem");
    g.throughput(Throughput::Elements(contacts as u64));
    g.bench_function("contact_forces_dem_box", |bench| {
        let dem = world.dem.as_mut().unwrap();
        bench.iter(|| dem.compute_forces(&b, &world.particles, 0.0).unwrap())
    });
    g.bench_function("step_dem_box", |bench| bench.iter(|| world.step().unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
