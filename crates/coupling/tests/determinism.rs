//! Same scene → the same run, bit for bit, on one thread and on two: a cell large enough that
//! every parallel path is taken (SPH sums and boundary gathers from 4 096 particles, the
//! pair-list build in pieces, the chunked DEM contact loop from 1 024 listed pairs), and the
//! reference cell, whose pair sums run as two halves (from 512 particles), with a worker kept
//! awake as `floc run` keeps it.

use floc_core::scene::Hydrodynamics;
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

/// Runs `f` in a pool of `threads` with a worker awake, as `floc run` does.
fn on_awake_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| floc_coupling::with_pool_awake(f))
}

/// With the reference study's coupling, whose primaries are boundary particles of the SPH
/// sums (their boundary gathers run in parallel too).
#[test]
fn a_large_coupled_cell_is_the_same_on_one_and_two_threads() {
    large_cell_is_the_same_on_one_and_two_threads(Hydrodynamics::BoundaryParticles);
}

/// With the Stokes coupling, whose exchange fits the liquid at the primaries in parallel.
#[test]
fn a_large_cell_with_stokes_drag_is_the_same_on_one_and_two_threads() {
    large_cell_is_the_same_on_one_and_two_threads(Hydrodynamics::Stokes);
}

fn large_cell_is_the_same_on_one_and_two_threads(model: Hydrodynamics) {
    let mut scene = Scene::embedded_default()
        .with_override("domain.size=(3.0e-4, 2.0e-4, 3.0e-4)")
        .unwrap()
        .with_override("solids.amount=Count(7000)")
        .unwrap();
    scene.coupling.hydrodynamics = Some(model);
    let (one, two) = (run(1, &scene, 80), run(2, &scene, 80));
    let p = &one.particles;
    let dem = one.dem.as_ref().unwrap();
    assert!(
        p.len() > 20_000 && dem.pairs.len() >= floc_neighbour::DEM_PARALLEL_MIN,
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
    // The primaries moved and touched: the test exercises contacts, not a frozen box. (The
    // squeeze films of the Stokes coupling keep 7 000 primaries from touching in 80 steps;
    // its contact loop is the same as the other's.)
    if model == Hydrodynamics::BoundaryParticles {
        assert!(one.sample().dem.unwrap().contacts > 0);
    }
}

#[test]
fn the_reference_cell_is_the_same_on_one_and_two_threads() {
    let scene = Scene::embedded_default();
    let run_awake = |threads: usize| {
        on_awake_pool(threads, || {
            let mut w = World::new(&scene).unwrap();
            for _ in 0..300 {
                w.step().unwrap();
            }
            w
        })
    };
    let (one, two) = (run_awake(1), run_awake(2));
    let n = one.particles.len();
    assert!(
        (floc_neighbour::SPLIT_MIN..floc_neighbour::PARALLEL_MIN).contains(&n),
        "{n} particles"
    );
    assert_eq!(one.particles.position, two.particles.position);
    assert_eq!(one.particles.velocity, two.particles.velocity);
    assert_eq!(one.particles.angular_velocity, two.particles.angular_velocity);
    assert_eq!(one.particles.density, two.particles.density);
}

/// The fluid pass of the SPH sums, run on one core while the primaries take their
/// sub-steps on the other, gives what it gives after them, bit for bit: kept when the
/// primaries leave the pair list standing, redone when they ask for a rebuild. A cell four
/// reference cells long in z (four row chunks, over 4 096 particles), with a worker awake as
/// `floc run` keeps it.
#[test]
fn the_fluid_pass_run_while_the_solids_move_equals_the_pass_after_them() {
    fluid_pass_alongside_equals_the_pass_after(Hydrodynamics::BoundaryParticles);
}

/// The same with the Stokes coupling, whose primaries are no part of the sums: the fluid pass
/// is the whole of them, and the pass after the sub-steps only tests the pair list.
#[test]
fn the_fluid_pass_run_while_the_solids_move_equals_the_pass_after_them_with_stokes_drag() {
    fluid_pass_alongside_equals_the_pass_after(Hydrodynamics::Stokes);
}

fn fluid_pass_alongside_equals_the_pass_after(model: Hydrodynamics) {
    let mut scene = Scene::embedded_default()
        .with_override("domain.size=(7.5e-5, 2.0e-4, 3.0e-4)")
        .unwrap()
        .with_override("solids.amount=Count(628)")
        .unwrap();
    scene.coupling.hydrodynamics = Some(model);
    let run_awake = |threads: usize, overlap: bool| {
        on_awake_pool(threads, || {
            let mut w = World::new(&scene).unwrap();
            w.fluid_pass_while_solids_move = overlap;
            for step in 0..400 {
                if step == 200 {
                    // One primary sent off fast: in the step after, it asks for the rebuild
                    // that the fluid and walls did not (a fluid pass redone).
                    let i = w.dem.as_ref().unwrap().solids[0];
                    w.particles.velocity[i].z += 0.05;
                }
                w.step().unwrap();
            }
            w
        })
    };
    let after = run_awake(2, false);
    let sph = after.sph.as_ref().unwrap();
    assert!(
        after.particles.len() >= floc_neighbour::PARALLEL_MIN && sph.pairs.builds() >= 3,
        "{} particles, {} list builds",
        after.particles.len(),
        sph.pairs.builds()
    );
    assert_eq!(sph.fluid_passes(), (0, 0));
    for (threads, overlapped) in [(2, run_awake(2, true)), (1, run_awake(1, true))] {
        let (kept, redone) = overlapped.sph.as_ref().unwrap().fluid_passes();
        assert!(
            kept > 300 && redone >= 1,
            "{threads} threads: {kept} kept, {redone} redone"
        );
        let (p, q) = (&overlapped.particles, &after.particles);
        let differ = (0..p.len())
            .filter(|&i| {
                p.position[i] != q.position[i]
                    || p.velocity[i] != q.velocity[i]
                    || p.angular_velocity[i] != q.angular_velocity[i]
                    || p.density[i] != q.density[i]
            })
            .count();
        assert_eq!(differ, 0, "{threads} threads: {differ} particles differ");
    }
}
