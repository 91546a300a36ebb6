//! Named settings: the choices the reference study left open, as two bundles (model §9).
//!
//! The study fixes the cell, the fluid, the primaries and the grid, but not the solids'
//! Young's modulus, the wall treatment beyond "frozen particles" or how its 5.7e-6 s step
//! resolved a contact. A scene says which bundle it follows in its `settings` key:
//! - [`Settings::Floc`]: floc's defaults, the choices its verification supports (translating
//!   top-wall particles, extrapolated wall velocity, c0 = 10 U where a sweep sets it,
//!   E = 1e5 Pa). Any key may then be changed.
//! - [`Settings::Reference`]: the study's setup as literally as floc runs it: frozen top-wall
//!   particles carrying U, the wall velocity prescribed, c0 = 1 m/s, and a solid as soft as
//!   the LAMMPS reference cell's, E = 1e3 Pa, which the study's step can sample. A scene labelled
//!   `Reference` must hold these values; `floc_coupling::settings` applies and checks the
//!   bundle (its modulus depends on the step's wall-impact check, which lives there).
//!
//! The reference solids: the study stepped its contacts with its SPH step, 5.7e-6 s, and no
//! sub-steps, which samples a contact at all only if the solid is soft: E = 1e3 Pa (the LAMMPS
//! reference cell's value) gives a Hertz–JKR contact time of about 3e-5 s in the reference cell,
//! five of those steps, where E = 1e5 Pa (4.5e-6 s) would pass within one. floc still resolves
//! the contact with its own sub-steps (six a step at Re 15). But a primary striking a wall at
//! the wall speed U overlaps it by δ = (15 m U²/(16 E* √R))^(2/5), and with E = 1e3 Pa that
//! passes half a radius at Re 50 and the whole radius at Re 150, where the wall could no longer
//! keep primaries in the channel (a stiffer wall alone cannot help: E* of a soft solid on a
//! rigid wall is only twice that on itself). So the reference E is the softest of 1e3, 1e4, 1e5 Pa that holds δ ≤ R/2:
//! 1e3 Pa up to Re 15, 1e4 Pa at Re 50, 1e5 Pa at Re 150 in the reference cell.

use serde::{Deserialize, Serialize};

use crate::error::SceneError;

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
