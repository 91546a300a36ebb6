//! Same scene → the same run, bit for bit, on one thread and on two: a cell large enough that
//! every parallel path is taken (SPH sums and boundary gathers from 4 096 particles, the
//! pair-list build in pieces, the chunked DEM contact loop from 1 024 listed pairs), and the
//! reference cell, whose pair sums run as two halves (from 512 particles), with a worker kept
//! awake as `floc run` keeps it.

use floc_core::Scene;
use floc_coupling::World;

fn run(threads: usize, scene: &Scene, steps: usize) -> World {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut w = World::new(scene).unwrap();
        for _ in 0..steps {
            w.step().unwrap();
        }
        w
    })
}

#[test]
fn a_large_coupled_cell_is_the_same_on_one_and_two_threads() {
    let scene = Scene::embedded_default()
        .with_override("domain.size=(3.0e-4, 2.0e-4, 3.0e-4)")
        .unwrap()
        .with_override("solids.amount=Count(7000)")
        .unwrap();
    let (one, two) = (run(1, &scene, 80), run(2, &scene, 80));
    let p = &one.particles;
    let dem = one.dem.as_ref().unwrap();
    assert!(
        p.len() > 20_000 && dem.pairs.len() >= floc_coupling::DEM_PARALLEL_MIN,
        "{} listed DEM pairs",
        dem.pairs.len()
    );
    assert!(
        one.sph.as_ref().unwrap().pairs.builds() >= 2,
        "the run must rebuild its pair list"
    );
    for (name, a, b) in [
        ("position", &p.position, &two.particles.position),
        ("velocity", &p.velocity, &two.particles.velocity),
        (
            "angular velocity",
            &p.angular_velocity,
            &two.particles.angular_velocity,
        ),
    ] {
        let differ = a.iter().zip(b.iter()).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "{differ} particles differ in {name}");
    }
    assert_eq!(p.density, two.particles.density);
    // The primaries moved and touched: the test exercises contacts, not a frozen box.
    assert!(one.sample().dem.unwrap().contacts > 0);
}

#[test]
fn the_reference_cell_is_the_same_on_one_and_two_threads() {
    let scene = Scene::embedded_default();
    let run_awake = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            floc_coupling::with_pool_awake(|| {
                let mut w = World::new(&scene).unwrap();
                for _ in 0..300 {
                    w.step().unwrap();
                }
                w
            })
        })
    };
    let (one, two) = (run_awake(1), run_awake(2));
    let n = one.particles.len();
    assert!(
        (floc_sph::SPLIT_MIN..floc_sph::PARALLEL_MIN).contains(&n),
        "{n} particles"
    );
    assert_eq!(one.particles.position, two.particles.position);
    assert_eq!(one.particles.velocity, two.particles.velocity);
    assert_eq!(one.particles.angular_velocity, two.particles.angular_velocity);
    assert_eq!(one.particles.density, two.particles.density);
}
