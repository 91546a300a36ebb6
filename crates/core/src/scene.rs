//! The scene model: everything a run needs, as plain serde structs read from RON.
//!
//! Every field has a documented default (`Default` impls below), so a scene file states only
//! what differs from the reference shear cell of model §1. Unknown keys are rejected.
//! Keys, units, defaults and ranges are listed in `docs/scenes.md`; a test keeps it in step.
//!
//! Validation ([`Scene::validate`]) and derived quantities live in [`crate::derived`].

use serde::{Deserialize, Serialize};

use crate::error::SceneError;
pub use crate::settings::Settings;

/// A complete scene. The default is the reference shear cell of model §1
/// (JKR, Re = 15, Ad = 6e-4, 157 primaries).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scene {
    /// Free-text name, copied into outputs.
    pub name: String,
    /// Seed of the portable random generator (ChaCha8) used for solid placement.
    pub seed: u64,
    /// Which bundle of the choices the reference study left open the scene follows
    /// (`Floc` or `Reference`, model §9); a `Reference` scene must hold that bundle's values.
    pub settings: Settings,
    /// The box.
    pub domain: Domain,
    /// The liquid; `None` for a dry (DEM-only) scene.
    pub fluid: Option<Fluid>,
    /// Walls normal to y; `None` for no walls (then y may be periodic).
    pub walls: Option<Walls>,
    /// Solid primaries; `None` for a fluid-only scene.
    pub solids: Option<Solids>,
    /// SPH settings (used only when there is a fluid).
    pub sph: Sph,
    /// DEM settings (used only when there are solids).
    pub dem: Dem,
    /// How the liquid and the primaries act on each other (used only with both).
    pub coupling: Coupling,
    /// Time stepping and run length.
    pub time: Time,
    /// What to write and how often.
    pub output: Output,
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            name: "shear-cell".into(),
            seed: 4821,
            settings: Settings::Floc,
            domain: Domain::default(),
            fluid: Some(Fluid::default()),
            walls: Some(Walls::default()),
            solids: Some(Solids::default()),
            sph: Sph::default(),
            dem: Dem::default(),
            coupling: Coupling::default(),
            time: Time::default(),
            output: Output::default(),
        }
    }
}

/// The box: W × H × L along x, y, z with the lower corner at the origin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Domain {
    /// Edge lengths (W, H, L), m. With walls, H is the gap between the wall planes y = 0 and y = H.
    pub size: [f64; 3],
    /// Periodicity along x, y, z. With walls, y must be bounded.
    pub periodic: [bool; 3],
}

impl Default for Domain {
    fn default() -> Self {
        Self {
            size: [7.5e-5, 2.0e-4, 7.5e-5],
            periodic: [true, false, true],
        }
    }
}

/// Liquid properties and its particle lattice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Fluid {
    /// Rest density ρ0, kg/m³.
    pub density: f64,
    /// Dynamic viscosity μ, Pa·s.
    pub viscosity: f64,
    /// Requested lattice spacing sc, m; rounded per axis to the nearest spacing that tiles the box.
    pub spacing: f64,
    /// Body force per unit mass (e.g. a pressure gradient for Poiseuille flow), m/s².
    pub body_force: [f64; 3],
    /// Initial flow of the fluid (and of randomly placed primaries).
    pub initial: InitialFlow,
}

/// Initial velocity field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum InitialFlow {
    /// At rest (the reference study; Couette start-up).
    Rest,
    /// The steady Couette profile u = U y/H along x, skipping the start-up transient;
    /// randomly placed primaries start with the local fluid velocity.
    Couette,
}

impl Default for Fluid {
    fn default() -> Self {
        Self {
            density: 1000.0,
            viscosity: 1.0e-3,
            spacing: 1.11e-5,
            body_force: [0.0; 3],
            initial: InitialFlow::Rest,
        }
    }
}

/// Walls: layers of rigid SPH particles below y = 0 and above y = H (no force moves them; the
/// top wall's particles translate with it at U along the periodic x unless
/// `sph.top_wall_particles` is `Frozen`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Walls {
    /// Number of particle layers per wall; `None` = the fewest whose thickness reaches the kernel support.
    pub layers: Option<u32>,
    /// Motion of the top wall along +x (the bottom wall is at rest).
    pub top: TopWall,
}

impl Default for Walls {
    fn default() -> Self {
        Self {
            layers: None,
            top: TopWall::Reynolds(15.0),
        }
    }
}

/// How the top-wall velocity U (along +x) is given.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TopWall {
    /// At rest (e.g. Poiseuille flow).
    AtRest,
    /// U in m/s.
    Velocity(f64),
    /// Reynolds number Re = ρ U H / μ (model §2), needs a fluid.
    Reynolds(f64),
}

/// How many primaries.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Amount {
    /// An explicit primary count.
    Count(u32),
    /// A true volume fraction of the space available to the solids (the box between the walls), 0..1.
    VolumeFraction(f64),
}

/// Normal contact law of the solids (model §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AdhesionModel {
    /// Hertz elasticity, no adhesion.
    Hertz,
    /// Hertz plus Derjaguin–Muller–Toporov adhesion.
    Dmt,
    /// Johnson–Kendall–Roberts adhesion with hysteresis.
    Jkr,
}

/// How the surface energy γ is given.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum SurfaceEnergy {
    /// Adhesion number Ad = γ d ρp / μ² (model §2), needs a fluid.
    AdhesionNumber(f64),
    /// γ in J/m².
    Gamma(f64),
}

/// Solid primaries (monodisperse spheres) and their contact parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Solids {
    /// Count or volume fraction.
    pub amount: Amount,
    /// Diameter d, m.
    pub diameter: f64,
    /// Material density ρp, kg/m³.
    pub density: f64,
    /// Young's modulus E, Pa. Not fixed by the reference study; 1e5 Pa keeps the Hertz overlap
    /// under the shear forces of the reference cell below a few per cent of the radius.
    pub young_modulus: f64,
    /// Poisson ratio ν.
    pub poisson_ratio: f64,
    /// Normal contact law.
    pub adhesion: AdhesionModel,
    /// Surface energy γ (ignored for `Hertz`).
    pub surface_energy: SurfaceEnergy,
    /// Viscoelastic damping η_n0 of F_damp = −η_n0 a m_eff v_n, 1/(m·s) (LAMMPS `viscoelastic`).
    pub normal_damping: f64,
    /// Coulomb friction coefficient μ_t.
    pub friction: f64,
    /// Mindlin tangential stiffness k_t of F_t = −k_t a ξ, Pa; `None` = 8 G_eff.
    pub tangential_stiffness: Option<f64>,
    /// Rolling-resistance coefficient (dimensionless); 0 = off.
    pub rolling_friction: f64,
    /// Contact of solids with the wall planes.
    pub wall_contact: WallContact,
    /// Where the primaries start.
    pub placement: Placement,
    /// Initial speed of every primary in a random direction (seeded), m/s; 0 = at rest.
    /// Ignored for explicit placement, which gives each velocity.
    pub initial_speed: f64,
    /// A constant force per unit mass on every primary, m/s² (gravity less buoyancy, or a
    /// primary towed through the liquid); zero by default.
    pub body_force: [f64; 3],
}

/// Initial placement of the primaries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Placement {
    /// Random sequential addition, no overlaps (see `floc_core::builder`).
    Random,
    /// Explicit positions and velocities; `amount` must then be `Count(n)` with n entries.
    Explicit(Vec<Primary>),
}

/// One explicitly placed primary.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Primary {
    /// Centre, m.
    pub position: [f64; 3],
    /// Velocity, m/s.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// A constant force on this primary, N (in addition to `solids.body_force`): a primary
    /// towed through the liquid, or two pushed together.
    #[serde(default)]
    pub force: [f64; 3],
    /// Held in place: the primary neither moves nor turns (its velocity must be zero); the
    /// liquid and its contacts still act on it, and the fluid feels it.
    #[serde(default)]
    pub held: bool,
}

impl Default for Solids {
    fn default() -> Self {
        Self {
            amount: Amount::Count(157),
            diameter: 6.0e-6,
            density: 1000.0,
            young_modulus: 1.0e5,
            poisson_ratio: 0.33,
            adhesion: AdhesionModel::Jkr,
            surface_energy: SurfaceEnergy::AdhesionNumber(6.0e-4),
            normal_damping: 1.0e11,
            friction: 0.5,
            tangential_stiffness: None,
            rolling_friction: 0.0,
            wall_contact: WallContact::default(),
            placement: Placement::Random,
            initial_speed: 0.0,
            body_force: [0.0; 3],
        }
    }
}

/// Solid–wall DEM contact against the wall planes (model §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WallContact {
    /// Whether the solids feel a Hertz contact with the wall planes.
    pub enabled: bool,
    /// Whether that contact is adhesive (same law and γ as between solids).
    pub adhesion: bool,
    /// Young's modulus of the wall, Pa; `None` = that of the solids.
    pub young_modulus: Option<f64>,
}

impl Default for WallContact {
    fn default() -> Self {
        Self {
            enabled: true,
            adhesion: false,
            young_modulus: None,
        }
    }
}

/// SPH kernel (model §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kernel {
    /// Lucy quartic, the reference.
    Lucy,
    /// Wendland C2.
    WendlandC2,
}

/// Kernel support radius h.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Support {
    /// h in m.
    Length(f64),
    /// h as a multiple of the (requested) fluid spacing.
    Ratio(f64),
}

/// Reference sound speed c0 of the Tait equation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum SoundSpeed {
    /// c0 in m/s (the reference study: 1 m/s).
    Fixed(f64),
    /// c0 = k · U_max, where U_max is the largest expected fluid speed (wall speed, or the
    /// Poiseuille centre-line speed); k = 10 gives Ma = 0.1.
    MachFactor(f64),
}

/// Viscous terms of the SPH momentum equation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Viscosity {
    /// Morris et al. laminar viscosity with the physical μ (the default).
    Morris,
    /// Monaghan artificial viscosity only, with factor β.
    Artificial(f64),
    /// Both, artificial with factor β.
    MorrisAndArtificial(f64),
}

/// How the fluid density evolves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DensityMethod {
    /// Continuity equation dρ/dt = Σ m_j v_ij·∇W_ij.
    Continuity,
    /// Summation density ρ_i = Σ m_j W_ij.
    Summation,
}

/// How wall-particle density is set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WallDensity {
    /// Integrated with the continuity equation like the fluid.
    Continuity,
    /// Shepard-extrapolated from the neighbouring fluid every step.
    Extrapolated,
}

/// How the density of a primary that is a boundary particle of the SPH sums is set
/// (`coupling.hydrodynamics: BoundaryParticles`, model §5a); its pressure in the pair force is
/// the Tait pressure of that density.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SolidDensity {
    /// Shepard-extrapolated from the neighbouring fluid at every evaluation: the primary's
    /// pressure is that of the liquid around it.
    Extrapolated,
    /// Integrated with the continuity equation from ρ0, as the fluid's and as the LAMMPS cell's
    /// `fix sph` integrates it: dρ_s/dt = Σ_fluid j m_j v_sj·∇W_sj, so ρ_s − Σ_j m_j W_sj stays
    /// what it was at the start along the primary's path.
    Continuity,
}

/// Velocity that wall particles carry into the viscous term.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WallVelocity {
    /// The wall velocity itself (as LAMMPS walls): the effective no-slip plane then
    /// lies about one spacing beyond the wall (measured: partial slip, model §6).
    Prescribed,
    /// Adami et al. (2012): 2 v_wall − ṽ, ṽ the Shepard average of the neighbouring fluid
    /// velocity, which puts the no-slip plane on the wall plane.
    Extrapolated,
}

/// What the particles of the moving top wall do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TopWallParticles {
    /// They translate with the wall (x += U Δt, along the periodic x): each particle's
    /// velocity is the rate of change of its position, as the continuity equation assumes,
    /// and the two walls are the same boundary, each in its own frame.
    Translating,
    /// They stay where they were built while carrying U (model §3 and the LAMMPS cell): the
    /// fluid next to the top wall slides over a static lattice, and plane Couette flow loses
    /// its top–bottom symmetry (README "Choices").
    Frozen,
}

/// SPH settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sph {
    /// Kernel.
    pub kernel: Kernel,
    /// Support radius h.
    pub support: Support,
    /// Sound speed c0.
    pub sound_speed: SoundSpeed,
    /// Viscous terms.
    pub viscosity: Viscosity,
    /// Density evolution.
    pub density: DensityMethod,
    /// Wall density.
    pub wall_density: WallDensity,
    /// Density of the primaries in the sums (boundary-particle coupling only).
    pub solid_density: SolidDensity,
    /// Wall velocity in the viscous term.
    pub wall_velocity: WallVelocity,
    /// Whether the top wall's particles move with it.
    pub top_wall_particles: TopWallParticles,
    /// Normalise the Morris viscous term by its discrete second moment, so that the effective
    /// viscosity equals μ/ρ on the lattice (the plain form gives 0.93 μ/ρ at h/Δx = 2.34).
    pub viscosity_correction: bool,
    /// Optional short-range fluid–solid repulsion for fast flows (model §5): a linear spring
    /// that keeps fluid particle centres out of the primaries (see `Derived::repulsion`).
    pub solid_repulsion: bool,
    /// δ of the Molteni–Colagrossi density diffusion in the continuity equation (0 = off, the
    /// plain continuity of model §3, the default):
    /// dρ_i/dt += δ (h/2) c0 Σ_fluid j 2 (ρ_j − ρ_i)(−r W′)/(r² + ε h²) V_j, h the support.
    pub density_diffusion: f64,
}

impl Default for Sph {
    fn default() -> Self {
        Self {
            kernel: Kernel::Lucy,
            support: Support::Length(2.6e-5),
            sound_speed: SoundSpeed::Fixed(1.0),
            viscosity: Viscosity::Morris,
            density: DensityMethod::Continuity,
            wall_density: WallDensity::Continuity,
            solid_density: SolidDensity::Extrapolated,
            wall_velocity: WallVelocity::Extrapolated,
            top_wall_particles: TopWallParticles::Translating,
            viscosity_correction: true,
            solid_repulsion: false,
            density_diffusion: 0.0,
        }
    }
}

/// DEM settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Dem {
    /// DEM step as a fraction of the contact time t_c (model §6).
    pub contact_step_fraction: f64,
    /// Impact speed used in the Hertz contact time, m/s; `None` = the wall speed U, at least 1e-2 m/s.
    pub impact_velocity: Option<f64>,
    /// Whether solids rotate.
    pub rotation: bool,
}

impl Default for Dem {
    fn default() -> Self {
        Self {
            contact_step_fraction: 0.05,
            impact_velocity: None,
            rotation: true,
        }
    }
}

/// How the liquid acts on the primaries (model §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Hydrodynamics {
    /// Each primary is a moving boundary particle of the SPH sums (the reference study's
    /// coupling, model §5a). A primary smaller than the fluid spacing then feels about 1/15
    /// of its Stokes drag (docs/verification.md).
    BoundaryParticles,
    /// Stokes drag and torque on each primary from the liquid's velocity and vorticity at its
    /// centre, the reaction given back to the liquid, and squeeze-film lubrication between
    /// primaries and against the walls (model §5b).
    Stokes,
}

/// The coupling of liquid and primaries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Coupling {
    /// The hydrodynamic model; `None` = that of the scene's `settings` (`Floc`: `Stokes`,
    /// `Reference`: `BoundaryParticles`; see [`Scene::hydrodynamics`]).
    pub hydrodynamics: Option<Hydrodynamics>,
    /// Squeeze-film lubrication between primaries and against the walls (`Stokes` only).
    pub lubrication: bool,
    /// Gap below which the film's resistance is held at its value there, as a fraction of the
    /// primary radius a (`Stokes` only).
    pub lubrication_min_gap: f64,
    /// Gap beyond which the film exerts no force, as a fraction of a (`Stokes` only).
    pub lubrication_range: f64,
}

impl Default for Coupling {
    fn default() -> Self {
        Self {
            hydrodynamics: None,
            lubrication: true,
            lubrication_min_gap: 0.01,
            lubrication_range: 1.0,
        }
    }
}

/// Time step choice.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TimeStep {
    /// The largest step every bound allows.
    Automatic,
    /// A fixed step, s; refused if above a bound (unless `check_bounds` is false).
    Fixed(f64),
}

/// DEM sub-steps per outer (SPH) step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Substeps {
    /// As many as the contact bound needs.
    Automatic,
    /// A fixed number.
    Fixed(u32),
}

/// When the run ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum End {
    /// After this much simulated time, s.
    Time(f64),
    /// After this many outer steps.
    Steps(u64),
}

/// Time stepping and run length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Time {
    /// Outer step.
    pub dt: TimeStep,
    /// DEM sub-cycling.
    pub dem_substeps: Substeps,
    /// Acoustic CFL number C of dt ≤ C h/(c0 + |v|max), h the kernel support; 0.125 is the
    /// default (0.25 was measured unstable with the half-step density of LAMMPS, model §6).
    pub acoustic_cfl: f64,
    /// Viscous number C of dt ≤ C h²/ν, h the kernel support. The usual 0.125 is for a
    /// smoothing length; with the support it is measured unstable (so is 0.05): 0.03 is the default.
    pub viscous_cfl: f64,
    /// Body-force number of dt ≤ C √(h/|a|).
    pub force_cfl: f64,
    /// Refuse a fixed step above a bound. `false` reproduces a literal setting at the user's risk.
    pub check_bounds: bool,
    /// Run length.
    pub end: End,
    /// Stop early once ⟨n⟩ is steady (also `floc run --until-steady`).
    pub until_steady: bool,
}

impl Default for Time {
    fn default() -> Self {
        Self {
            dt: TimeStep::Automatic,
            dem_substeps: Substeps::Automatic,
            acoustic_cfl: 0.125,
            viscous_cfl: 0.03,
            force_cfl: 0.25,
            check_bounds: true,
            end: End::Time(1.0),
            until_steady: false,
        }
    }
}

/// Outputs and their intervals (simulated seconds; `None` = off).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Output {
    /// Interval of `timeseries.csv` samples, s.
    pub sample_interval: f64,
    /// Interval of snapshots, s.
    pub snapshot_interval: Option<f64>,
    /// Snapshot as LAMMPS `dump custom` text.
    pub lammps_dump: bool,
    /// Snapshot as VTK `.vtp` + `.pvd`.
    pub vtk: bool,
    /// Interval of checkpoints, s.
    pub checkpoint_interval: Option<f64>,
    /// Number of bins of the fluid velocity profile across y.
    pub profile_bins: u32,
}

impl Default for Output {
    fn default() -> Self {
        Self {
            sample_interval: 1.0e-3,
            snapshot_interval: None,
            lammps_dump: true,
            vtk: false,
            checkpoint_interval: None,
            profile_bins: 10,
        }
    }
}

/// The embedded default scene file (`scenes/shear-cell.ron`), used when `floc` is given none.
pub const DEFAULT_SCENE_RON: &str = include_str!("../../../scenes/shear-cell.ron");

impl Scene {
    /// Parses a scene from RON text. Unknown keys and malformed values are errors that name
    /// the key and the position. The result is not yet validated.
    pub fn from_ron(text: &str) -> Result<Scene, SceneError> {
        ron::Options::default()
            .from_str(text)
            .map_err(|e| SceneError::Parse(e.to_string()))
    }

    /// The scene as pretty RON text (round-trips through [`Scene::from_ron`]).
    pub fn to_ron(&self) -> String {
        let cfg = ron::ser::PrettyConfig::new().struct_names(false);
        ron::ser::to_string_pretty(self, cfg).expect("a Scene always serialises")
    }

    /// The hydrodynamic model the scene runs: `coupling.hydrodynamics`, or where that is `None`
    /// the one of its named settings (`Floc`: `Stokes`, verified against Stokes flow;
    /// `Reference`: `BoundaryParticles`, the reference study's coupling).
    pub fn hydrodynamics(&self) -> Hydrodynamics {
        self.coupling.hydrodynamics.unwrap_or(match self.settings {
            Settings::Floc => Hydrodynamics::Stokes,
            Settings::Reference => Hydrodynamics::BoundaryParticles,
        })
    }

    /// The embedded default scene (the reference shear cell).
    pub fn embedded_default() -> Scene {
        Scene::from_ron(DEFAULT_SCENE_RON).expect("the embedded scene parses")
    }

    /// Sets one key from a `path.to.key=value` override (`floc run --set`); the value is written
    /// in RON, e.g. `walls.top=Reynolds(50.0)` or `solids.amount=Count(47)`. Any key of the file
    /// format can be set, and the result is checked exactly like a file (unknown keys rejected).
    pub fn with_override(&self, assignment: &str) -> Result<Scene, SceneError> {
        crate::overrides::apply(self, assignment)
    }
}
