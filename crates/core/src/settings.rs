//! Named settings: the choices the reference study left open, as two bundles (model §9).
//!
//! The study fixes the cell, the fluid, the primaries and the grid, but not the solids'
//! Young's modulus, the wall treatment beyond "frozen particles" or how its 5.7e-6 s step
//! resolved a contact. A scene says which bundle it follows in its `settings` key:
//! - [`Settings::Floc`]: floc's defaults, the choices its verification supports (translating
//!   top-wall particles, extrapolated wall velocity, c0 = 10 U where a sweep sets it,
//!   E = 1e5 Pa). Any key may then be changed.
//! - [`Settings::Reference`]: the study's setup as literally as floc runs it: frozen top-wall
//!   particles carrying U, the wall velocity prescribed, c0 = 1 m/s, and the softest solid
//!   the LAMMPS reference cell resolves with its step, E = 1e3 Pa. A scene labelled
//!   `Reference` must hold these values ([`check`]); [`apply`] sets them.
//!
//! The reference solids: E = 1e3 Pa is the LAMMPS reference cell's value, whose contact time
//! (about 1e-3 s) spans some 160 of the study's 5.7e-6 s steps, so that step resolves it without
//! sub-steps. But a primary striking a wall at the wall speed U overlaps it by
//! δ = (15 m U²/(16 E* √R))^(2/5), and with E = 1e3 Pa that passes half a radius at Re 50 and
//! the whole radius at Re 150, where the wall could no longer keep primaries in the channel (a
//! stiffer wall alone cannot help: E* of a soft solid on a rigid wall is only twice that on
//! itself). So the reference E is the softest of 1e3, 1e4, 1e5 Pa that holds δ ≤ R/2:
//! 1e3 Pa up to Re 15, 1e4 Pa at Re 50, 1e5 Pa at Re 150 in the reference cell.

use serde::{Deserialize, Serialize};

use crate::derived::derive;
use crate::error::SceneError;
use crate::scene::{Scene, SoundSpeed, TopWallParticles, WallVelocity};

/// Which bundle of open choices a scene follows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Settings {
    /// floc's defaults; any key may be changed.
    #[default]
    Floc,
    /// The reference study's setup as literally as floc runs it.
    Reference,
}

impl Settings {
    /// Lower-case name used on the command line, in summaries and tables.
    pub fn name(self) -> &'static str {
        match self {
            Settings::Floc => "floc",
            Settings::Reference => "reference",
        }
    }

    /// Parses `floc` or `reference` (the command-line spelling).
    pub fn from_name(name: &str) -> Result<Settings, SceneError> {
        match name {
            "floc" => Ok(Settings::Floc),
            "reference" => Ok(Settings::Reference),
            other => Err(SceneError::invalid("settings", other, "floc or reference")),
        }
    }
}

/// Sound speed of the reference study, m/s.
pub const REFERENCE_SOUND_SPEED: f64 = 1.0;
/// Young's modulus of the solids in the reference settings where the walls allow it, Pa.
pub const REFERENCE_YOUNG_MODULUS: f64 = 1.0e3;
/// The largest Hertz wall-impact overlap δ/R the reference settings accept before they stiffen
/// the solids by a decade.
pub const REFERENCE_WALL_OVERLAP: f64 = 0.5;

/// The keys a bundle fixes (none for `Floc`).
pub fn fixed_keys(settings: Settings) -> &'static [&'static str] {
    match settings {
        Settings::Floc => &[],
        Settings::Reference => &[
            "settings",
            "sph.top_wall_particles",
            "sph.wall_velocity",
            "sph.sound_speed",
            "solids.young_modulus",
            "solids.wall_contact.young_modulus",
        ],
    }
}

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
        match derive(&candidate) {
            Ok(d) if d.wall_impact_overlap.is_none_or(|o| o <= REFERENCE_WALL_OVERLAP) => return Ok(e),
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
