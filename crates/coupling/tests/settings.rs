//! The named settings of model §9: what the `reference` bundle sets and refuses.

use floc_core::scene::{SoundSpeed, TopWall, TopWallParticles, WallVelocity};
use floc_core::settings::REFERENCE_WALL_OVERLAP;
use floc_core::{Scene, Settings};
use floc_coupling::settings::apply;
use floc_coupling::validate;

fn at_re(re: f64) -> Scene {
    let mut s = Scene::embedded_default();
    s.walls.as_mut().unwrap().top = TopWall::Reynolds(re);
    s
}

#[test]
fn reference_takes_the_softest_decade_that_keeps_a_wall_impact_within_half_a_radius() {
    for (re, e_want) in [(1.5, 1e3), (5.0, 1e3), (15.0, 1e3), (50.0, 1e4), (150.0, 1e5)] {
        let s = apply(&at_re(re), Settings::Reference).unwrap();
        let solids = s.solids.as_ref().unwrap();
        assert_eq!(solids.young_modulus, e_want, "Re {re}");
        assert_eq!(s.sph.top_wall_particles, TopWallParticles::Frozen);
        assert_eq!(s.sph.wall_velocity, WallVelocity::Prescribed);
        assert_eq!(s.sph.sound_speed, SoundSpeed::Fixed(1.0));
        let (_, plan) = validate(&s).unwrap();
        let overlap = plan.wall_impact_overlap.unwrap();
        assert!(overlap <= REFERENCE_WALL_OVERLAP, "Re {re}: δ/R = {overlap}");
        // The decade below is too soft: refused, or beyond half a radius.
        if e_want > 1e3 {
            let mut softer = s.clone();
            softer.settings = Settings::Floc;
            softer.solids.as_mut().unwrap().young_modulus = e_want / 10.0;
            match validate(&softer) {
                Ok((_, plan)) => assert!(plan.wall_impact_overlap.unwrap() > REFERENCE_WALL_OVERLAP),
                Err(e) => assert_eq!(e.key(), Some("solids.wall_contact.young_modulus")),
            }
        }
    }
}

#[test]
fn a_reference_scene_that_changes_a_fixed_key_is_refused_naming_it() {
    let s = apply(&at_re(15.0), Settings::Reference).unwrap();
    let mut t = s.clone();
    t.sph.sound_speed = SoundSpeed::MachFactor(10.0);
    let e = validate(&t).unwrap_err();
    assert_eq!(e.key(), Some("sph.sound_speed"));
    assert!(e.to_string().contains("Fixed(1.0)"), "{e}");
    let mut t = s.clone();
    t.solids.as_mut().unwrap().young_modulus = 1e5;
    let e = validate(&t).unwrap_err();
    assert_eq!(e.key(), Some("solids.young_modulus"));
    // The same values labelled Floc are any scene's own choice.
    t.settings = Settings::Floc;
    assert!(validate(&t).is_ok());
}

#[test]
fn the_label_round_trips_through_a_scene_file() {
    let s = apply(&at_re(50.0), Settings::Reference).unwrap();
    let back = Scene::from_ron(&s.to_ron()).unwrap();
    assert_eq!(back, s);
    assert!(s.to_ron().contains("settings: Reference"));
    let text = "(settings: Reference, sph: (sound_speed: Fixed(1.0), top_wall_particles: Frozen, \
                wall_velocity: Prescribed), solids: Some((young_modulus: 1e3)))";
    assert!(validate(&Scene::from_ron(text).unwrap()).is_ok());
    assert_eq!(Scene::embedded_default().settings, Settings::Floc);
}
