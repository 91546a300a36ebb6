//! A run resumed from a checkpoint (through its JSON text) equals the unbroken run bit for bit.

use floc_core::scene::*;
use floc_core::Scene;
use floc_coupling::{World, WorldState};

fn coupled_scene() -> Scene {
    let mut s = Scene::default();
    // The reference cell with fewer, stickier primaries so that contacts form within the test.
    let so = s.solids.as_mut().unwrap();
    so.amount = Amount::Count(60);
    so.surface_energy = SurfaceEnergy::AdhesionNumber(6e-2);
    s.walls.as_mut().unwrap().top = TopWall::Reynolds(50.0);
    s.sph.sound_speed = SoundSpeed::MachFactor(10.0);
    s
}

#[test]
fn resumed_run_equals_unbroken_run_bit_for_bit() {
    let scene = coupled_scene();
    let (n, half) = (400, 170);
    let mut unbroken = World::new(&scene).unwrap();
    for _ in 0..n {
        unbroken.step().unwrap();
    }
    let mut first = World::new(&scene).unwrap();
    for _ in 0..half {
        first.step().unwrap();
    }
    let text = serde_json::to_string(&first.state()).unwrap();
    drop(first);
    let state: WorldState = serde_json::from_str(&text).unwrap();
    let mut resumed = World::from_state(state).unwrap();
    assert_eq!(resumed.step_count(), half);
    for _ in half..n {
        resumed.step().unwrap();
    }
    // Compare without printing megabytes on failure.
    assert!(
        resumed.particles == unbroken.particles,
        "particles differ after resuming: {}",
        first_difference(&resumed, &unbroken)
    );
    assert!(
        resumed.state() == unbroken.state(),
        "module state differs after resuming"
    );
    let contacts = unbroken.dem.as_ref().unwrap().history.len();
    eprintln!("{n} steps, checkpoint at {half}, {contacts} contacts at the end");
}

#[test]
fn foreign_or_mismatched_checkpoints_are_refused() {
    let scene = coupled_scene();
    let w = World::new(&scene).unwrap();
    let mut state = w.state();
    state.format = "something-else".into();
    let e = World::from_state(state).unwrap_err().to_string();
    assert!(e.contains("not a floc checkpoint"), "{e}");
    let mut state = w.state();
    state.particles.swap_remove(0);
    let e = World::from_state(state).unwrap_err().to_string();
    assert!(e.contains("do not match"), "{e}");
    // Truncated module arrays are refused, not indexed out of bounds later.
    let mut state = w.state();
    state.sph.as_mut().unwrap().torque.pop();
    let e = World::from_state(state).unwrap_err().to_string();
    assert!(e.contains("SPH arrays do not match"), "{e}");
    let mut state = w.state();
    state.dem.as_mut().unwrap().spin_at_evaluation.pop();
    let e = World::from_state(state).unwrap_err().to_string();
    assert!(e.contains("DEM arrays do not match"), "{e}");
    // The time since the SPH list's build: negative or NaN is refused; absent (a checkpoint
    // written before it was kept) resumes with the plain half-skin test until the next
    // build: at U t = skin/2 here, within a few tens of steps.
    for age in [-1.0, f64::NAN] {
        let mut state = w.state();
        state.sph.as_mut().unwrap().pair_age = Some(age);
        let e = World::from_state(state).unwrap_err().to_string();
        assert!(e.contains("SPH pair_age"), "{e}");
        let mut state = w.state();
        state.dem.as_mut().unwrap().pair_age = Some(age);
        let e = World::from_state(state).unwrap_err().to_string();
        assert!(e.contains("DEM pair_age"), "{e}");
    }
    let mut state = w.state();
    state.sph.as_mut().unwrap().pair_age = None;
    let mut old = World::from_state(state).unwrap();
    let builds = old.sph.as_ref().unwrap().pairs.builds();
    for _ in 0..50 {
        old.step().unwrap();
    }
    assert!(old.sph.as_ref().unwrap().pairs.builds() > builds);
    let mut state = w.state();
    state.version = 99;
    assert!(World::from_state(state)
        .unwrap_err()
        .to_string()
        .contains("version"));
}

fn first_difference(a: &World, b: &World) -> String {
    let (p, q) = (&a.particles, &b.particles);
    for i in 0..p.len() {
        if p.position[i] != q.position[i]
            || p.velocity[i] != q.velocity[i]
            || p.density[i] != q.density[i]
            || p.angular_velocity[i] != q.angular_velocity[i]
        {
            return format!(
                "particle {i} ({:?}): x {:?} vs {:?}, v {:?} vs {:?}, rho {} vs {}",
                p.kind[i],
                p.position[i],
                q.position[i],
                p.velocity[i],
                q.velocity[i],
                p.density[i],
                q.density[i]
            );
        }
    }
    "other fields".into()
}

#[test]
fn one_step_after_a_checkpoint_matches() {
    let scene = coupled_scene();
    let mut a = World::new(&scene).unwrap();
    for _ in 0..5 {
        a.step().unwrap();
    }
    let mut b = World::from_state(a.state()).unwrap();
    assert!(a.state() == b.state(), "restored state differs before stepping");
    a.step().unwrap();
    b.step().unwrap();
    assert!(a.particles == b.particles, "{}", first_difference(&b, &a));
}
