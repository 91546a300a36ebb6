//! The DEM pair list under its flow-aware rebuild test (see `DemModule::keep_or_rebuild_list`):
//! in a sheared cell it is rebuilt far less often than the half-skin test alone would, and it
//! still passes that test and lists every pair of primaries within the contact cutoff after
//! every step.

use floc_core::{DVec3, Scene};
use floc_coupling::World;

#[test]
fn every_pair_of_primaries_within_the_cutoff_stays_listed_in_a_sheared_cell() {
    // Developed Couette flow from the start, so that the primaries are carried by the shear
    // at once, and five times the reference cell's primaries, so that they meet often.
    let scene = Scene::embedded_default()
        .with_override("fluid.initial=Couette")
        .unwrap()
        .with_override("solids.amount=Count(800)")
        .unwrap();
    let mut w = World::new(&scene).unwrap();
    let b = w.derived.sim_box;
    let steps = 1500;
    let builds_before = w.dem.as_ref().unwrap().pairs.builds();
    let (mut close_pairs, mut flow_kept) = (0usize, 0usize);
    let (mut last_build, mut built_at) = (builds_before, 0);
    for step in 0..steps {
        w.step().unwrap();
        let dem = w.dem.as_ref().unwrap();
        let x: Vec<DVec3> = dem.solids.iter().map(|&i| w.particles.position[i]).collect();
        let listed = |a: usize, c: usize| {
            dem.pairs.neighbours(a).contains(&(c as u32)) || dem.pairs.neighbours(c).contains(&(a as u32))
        };
        // The list's own rebuild test, written out: every primary within half the skin of
        // its build position, or 2 max |e| + (1 − σ) · reach ≤ skin for the departures e
        // from the Couette flow u(y) = U y/H, σ = √(1 + (γ̇t)²/4) − γ̇t/2 the least stretch
        // of the flow's shear (the bound that PairList's property test checks).
        // The module's age of the list, checked against the steps counted here: the list was
        // built during the step `built_at`, so its age is within a step of the time since.
        if dem.pairs.builds() != last_build {
            (last_build, built_at) = (dem.pairs.builds(), step);
        }
        let (age, since) = (dem.pair_age(), (step - built_at) as f64 * w.dt());
        assert!(
            age >= since * (1.0 - 1e-9) && age <= (since + w.dt()) * (1.0 + 1e-9),
            "step {step}: age {age:e} s, {since:e} s since the step of the build"
        );
        let (skin, x0) = (dem.pairs.skin(), dem.pairs.reference_positions());
        let (u, h) = (w.derived.top_velocity, scene.domain.size[1]);
        let max_moved = (0..x.len())
            .map(|k| b.min_image(x[k] - x0[k]).length())
            .fold(0.0, f64::max);
        let max_departure = (0..x.len())
            .map(|k| {
                let flow = DVec3::new(u * (x0[k].y / h).clamp(0.0, 1.0) * age, 0.0, 0.0);
                b.min_image(x[k] - x0[k] - flow).length()
            })
            .fold(0.0, f64::max);
        let strain = u.abs() / h * age;
        let shear_term = (1.0 - ((1.0 + 0.25 * strain * strain).sqrt() - 0.5 * strain)) * dem.pairs.reach();
        assert!(
            max_moved <= 0.5 * skin || 2.0 * max_departure + shear_term <= skin,
            "step {step}: list of age {age:e} s kept with max move {max_moved:e}, departure {max_departure:e}, shear term {shear_term:e} (skin {skin:e})"
        );
        flow_kept += (max_moved > 0.5 * skin) as usize;
        for a in 0..x.len() {
            for c in a + 1..x.len() {
                if b.separation(x[a], x[c]).length() < dem.cutoff {
                    close_pairs += 1;
                    assert!(
                        listed(a, c),
                        "step {step}: primaries {a} and {c} within the cutoff, unlisted"
                    );
                }
            }
        }
    }
    let builds = w.dem.as_ref().unwrap().pairs.builds() - builds_before;
    // The test saw pairs to check, and the flow kept the lists: the half-skin test alone
    // rebuilt this list once every 3 steps (U Δt is 0.15 of its half skin next to the top wall).
    assert!(close_pairs > steps, "{close_pairs} close pairs in {steps} steps");
    assert!(builds * 6 < steps as u64, "{builds} builds in {steps} steps");
    assert!(
        flow_kept > steps / 2,
        "the flow's test kept the list in {flow_kept} of {steps} steps"
    );
}
