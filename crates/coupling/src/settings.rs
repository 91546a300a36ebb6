//! The named settings of model §9 applied to a scene, and checked on one that names them. The
//! labels and the bundle's constants are floc-core's ([`floc_core::settings`]); applying the
//! reference modulus needs the wall-impact overlap of the step plan, hence this module here.

use floc_core::error::SceneError;
use floc_core::scene::{SoundSpeed, TopWallParticles, WallVelocity};
use floc_core::settings::{REFERENCE_SOUND_SPEED, REFERENCE_WALL_OVERLAP, REFERENCE_YOUNG_MODULUS};
use floc_core::{Scene, Settings};

use crate::step_plan::plan_without_settings;

/// The scene with `settings` applied: for `Reference`, the keys of the bundle set (see the
/// module documentation); for `Floc`, only the label (its keys are the file's).
pub fn apply(scene: &Scene, settings: Settings) -> Result<Scene, SceneError> {
    let mut s = scene.clone();
    s.settings = settings;
    if settings == Settings::Floc {
        return Ok(s);
    }
    s.sph.top_wall_particles = TopWallParticles::Frozen;
    s.sph.wall_velocity = WallVelocity::Prescribed;
    s.sph.sound_speed = SoundSpeed::Fixed(REFERENCE_SOUND_SPEED);
    // The bundle's own coupling (`None` reads as it under `Reference`).
    s.coupling.hydrodynamics = None;
    let Some(solids) = s.solids.as_mut() else {
        return Ok(s);
    };
    solids.young_modulus = REFERENCE_YOUNG_MODULUS;
    solids.wall_contact.young_modulus = None;
    let e = reference_young_modulus(&s)?;
    s.solids.as_mut().unwrap().young_modulus = e;
    Ok(s)
}

/// The solids' modulus of the reference settings for `s`: the softest of 1e3, 1e4, 1e5 Pa
/// at which a primary striking a wall at the impact speed overlaps it by at most R/2.
fn reference_young_modulus(s: &Scene) -> Result<f64, SceneError> {
    let mut candidate = s.clone();
    for e in [REFERENCE_YOUNG_MODULUS, 1.0e4, 1.0e5] {
        candidate.solids.as_mut().unwrap().young_modulus = e;
        match plan_without_settings(&candidate) {
            Ok((_, plan))
                if plan
                    .wall_impact_overlap
                    .is_none_or(|o| o <= REFERENCE_WALL_OVERLAP) =>
            {
                return Ok(e)
            }
            // Too soft for this wall speed (refused, or beyond R/2): one decade stiffer.
            Ok(_) => {}
            Err(err) if err.key() == Some("solids.wall_contact.young_modulus") => {}
            // Any other error is the scene's own, which its validation reports.
            Err(_) => return Ok(e),
        }
    }
    Err(SceneError::invalid(
        "settings",
        "Reference",
        "no Young's modulus up to 1e5 Pa holds a primary striking the wall at the wall speed \
         within half its radius; use settings: Floc with a stiffer solids.young_modulus",
    ))
}

/// Refuses a scene labelled `Reference` whose keys differ from the bundle's, naming the key,
/// its value and the bundle's.
pub fn check(s: &Scene) -> Result<(), SceneError> {
    if s.settings == Settings::Floc {
        return Ok(());
    }
    let want = apply(s, Settings::Reference)?;
    let differ = |key: &str, has: String, wants: String| {
        Err(SceneError::invalid(
            key,
            has,
            format!(
                "settings: Reference fixes it at {wants} (the reference study's setup, model §9); \
                 use settings: Floc to vary it"
            ),
        ))
    };
    if s.sph.top_wall_particles != want.sph.top_wall_particles {
        return differ(
            "sph.top_wall_particles",
            format!("{:?}", s.sph.top_wall_particles),
            format!("{:?}", want.sph.top_wall_particles),
        );
    }
    if s.sph.wall_velocity != want.sph.wall_velocity {
        return differ(
            "sph.wall_velocity",
            format!("{:?}", s.sph.wall_velocity),
            format!("{:?}", want.sph.wall_velocity),
        );
    }
    if s.sph.sound_speed != want.sph.sound_speed {
        return differ(
            "sph.sound_speed",
            format!("{:?}", s.sph.sound_speed),
            format!("{:?}", want.sph.sound_speed),
        );
    }
    if s.hydrodynamics() != want.hydrodynamics() {
        return differ(
            "coupling.hydrodynamics",
            format!("{:?}", s.coupling.hydrodynamics),
            format!("{:?} (or None)", Some(want.hydrodynamics())),
        );
    }
    if let (Some(a), Some(b)) = (&s.solids, &want.solids) {
        if a.young_modulus != b.young_modulus {
            return differ(
                "solids.young_modulus",
                format!("{:e} Pa", a.young_modulus),
                format!("{:e} Pa at this wall speed", b.young_modulus),
            );
        }
        if a.wall_contact.young_modulus != b.wall_contact.young_modulus {
            return differ(
                "solids.wall_contact.young_modulus",
                format!("{:?}", a.wall_contact.young_modulus),
                format!("{:?}", b.wall_contact.young_modulus),
            );
        }
    }
    Ok(())
}
