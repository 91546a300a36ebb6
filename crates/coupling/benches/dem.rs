//! The DEM sub-steps on states of real runs, and the contact force loop of `scenes/dem-box.ron`.
//!
//! `dem_substeps/*` times the DEM phase of one outer step (all its sub-steps: kicks, drifts,
//! contact forces, wall contacts, list tests), each iteration from the same checkpointed state
//! of an aggregating run, so that the contacts move, form and break as in the run and the
//! branches are those of the run. The states are those of `cargo xtask bench strains`
//! (the Re 1.5, Ad 6e-3 cell after 100 strains, under `target/bench-states/`; made by
//! `cargo xtask bench strains --cell 1.5:6e-3 --base-scene-set
//! 'coupling.hydrodynamics=Some(BoundaryParticles)'`); `FLOC_DEM_BENCH_STATES=a.json,b.json`
//! names others. A state not found is skipped with a note. The throughput is in contact
//! evaluations (touching pairs × sub-steps), so criterion's elements/s gives ns per contact;
//! the note printed first gives the counts of one step.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use floc_core::Scene;
use floc_coupling::{World, WorldState};

/// The checkpoints to time: (label, path).
fn states() -> Vec<(String, PathBuf)> {
    if let Ok(list) = std::env::var("FLOC_DEM_BENCH_STATES") {
        return list
            .split(',')
            .filter(|s| !s.is_empty())
            .map(|s| {
                let p = PathBuf::from(s);
                let label = p
                    .parent()
                    .and_then(|d| d.file_name())
                    .map_or_else(|| s.to_string(), |n| n.to_string_lossy().into_owned());
                (label, p)
            })
            .collect();
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-states");
    [
        ("re1.5-ad6e-3-boundary-particles", "jkr-a4.2-re1.5-ad6e-3-s1@base"),
        ("re1.5-ad6e-3-stokes", "jkr-a4.2-re1.5-ad6e-3-s1"),
    ]
    .into_iter()
    .map(|(label, dir)| (label.to_string(), root.join(dir).join("checkpoint.json")))
    .collect()
}

fn load(path: &PathBuf) -> Option<World> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut value: serde_json::Value = serde_json::from_str(&text).ok()?;
    let state: WorldState = serde_json::from_value(value.get_mut("world")?.take()).ok()?;
    World::from_state(state).ok()
}

fn substeps(c: &mut Criterion) {
    let mut g = c.benchmark_group("dem_substeps");
    g.sample_size(30);
    for (label, path) in states() {
        let Some(world) = load(&path) else {
            eprintln!("dem_substeps/{label}: no state at {} (skipped)", path.display());
            continue;
        };
        let b = world.derived.sim_box;
        let dem0 = world.dem.clone().expect("a state with primaries");
        let particles0 = world.particles.clone();
        // The counts of one step from the state.
        let (mut dem, mut p) = (dem0.clone(), particles0.clone());
        let before = dem.counts;
        dem.substeps_of_step(&b, &mut p).unwrap();
        let evaluations = dem.counts.evaluations - before.evaluations;
        let touching = dem.counts.touching - before.touching;
        eprintln!(
            "dem_substeps/{label}: one step = {evaluations} contact evaluations, {:.1} listed pairs, \
             {:.1} touching pairs, {:.1} wall contacts, {:.2} JKR Newton steps per evaluation",
            (dem.counts.listed_pairs - before.listed_pairs) as f64 / evaluations as f64,
            touching as f64 / evaluations as f64,
            (dem.counts.wall_contacts - before.wall_contacts) as f64 / evaluations as f64,
            (dem.counts.jkr_root_steps - before.jkr_root_steps) as f64 / evaluations as f64,
        );
        g.throughput(Throughput::Elements(touching.max(1)));
        g.bench_function(label, |bench| {
            bench.iter_batched(
                || (dem0.clone(), particles0.clone()),
                |(mut dem, mut p)| {
                    dem.substeps_of_step(&b, &mut p).unwrap();
                    (dem, p)
                },
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

fn dem_box(c: &mut Criterion) {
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

criterion_group!(benches, substeps, dem_box);
criterion_main!(benches);
