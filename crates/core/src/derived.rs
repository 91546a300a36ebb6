//! Validation of a [`Scene`] and the quantities it states or implies: Re, Ad, Mach, the
//! fluid lattice, the wall layers, the particle counts, the modules a run composes.
//!
//! The time step is not derived here: its bounds are SPH and contact physics, which
//! `floc-sph` and `floc-dem-contact` own, and `floc_coupling::StepPlan` picks it from them.
//! `floc_coupling::validate` runs both.

use std::f64::consts::PI;

use glam::DVec3;
use serde::Serialize;

use crate::error::SceneError;
use crate::scene::*;
use crate::sim_box::SimBox;

/// Random sequential addition of equal spheres jams near this volume fraction (3-D); a
/// requested fraction above it cannot be placed without overlaps.
pub const RSA_JAMMING_FRACTION: f64 = 0.38;

/// Fluid lattice that tiles the box exactly.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Lattice {
    /// Cells (fluid particles) along x, y, z.
    pub cells: [u32; 3],
    /// Spacing along x, y, z after rounding, m.
    pub spacing: [f64; 3],
}

impl Lattice {
    /// Volume of one lattice cell, m³ (fluid particle mass = ρ0 × this).
    pub fn cell_volume(&self) -> f64 {
        self.spacing[0] * self.spacing[1] * self.spacing[2]
    }
}

/// Particle counts by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// Fluid particles.
    pub fluid: usize,
    /// Wall particles (both walls).
    pub wall: usize,
    /// Solid primaries.
    pub solid: usize,
    /// All particles.
    pub total: usize,
}

/// Everything derived from a valid scene but its time step (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Derived {
    /// The whole box, walls included (y from −layers·dy to H + layers·dy when there are walls).
    pub sim_box: SimBox,
    /// Fluid lattice, if there is a fluid.
    pub lattice: Option<Lattice>,
    /// Wall layers per wall (0 without fluid: dry walls are planes only).
    pub wall_layers: u32,
    /// Kernel support h, m.
    pub support: Option<f64>,
    /// Top-wall velocity U along +x, m/s.
    pub top_velocity: f64,
    /// Largest expected fluid speed (U, or the Poiseuille centre-line speed), m/s.
    pub max_speed: f64,
    /// Reference sound speed c0, m/s.
    pub sound_speed: Option<f64>,
    /// Reynolds number ρ U H / μ.
    pub re: Option<f64>,
    /// Adhesion number γ d ρp / μ².
    pub ad: Option<f64>,
    /// Mach number U_max / c0.
    pub mach: Option<f64>,
    /// Surface energy γ, J/m² (0 for Hertz).
    pub surface_energy: f64,
    /// Solid count.
    pub solid_count: usize,
    /// True solid volume fraction of the space between the walls.
    pub solid_volume_fraction: f64,
    /// Particle counts.
    pub counts: Counts,
    /// The modules a run of this scene composes (`floc_coupling::StepPlan` adds those of
    /// its step: DEM sub-cycling, the fluid–solid repulsion).
    pub modules: Vec<String>,
    /// Warnings (Mach above 0.1, overlapping explicit primaries, and from
    /// `floc_coupling::StepPlan` a step above a bound that was allowed, ...).
    pub warnings: Vec<String>,
}

/// `v` if finite and > 0, else the error naming `key`.
pub fn positive(key: &str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(SceneError::invalid(key, v, "must be a finite number > 0"))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(SceneError::invalid(key, v, "must be a finite number ≥ 0"))
    }
}

fn in_range(key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<f64, SceneError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(SceneError::invalid(
            key,
            v,
            format!("must lie in [{lo}, {hi}] ({what})"),
        ))
    }
}

impl Scene {
    /// Validates the scene and computes what it implies, but not its time step (see the
    /// module documentation). The error names the key, the value and the bound.
    pub fn validate(&self) -> Result<Derived, SceneError> {
        derive(self)
    }
}

/// Axis names, for messages.
const AXES: [&str; 3] = ["x", "y", "z"];

/// The modules and warnings the parts of [`derive`] note as they go, in order.
#[derive(Default)]
struct Notes {
    modules: Vec<String>,
    warnings: Vec<String>,
}

/// See [`Scene::validate`]: the domain, the fluid and its lattice, the walls, the flow, the
/// solids, the time and output settings, then the box and the counts, each in a function of
/// its own below.
pub fn derive(s: &Scene) -> Result<Derived, SceneError> {
    let mut notes = Notes::default();
    check_domain(s)?;
    let fluid = fluid_lattice(s)?;
    let (lattice, support) = (fluid.map(|f| f.0), fluid.map(|f| f.1));
    let walls = walls(s, lattice.as_ref(), support, &mut notes)?;
    let flow = flow(s, support, walls.top_velocity, &mut notes)?;
    let solids = solids(s, &mut notes)?;
    check_coupling(s)?;
    check_time_and_output(s)?;
    let (sim_box, counts) = box_and_counts(s, lattice.as_ref(), walls.layers, solids.count)?;
    Ok(Derived {
        sim_box,
        lattice,
        wall_layers: walls.layers,
        support,
        top_velocity: walls.top_velocity,
        max_speed: flow.max_speed,
        sound_speed: flow.sound_speed,
        re: walls.re,
        ad: solids.ad,
        mach: flow.mach,
        surface_energy: solids.gamma,
        solid_count: solids.count,
        solid_volume_fraction: solids.fraction,
        counts,
        modules: notes.modules,
        warnings: notes.warnings,
    })
}

/// The box edges and periodicity, and that there is something in the box.
fn check_domain(s: &Scene) -> Result<(), SceneError> {
    for a in 0..3 {
        positive(&format!("domain.size[{a}]"), s.domain.size[a])?;
    }
    if s.walls.is_some() && s.domain.periodic[1] {
        return Err(SceneError::invalid(
            "domain.periodic",
            format!("{:?}", s.domain.periodic),
            "walls are normal to y, so y must not be periodic",
        ));
    }
    if s.fluid.is_none() && s.solids.is_none() {
        return Err(SceneError::invalid(
            "fluid, solids",
            "None, None",
            "a scene needs a fluid, solids, or both",
        ));
    }
    Ok(())
}

/// The fluid lattice that tiles the box and the kernel support h (m), when there is a fluid.
fn fluid_lattice(s: &Scene) -> Result<Option<(Lattice, f64)>, SceneError> {
    let Some(f) = &s.fluid else {
        return Ok(None);
    };
    positive("fluid.density", f.density)?;
    positive("fluid.viscosity", f.viscosity)?;
    positive("fluid.spacing", f.spacing)?;
    for (a, g) in f.body_force.iter().enumerate() {
        if !g.is_finite() {
            return Err(SceneError::invalid(
                &format!("fluid.body_force[{a}]"),
                g,
                "must be finite",
            ));
        }
    }
    for a in 0..3 {
        if !(s.domain.periodic[a] || a == 1 && s.walls.is_some()) {
            return Err(SceneError::invalid(
                "domain.periodic",
                format!("{:?}", s.domain.periodic),
                format!(
                    "a fluid needs axis {} periodic or bounded by walls (walls exist only normal to y)",
                    AXES[a]
                ),
            ));
        }
    }
    let mut cells = [0u32; 3];
    let mut spacing = [0.0; 3];
    for a in 0..3 {
        let n = (s.domain.size[a] / f.spacing).round();
        if n < 1.0 {
            return Err(SceneError::invalid(
                "fluid.spacing",
                f.spacing,
                format!(
                    "the lattice cannot tile the box: it must be at most twice the box edge along {} ({} m)",
                    AXES[a], s.domain.size[a]
                ),
            ));
        }
        if n > 1.0e7 {
            return Err(SceneError::invalid(
                "fluid.spacing",
                f.spacing,
                "gives more than 1e7 cells along an axis",
            ));
        }
        cells[a] = n as u32;
        spacing[a] = s.domain.size[a] / n;
    }
    let hh = match s.sph.support {
        Support::Length(h) => positive("sph.support", h)?,
        Support::Ratio(r) => positive("sph.support", r)? * f.spacing,
    };
    let ratio = hh / spacing.iter().cloned().fold(0.0, f64::max);
    if !(1.5..=5.0).contains(&ratio) {
        return Err(SceneError::invalid(
            "sph.support",
            hh,
            format!("h / spacing = {ratio:.3} must lie in [1.5, 5] for a usable neighbour count (reference 2.3–2.6)"),
        ));
    }
    for a in 0..3 {
        if s.domain.periodic[a] && hh >= 0.5 * s.domain.size[a] {
            return Err(SceneError::invalid(
                "sph.support",
                hh,
                format!(
                    "must be below half the periodic length along {} ({} m) for a unique minimum image",
                    AXES[a],
                    0.5 * s.domain.size[a]
                ),
            ));
        }
    }
    Ok(Some((Lattice { cells, spacing }, hh)))
}

/// The walls' layers of particles, the top wall's velocity and Re (zero and `None` without walls).
struct Walls {
    /// Wall layers per wall (0 without fluid: dry walls are planes only).
    layers: u32,
    /// Top-wall velocity U along +x, m/s.
    top_velocity: f64,
    /// Reynolds number ρ U H / μ.
    re: Option<f64>,
}

/// The walls: U (given, or from Re), and as many layers of particles as the kernel support needs.
fn walls(
    s: &Scene,
    lattice: Option<&Lattice>,
    support: Option<f64>,
    notes: &mut Notes,
) -> Result<Walls, SceneError> {
    let Some(wl) = &s.walls else {
        return Ok(Walls {
            layers: 0,
            top_velocity: 0.0,
            re: None,
        });
    };
    let h_gap = s.domain.size[1];
    let mut layers = 0;
    let mut re = None;
    let top_velocity = match wl.top {
        TopWall::AtRest => 0.0,
        TopWall::Velocity(u) => {
            if !u.is_finite() {
                return Err(SceneError::invalid("walls.top", u, "Velocity must be finite"));
            }
            u
        }
        TopWall::Reynolds(r) => {
            let f = s.fluid.as_ref().ok_or_else(|| {
                SceneError::invalid(
                    "walls.top",
                    format!("Reynolds({r})"),
                    "a Reynolds number needs a fluid; give Velocity(m/s)",
                )
            })?;
            non_negative("walls.top", r)?;
            r * f.viscosity / (f.density * h_gap)
        }
    };
    if let (Some(f), Some(lat), Some(hh)) = (&s.fluid, lattice, support) {
        let dy = lat.spacing[1];
        let needed = (hh / dy - 1e-9).ceil().max(1.0) as u32;
        layers = match wl.layers {
            None => needed,
            Some(n) if n >= needed && n <= 64 => n,
            Some(n) => {
                return Err(SceneError::invalid(
                    "walls.layers",
                    n,
                    format!(
                        "each wall must be at least as thick as the kernel support {hh:.3e} m: needs {needed} to 64 layers of {dy:.3e} m"
                    ),
                ))
            }
        };
        re = Some(f.density * top_velocity * h_gap / f.viscosity);
        let top_particles = match s.sph.top_wall_particles {
            crate::scene::TopWallParticles::Translating => "its particles translating with it",
            crate::scene::TopWallParticles::Frozen => "its particles frozen",
        };
        notes.modules.push(format!(
            "walls: {layers} rigid layers each, top at U = {top_velocity:.4e} m/s, {top_particles}"
        ));
    } else {
        notes
            .modules
            .push("walls: planes y = 0 and y = H (no fluid, so no wall particles)".into());
    }
    Ok(Walls {
        layers,
        top_velocity,
        re,
    })
}

/// The flow: its largest expected speed, the sound speed and Mach number.
struct Flow {
    /// Largest expected fluid speed (U, or the Poiseuille centre-line speed), m/s.
    max_speed: f64,
    /// Reference sound speed c0, m/s.
    sound_speed: Option<f64>,
    /// Mach number U_max / c0.
    mach: Option<f64>,
}

/// The flow of the fluid (if any) driven by the top wall at `top_velocity` (m/s) or a body
/// force, and the SPH options.
fn flow(s: &Scene, support: Option<f64>, top_velocity: f64, notes: &mut Notes) -> Result<Flow, SceneError> {
    let mut max_speed = top_velocity.abs();
    let (Some(f), Some(hh)) = (&s.fluid, support) else {
        return Ok(Flow {
            max_speed,
            sound_speed: None,
            mach: None,
        });
    };
    let h_gap = s.domain.size[1];
    let g = DVec3::from_array(f.body_force).length();
    if g > 0.0 && s.walls.is_some() {
        max_speed = max_speed.max(g * h_gap * h_gap * f.density / (8.0 * f.viscosity));
    }
    let c0 = match s.sph.sound_speed {
        SoundSpeed::Fixed(c) => positive("sph.sound_speed", c)?,
        SoundSpeed::MachFactor(k) => {
            positive("sph.sound_speed", k)?;
            if max_speed <= 0.0 {
                return Err(SceneError::invalid(
                    "sph.sound_speed",
                    format!("MachFactor({k})"),
                    "needs a moving wall or a body force to set U_max; give Fixed(m/s)",
                ));
            }
            k * max_speed
        }
    };
    let ma = max_speed / c0;
    if ma > 0.1 {
        notes.warnings.push(format!(
            "Mach number {ma:.3} is above 0.1: the liquid is not weakly compressible; consider sph.sound_speed: MachFactor(10.0)"
        ));
    }
    match s.sph.viscosity {
        Viscosity::Morris => {}
        Viscosity::Artificial(b) => {
            positive("sph.viscosity", b)?;
        }
        Viscosity::MorrisAndArtificial(b) => {
            non_negative("sph.viscosity", b)?;
        }
    }
    in_range(
        "sph.density_diffusion",
        s.sph.density_diffusion,
        0.0,
        1.0,
        "δ of δ-SPH; 0.1 is the usual value",
    )?;
    notes.modules.push(format!(
        "sph: {:?} kernel h = {hh:.3e} m, {:?} viscosity, {:?} density (diffusion δ = {}), c0 = {c0:.4} m/s",
        s.sph.kernel, s.sph.viscosity, s.sph.density, s.sph.density_diffusion
    ));
    Ok(Flow {
        max_speed,
        sound_speed: Some(c0),
        mach: Some(ma),
    })
}

/// The primaries: their count and volume fraction, the surface energy γ and Ad.
struct SolidsDerived {
    /// Adhesion number γ d ρp / μ² (with a fluid and adhesion).
    ad: Option<f64>,
    /// Surface energy γ, J/m² (0 for Hertz).
    gamma: f64,
    /// Primaries.
    count: usize,
    /// True solid volume fraction of the space between the walls.
    fraction: f64,
}

/// Validates the solids (material, amount, explicit placement) and derives their count and γ.
fn solids(s: &Scene, notes: &mut Notes) -> Result<SolidsDerived, SceneError> {
    let Some(so) = &s.solids else {
        return Ok(SolidsDerived {
            ad: None,
            gamma: 0.0,
            count: 0,
            fraction: 0.0,
        });
    };
    let [w, h_gap, l] = s.domain.size;
    let mut ad = None;
    let mut gamma = 0.0;
    let d = positive("solids.diameter", so.diameter)?;
    let rho_p = positive("solids.density", so.density)?;
    positive("solids.young_modulus", so.young_modulus)?;
    in_range(
        "solids.poisson_ratio",
        so.poisson_ratio,
        0.0,
        0.499,
        "elastic solids",
    )?;
    non_negative("solids.normal_damping", so.normal_damping)?;
    for (a, g) in so.body_force.iter().enumerate() {
        if !g.is_finite() {
            return Err(SceneError::invalid(
                &format!("solids.body_force[{a}]"),
                g,
                "must be a finite number (m/s²)",
            ));
        }
    }
    non_negative("solids.friction", so.friction)?;
    non_negative("solids.rolling_friction", so.rolling_friction)?;
    if let Some(kt) = so.tangential_stiffness {
        positive("solids.tangential_stiffness", kt)?;
    }
    if let Some(ew) = so.wall_contact.young_modulus {
        positive("solids.wall_contact.young_modulus", ew)?;
    }
    for a in 0..3 {
        let room = if a == 1 && s.walls.is_some() {
            h_gap / 3.0
        } else {
            0.5 * s.domain.size[a]
        };
        if d >= room {
            return Err(SceneError::invalid(
                "solids.diameter",
                d,
                format!("must be below {room:.3e} m to fit the box along {}", AXES[a]),
            ));
        }
    }
    if so.adhesion != AdhesionModel::Hertz {
        gamma = match so.surface_energy {
            SurfaceEnergy::Gamma(g) => non_negative("solids.surface_energy", g)?,
            SurfaceEnergy::AdhesionNumber(a) => {
                let f = s.fluid.as_ref().ok_or_else(|| {
                    SceneError::invalid(
                        "solids.surface_energy",
                        format!("AdhesionNumber({a})"),
                        "an adhesion number needs a fluid viscosity; give Gamma(J/m²)",
                    )
                })?;
                non_negative("solids.surface_energy", a)? * f.viscosity * f.viscosity / (d * rho_p)
            }
        };
        if let Some(f) = &s.fluid {
            ad = Some(gamma * d * rho_p / (f.viscosity * f.viscosity));
        }
    }
    let v_particle = PI * d * d * d / 6.0;
    let v_avail = w * h_gap * l;
    non_negative("solids.initial_speed", so.initial_speed)?;
    let solid_count = match so.amount {
        Amount::Count(n) => n as usize,
        Amount::VolumeFraction(phi) => {
            in_range(
                "solids.amount",
                phi,
                0.0,
                RSA_JAMMING_FRACTION,
                "random sequential addition jams near 0.38",
            )?;
            (phi * v_avail / v_particle).round() as usize
        }
    };
    if let Placement::Explicit(list) = &so.placement {
        check_explicit_placement(s, so, list, notes)?;
    }
    let solid_fraction = solid_count as f64 * v_particle / v_avail;
    if solid_fraction > RSA_JAMMING_FRACTION {
        return Err(SceneError::invalid(
            "solids.amount",
            format!("{solid_count} primaries (volume fraction {solid_fraction:.3})"),
            format!("volume fraction must be at most {RSA_JAMMING_FRACTION} to place without overlap"),
        ));
    }
    if solid_count > 0 {
        if let Some(v) = s.dem.impact_velocity {
            positive("dem.impact_velocity", v)?;
        }
        note_dem_modules(s, so, gamma, notes);
    }
    Ok(SolidsDerived {
        ad,
        gamma,
        count: solid_count,
        fraction: solid_fraction,
    })
}

/// An explicit placement: one entry per primary, finite, centres inside the box; warns of
/// primaries that overlap each other or a non-periodic face at the start.
fn check_explicit_placement(
    s: &Scene,
    so: &Solids,
    list: &[Primary],
    notes: &mut Notes,
) -> Result<(), SceneError> {
    let d = so.diameter;
    if !matches!(so.amount, Amount::Count(n) if n as usize == list.len()) {
        return Err(SceneError::invalid(
            "solids.amount",
            format!("{:?}", so.amount),
            format!(
                "explicit placement lists {} primaries, so amount must be Count({})",
                list.len(),
                list.len()
            ),
        ));
    }
    let lo = [0.0, 0.0, 0.0];
    for (k, p) in list.iter().enumerate() {
        if p.force.iter().any(|f| !f.is_finite()) {
            return Err(SceneError::invalid(
                &format!("solids.placement[{k}].force"),
                format!("{:?}", p.force),
                "must be finite (N)",
            ));
        }
        if p.held && p.velocity != [0.0; 3] {
            return Err(SceneError::invalid(
                &format!("solids.placement[{k}].velocity"),
                format!("{:?}", p.velocity),
                "a held primary must have zero velocity",
            ));
        }
        for a in 0..3 {
            let (x, v) = (p.position[a], p.velocity[a]);
            let inside = s.domain.periodic[a] || (x >= lo[a] && x <= s.domain.size[a]);
            if !x.is_finite() || !v.is_finite() || !inside {
                return Err(SceneError::invalid(
                    &format!("solids.placement[{k}]"),
                    format!("position {:?}, velocity {:?}", p.position, p.velocity),
                    format!("must be finite, with the centre inside the box along {}", AXES[a]),
                ));
            }
            if !s.domain.periodic[a] && (x - d / 2.0 < lo[a] || x + d / 2.0 > s.domain.size[a]) {
                notes.warnings.push(format!(
                    "explicit primary {k} overlaps the box boundary along {} at the start",
                    AXES[a]
                ));
            }
        }
    }
    for i in 0..list.len() {
        for j in i + 1..list.len() {
            let dij: f64 = (0..3)
                .map(|a| {
                    let mut x = list[j].position[a] - list[i].position[a];
                    if s.domain.periodic[a] {
                        x -= s.domain.size[a] * (x / s.domain.size[a]).round();
                    }
                    x * x
                })
                .sum::<f64>()
                .sqrt();
            if dij < d {
                notes.warnings.push(format!(
                    "explicit primaries {i} and {j} overlap by {:.3e} m at the start: contact forces will push them apart",
                    d - dij
                ));
            }
        }
    }
    Ok(())
}

/// The DEM modules a scene with primaries composes (`gamma` its surface energy, J/m²).
fn note_dem_modules(s: &Scene, so: &Solids, gamma: f64, notes: &mut Notes) {
    notes.modules.push(format!(
        "dem: Hertz{} normal law, viscoelastic damping, Mindlin friction{}{}",
        match so.adhesion {
            AdhesionModel::Hertz => String::new(),
            m => format!(" + {m:?} adhesion (γ = {gamma:.3e} J/m²)"),
        },
        if s.dem.rotation { ", rotation" } else { "" },
        if so.rolling_friction > 0.0 {
            ", rolling resistance"
        } else {
            ""
        },
    ));
    if s.walls.is_some() && so.wall_contact.enabled {
        notes.modules.push(format!(
            "solid–wall contact: Hertz{}",
            if so.wall_contact.adhesion {
                " with adhesion"
            } else {
                ""
            }
        ));
    }
    if s.fluid.is_some() {
        let c = &s.coupling;
        notes.modules.push(match s.hydrodynamics() {
            Hydrodynamics::BoundaryParticles => format!(
                "coupling: solids as moving SPH boundary particles, their density {}",
                match s.sph.solid_density {
                    SolidDensity::Extrapolated => "extrapolated from the fluid",
                    SolidDensity::Continuity => "by continuity",
                }
            ),
            Hydrodynamics::Stokes => format!(
                "coupling: Stokes drag and torque at each primary's centre, reaction to the liquid{}",
                if c.lubrication {
                    format!(
                        ", lubrication between primaries and with the walls (gaps {}–{} a)",
                        c.lubrication_min_gap, c.lubrication_range
                    )
                } else {
                    String::new()
                }
            ),
        });
    }
}

/// The coupling's keys (model §5b): the film's gaps; a continuity density of the primaries
/// only where they are in the sums and the fluid's density is integrated too.
fn check_coupling(s: &Scene) -> Result<(), SceneError> {
    let c = &s.coupling;
    if s.sph.solid_density == SolidDensity::Continuity {
        if s.hydrodynamics() != Hydrodynamics::BoundaryParticles {
            return Err(SceneError::invalid(
                "sph.solid_density",
                "Continuity",
                "needs coupling.hydrodynamics: Some(BoundaryParticles) (with Stokes the primaries are no part of the SPH sums)",
            ));
        }
        if s.sph.density != DensityMethod::Continuity {
            return Err(SceneError::invalid(
                "sph.solid_density",
                "Continuity",
                "needs sph.density: Continuity (the fluid's density integrated too)",
            ));
        }
    }
    let range = in_range(
        "coupling.lubrication_range",
        c.lubrication_range,
        f64::MIN_POSITIVE,
        2.0,
        "gap over the primary radius beyond which the film exerts no force",
    )?;
    in_range(
        "coupling.lubrication_min_gap",
        c.lubrication_min_gap,
        f64::MIN_POSITIVE,
        0.5,
        "gap over the primary radius below which the film's resistance is held",
    )?;
    if c.lubrication_min_gap >= range {
        return Err(SceneError::invalid(
            "coupling.lubrication_min_gap",
            c.lubrication_min_gap,
            format!("must lie below coupling.lubrication_range ({range})"),
        ));
    }
    Ok(())
}

/// The time settings (stability numbers, end) and the output settings.
fn check_time_and_output(s: &Scene) -> Result<(), SceneError> {
    in_range(
        "dem.contact_step_fraction",
        s.dem.contact_step_fraction,
        1e-4,
        0.5,
        "of the contact time",
    )?;
    for (key, v) in [
        ("time.acoustic_cfl", s.time.acoustic_cfl),
        ("time.viscous_cfl", s.time.viscous_cfl),
        ("time.force_cfl", s.time.force_cfl),
    ] {
        in_range(key, v, 1e-6, 1.0, "a stability number")?;
    }
    match s.time.end {
        End::Time(t) => {
            positive("time.end", t)?;
        }
        End::Steps(n) => {
            if n == 0 {
                return Err(SceneError::invalid(
                    "time.end",
                    "Steps(0)",
                    "must be at least 1 step",
                ));
            }
        }
    }
    positive("output.sample_interval", s.output.sample_interval)?;
    if let Some(v) = s.output.snapshot_interval {
        positive("output.snapshot_interval", v)?;
    }
    if let Some(v) = s.output.checkpoint_interval {
        positive("output.checkpoint_interval", v)?;
    }
    if s.output.profile_bins == 0 || s.output.profile_bins > 10_000 {
        return Err(SceneError::invalid(
            "output.profile_bins",
            s.output.profile_bins,
            "must lie in [1, 10000]",
        ));
    }
    Ok(())
}

/// The whole box (walls included) and the particle counts; a scene without particles is refused.
fn box_and_counts(
    s: &Scene,
    lattice: Option<&Lattice>,
    wall_layers: u32,
    solid_count: usize,
) -> Result<(SimBox, Counts), SceneError> {
    let [w, h_gap, l] = s.domain.size;
    let (ylo, yhi) = match lattice {
        Some(lat) if s.walls.is_some() => {
            let t = wall_layers as f64 * lat.spacing[1];
            (-t, h_gap + t)
        }
        _ => (0.0, h_gap),
    };
    let sim_box = SimBox::new(
        DVec3::new(0.0, ylo, 0.0),
        DVec3::new(w, yhi, l),
        s.domain.periodic,
    );
    let counts = crate::sizes::particle_counts(lattice, wall_layers, solid_count)?;
    crate::sizes::check_dem_grid(s, &sim_box)?;
    if counts.total == 0 {
        return Err(SceneError::invalid(
            "solids.amount",
            0,
            "the scene has no particles: give a fluid or at least one primary",
        ));
    }
    Ok((sim_box, counts))
}
