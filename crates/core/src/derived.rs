//! Validation of a [`Scene`] and the quantities derived from it: Re, Ad, Mach, the lattice,
//! particle counts and the time-step bounds of model §6 with the one that binds.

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

/// Time-step bounds of model §6, s (`None` where a bound does not apply).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StepBounds {
    /// Acoustic CFL  C_a h/(c0 + |v|max).
    pub acoustic: Option<f64>,
    /// Viscous  C_v h²/ν.
    pub viscous: Option<f64>,
    /// Body force  C_f √(h/|a|).
    pub body_force: Option<f64>,
    /// DEM contact: `contact_step_fraction` × the contact time (Hertz at the impact speed, or
    /// π√(m/k) with the stiffness of the adhesive equilibrium contact, whichever is shorter).
    pub contact: Option<f64>,
    /// The DEM contact time itself, s.
    pub contact_time: Option<f64>,
}

impl StepBounds {
    /// The tightest SPH bound and its name.
    pub fn sph(&self) -> Option<(f64, &'static str)> {
        [
            (self.acoustic, "acoustic"),
            (self.viscous, "viscous"),
            (self.body_force, "body-force"),
        ]
        .into_iter()
        .filter_map(|(b, n)| b.map(|b| (b, n)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
    }
}

/// The fluid–solid repulsion of `sph.solid_repulsion` (the force law is `floc_sph`'s
/// `SolidRepulsion`, a linear spring of range r0 = R, the primary's radius). Its stiffness
/// k = m_f U_max² / R² makes the barrier ½ k R² equal to the kinetic energy ½ m_f U_max² of a
/// fluid particle at the largest flow speed: one approaching at up to U_max is turned back
/// before the primary's centre. ω Δt is √(k (1/m_f + 1/m_s)) times the outer step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Repulsion {
    /// k, N/m.
    pub stiffness: f64,
    /// r0, m.
    pub range: f64,
    /// ω Δt of the spring between a fluid particle and a primary.
    pub omega_dt: f64,
}

/// Largest ω Δt of the repulsion: leapfrog is unstable on a linear spring from ω Δt = 2.
pub const REPULSION_OMEGA_DT_MAX: f64 = 1.0;

/// Everything derived from a valid scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Derived {
    /// Hertz overlap δ/R of a primary striking a wall head-on at the impact speed
    /// (δ = (15 m v²/(16 E* √R))^(2/5), model §4); `None` without solids or wall contact.
    pub wall_impact_overlap: Option<f64>,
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
    /// Time-step bounds.
    pub bounds: StepBounds,
    /// Outer time step, s.
    pub dt: f64,
    /// What sets `dt`: a bound's name, or `fixed`.
    pub binding: String,
    /// DEM sub-steps per outer step.
    pub dem_substeps: u32,
    /// The fluid–solid repulsion, when it is on and there are fluid and solids.
    pub repulsion: Option<Repulsion>,
    /// The modules a run of this scene composes.
    pub modules: Vec<String>,
    /// Warnings (Mach above 0.1, a step above a bound that was allowed, ...).
    pub warnings: Vec<String>,
}

fn positive(key: &str, v: f64) -> Result<f64, SceneError> {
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

/// Effective contact parameters of a pair (model §4 notation).
struct Pair {
    radius: f64,
    mass: f64,
    modulus: f64,
}

/// Contact time of a pair: the shorter of the Hertz impact duration
/// t_c = 2.868 (m²/(R E² v))^{1/5} and, with adhesion, π√(m/k) with k = 2 E a0 the normal
/// stiffness at the zero-force contact radius a0.
fn contact_time(p: &Pair, gamma: f64, model: AdhesionModel, v: f64) -> f64 {
    let hertz = 2.868 * (p.mass * p.mass / (p.radius * p.modulus * p.modulus * v)).powf(0.2);
    let a0 = match model {
        AdhesionModel::Hertz => return hertz,
        AdhesionModel::Jkr => (9.0 * PI * gamma * p.radius * p.radius / p.modulus).cbrt(),
        AdhesionModel::Dmt => {
            let delta0 = (3.0 * PI * gamma * p.radius.sqrt() / p.modulus).powf(2.0 / 3.0);
            (p.radius * delta0).sqrt()
        }
    };
    if a0 <= 0.0 {
        return hertz;
    }
    let k = 2.0 * p.modulus * a0;
    hertz.min(PI * (p.mass / k).sqrt())
}

/// Largest overlap (m) of a sphere of mass `m` (kg) and radius `r` (m) striking a plane
/// head-on at speed `v` (m/s) through a Hertz contact of effective modulus `e_star` (Pa):
/// the work of F = (4/3) E* √r δ^{3/2} up to δ equals the kinetic energy ½ m v², so
/// δ_max = (15 m v²/(16 E* √r))^{2/5}.
pub fn hertz_impact_overlap(m: f64, r: f64, e_star: f64, v: f64) -> f64 {
    (15.0 * m * v * v / (16.0 * e_star * r.sqrt())).powf(0.4)
}

impl Scene {
    /// Validates the scene and computes its derived quantities. The error names the key,
    /// the value and the bound.
    pub fn validate(&self) -> Result<Derived, SceneError> {
        crate::settings::check(self)?;
        derive(self)
    }
}

/// See [`Scene::validate`].
pub fn derive(s: &Scene) -> Result<Derived, SceneError> {
    let mut warnings = Vec::new();
    let mut modules = Vec::new();

    // Domain.
    let names = ["x", "y", "z"];
    for a in 0..3 {
        positive(&format!("domain.size[{a}]"), s.domain.size[a])?;
    }
    let [w, h_gap, l] = s.domain.size;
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

    // Fluid and lattice.
    let mut lattice = None;
    let mut support = None;
    if let Some(f) = &s.fluid {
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
                        names[a]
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
                        names[a], s.domain.size[a]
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
                        names[a],
                        0.5 * s.domain.size[a]
                    ),
                ));
            }
        }
        lattice = Some(Lattice { cells, spacing });
        support = Some(hh);
    }

    // Walls.
    let mut wall_layers = 0;
    let mut top_velocity = 0.0;
    let mut re = None;
    if let Some(wl) = &s.walls {
        top_velocity = match wl.top {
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
        if let (Some(f), Some(lat), Some(hh)) = (&s.fluid, &lattice, support) {
            let dy = lat.spacing[1];
            let needed = (hh / dy - 1e-9).ceil().max(1.0) as u32;
            wall_layers = match wl.layers {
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
            modules.push(format!(
                "walls: {wall_layers} rigid layers each, top at U = {top_velocity:.4e} m/s, {top_particles}"
            ));
        } else {
            modules.push("walls: planes y = 0 and y = H (no fluid, so no wall particles)".into());
        }
    }

    // Largest expected fluid speed and sound speed.
    let mut max_speed = top_velocity.abs();
    let mut sound_speed = None;
    let mut mach = None;
    if let (Some(f), Some(hh)) = (&s.fluid, support) {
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
            warnings.push(format!(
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
        modules.push(format!(
            "sph: {:?} kernel h = {hh:.3e} m, {:?} viscosity, {:?} density (diffusion δ = {}), c0 = {c0:.4} m/s",
            s.sph.kernel, s.sph.viscosity, s.sph.density, s.sph.density_diffusion
        ));
        sound_speed = Some(c0);
        mach = Some(ma);
    }

    // Solids.
    let mut ad = None;
    let mut gamma = 0.0;
    let mut solid_count = 0usize;
    let mut solid_fraction = 0.0;
    let mut contact_time_s = None;
    let mut wall_impact_overlap = None;
    if let Some(so) = &s.solids {
        let d = positive("solids.diameter", so.diameter)?;
        let rho_p = positive("solids.density", so.density)?;
        let e = positive("solids.young_modulus", so.young_modulus)?;
        let nu = in_range(
            "solids.poisson_ratio",
            so.poisson_ratio,
            0.0,
            0.499,
            "elastic solids",
        )?;
        non_negative("solids.normal_damping", so.normal_damping)?;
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
                    format!("must be below {room:.3e} m to fit the box along {}", names[a]),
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
        solid_count = match so.amount {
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
                for a in 0..3 {
                    let (x, v) = (p.position[a], p.velocity[a]);
                    let inside = s.domain.periodic[a] || (x >= lo[a] && x <= s.domain.size[a]);
                    if !x.is_finite() || !v.is_finite() || !inside {
                        return Err(SceneError::invalid(
                            &format!("solids.placement[{k}]"),
                            format!("position {:?}, velocity {:?}", p.position, p.velocity),
                            format!(
                                "must be finite, with the centre inside the box along {}",
                                names[a]
                            ),
                        ));
                    }
                    if !s.domain.periodic[a] && (x - d / 2.0 < lo[a] || x + d / 2.0 > s.domain.size[a]) {
                        warnings.push(format!(
                            "explicit primary {k} overlaps the box boundary along {} at the start",
                            names[a]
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
                        warnings.push(format!(
                            "explicit primaries {i} and {j} overlap by {:.3e} m at the start: contact forces will push them apart",
                            d - dij
                        ));
                    }
                }
            }
        }
        solid_fraction = solid_count as f64 * v_particle / v_avail;
        if solid_fraction > RSA_JAMMING_FRACTION {
            return Err(SceneError::invalid(
                "solids.amount",
                format!("{solid_count} primaries (volume fraction {solid_fraction:.3})"),
                format!("volume fraction must be at most {RSA_JAMMING_FRACTION} to place without overlap"),
            ));
        }
        if solid_count > 0 {
            let r = d / 2.0;
            let m = rho_p * v_particle;
            let e_star = 1.0 / (2.0 * (1.0 - nu * nu) / e);
            let v = match s.dem.impact_velocity {
                Some(v) => positive("dem.impact_velocity", v)?,
                None => top_velocity.abs().max(1.0e-2),
            };
            let pair = Pair {
                radius: r / 2.0,
                mass: m / 2.0,
                modulus: e_star,
            };
            let mut tc = contact_time(&pair, gamma, so.adhesion, v);
            if s.walls.is_some() && so.wall_contact.enabled {
                let ew = so.wall_contact.young_modulus.unwrap_or(e);
                let e_wall = 1.0 / ((1.0 - nu * nu) / e + (1.0 - nu * nu) / ew);
                let wall_gamma = if so.wall_contact.adhesion { gamma } else { 0.0 };
                let model = if so.wall_contact.adhesion {
                    so.adhesion
                } else {
                    AdhesionModel::Hertz
                };
                tc = tc.min(contact_time(
                    &Pair {
                        radius: r,
                        mass: m,
                        modulus: e_wall,
                    },
                    wall_gamma,
                    model,
                    v,
                ));
                // The wall contact must stop a primary that strikes it at the impact speed
                // before its centre reaches the wall plane.
                let overlap = hertz_impact_overlap(m, r, e_wall, v);
                wall_impact_overlap = Some(overlap / r);
                if overlap >= r {
                    let e_min = 15.0 * m * v * v / (16.0 * r * r * r);
                    return Err(SceneError::invalid(
                        "solids.wall_contact.young_modulus",
                        format!("{e_wall:.3e} Pa (effective modulus E* of the solid–wall pair)"),
                        format!(
                            "a primary striking a wall at {v:.3e} m/s (dem.impact_velocity, or the wall speed U) \
                             would overlap it by {overlap:.3e} m, beyond its radius {r:.3e} m \
                             (Hertz impact: δ = (15 m v²/(16 E* √R))^(2/5)), so the wall contact cannot \
                             keep it in the channel; E* must be at least {e_min:.3e} Pa \
                             (raise solids.young_modulus or solids.wall_contact.young_modulus)"
                        ),
                    ));
                }
                if overlap > 0.2 * r {
                    warnings.push(format!(
                        "a primary striking a wall at {v:.3e} m/s overlaps it by {:.2} of its radius \
                         (Hertz impact), beyond the small strains of the Hertz law",
                        overlap / r
                    ));
                }
            }
            contact_time_s = Some(tc);
            modules.push(format!(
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
                modules.push(format!(
                    "solid–wall contact: Hertz{}",
                    if so.wall_contact.adhesion {
                        " with adhesion"
                    } else {
                        ""
                    }
                ));
            }
            if s.fluid.is_some() {
                modules.push("coupling: solids as moving SPH boundary particles".into());
            }
        }
    }

    // Time-step bounds.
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
    let mut bounds = StepBounds {
        contact_time: contact_time_s,
        ..Default::default()
    };
    if let (Some(f), Some(hh), Some(c0)) = (&s.fluid, support, sound_speed) {
        bounds.acoustic = Some(s.time.acoustic_cfl * hh / (c0 + max_speed));
        bounds.viscous = Some(s.time.viscous_cfl * hh * hh * f.density / f.viscosity);
        let g = DVec3::from_array(f.body_force).length();
        if g > 0.0 {
            bounds.body_force = Some(s.time.force_cfl * (hh / g).sqrt());
        }
    }
    bounds.contact = contact_time_s.map(|tc| s.dem.contact_step_fraction * tc);

    let (dt, binding, dem_substeps) = choose_step(s, &bounds, &mut warnings)?;
    if dem_substeps > 1 {
        modules.push(format!("dem sub-cycling: {dem_substeps} sub-steps per SPH step"));
    }
    let repulsion = solid_repulsion(
        s,
        lattice.as_ref(),
        support,
        solid_count,
        max_speed,
        dt,
        &mut warnings,
    )?;
    if let Some(r) = &repulsion {
        modules.push(format!(
            "fluid–solid repulsion: k = {:.3e} N/m, r0 = {:.3e} m, ω Δt = {:.3}",
            r.stiffness, r.range, r.omega_dt
        ));
    }

    // End and output.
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

    // Box and counts.
    let (ylo, yhi) = match &lattice {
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
    let (fluid_n, wall_n) = match &lattice {
        Some(lat) => {
            let [nx, ny, nz] = lat.cells.map(|c| c as usize);
            (nx * ny * nz, 2 * wall_layers as usize * nx * nz)
        }
        None => (0, 0),
    };
    let counts = Counts {
        fluid: fluid_n,
        wall: wall_n,
        solid: solid_count,
        total: fluid_n + wall_n + solid_count,
    };
    if counts.total == 0 {
        return Err(SceneError::invalid(
            "solids.amount",
            0,
            "the scene has no particles: give a fluid or at least one primary",
        ));
    }

    Ok(Derived {
        wall_impact_overlap,
        sim_box,
        lattice,
        wall_layers,
        support,
        top_velocity,
        max_speed,
        sound_speed,
        re,
        ad,
        mach,
        surface_energy: gamma,
        solid_count,
        solid_volume_fraction: solid_fraction,
        counts,
        bounds,
        dt,
        binding,
        dem_substeps,
        repulsion,
        modules,
        warnings,
    })
}

/// The repulsion of `sph.solid_repulsion` (see [`Repulsion`]), refused when the outer step
/// cannot integrate it stably; `None` when it is off or has nothing to act on (warned).
fn solid_repulsion(
    s: &Scene,
    lattice: Option<&Lattice>,
    support: Option<f64>,
    solid_count: usize,
    max_speed: f64,
    dt: f64,
    warnings: &mut Vec<String>,
) -> Result<Option<Repulsion>, SceneError> {
    if !s.sph.solid_repulsion {
        return Ok(None);
    }
    let (Some(f), Some(lat), Some(so)) = (&s.fluid, lattice, &s.solids) else {
        warnings.push(
            "sph.solid_repulsion is on, but the scene has no fluid or no solids: it has no effect".into(),
        );
        return Ok(None);
    };
    if solid_count == 0 || max_speed <= 0.0 {
        warnings.push("sph.solid_repulsion is on, but the scene has no primaries or no flow (k ∝ U_max² = 0): it has no effect".into());
        return Ok(None);
    }
    let radius = 0.5 * so.diameter;
    // The pair sums see fluid–solid pairs within the kernel support only.
    if let Some(h) = support {
        if radius >= h {
            return Err(SceneError::invalid(
                "sph.solid_repulsion",
                format!("true (primary radius {radius:e} m)"),
                format!("acts within the primary radius, which must be below the kernel support h = {h:e} m"),
            ));
        }
    }
    let m_fluid = f.density * lat.cell_volume();
    let m_solid = so.density * 4.0 / 3.0 * PI * radius.powi(3);
    let stiffness = m_fluid * max_speed * max_speed / (radius * radius);
    let range = radius;
    let omega_dt = (stiffness * (1.0 / m_fluid + 1.0 / m_solid)).sqrt() * dt;
    if omega_dt > REPULSION_OMEGA_DT_MAX {
        return Err(SceneError::invalid(
            "sph.solid_repulsion",
            format!("true (ω Δt = {omega_dt:.3})"),
            format!(
                "the repulsion (k = m_f U_max²/R² = {stiffness:.3e} N/m over r0 = R = {range:.3e} m) needs ω Δt ≤ {REPULSION_OMEGA_DT_MAX} at the outer step Δt = {dt:.3e} s; raise sph.sound_speed (a shorter step) or set it to false"
            ),
        ));
    }
    Ok(Some(Repulsion {
        stiffness,
        range,
        omega_dt,
    }))
}

/// Picks the outer step and the DEM sub-steps from the bounds (model §6): the SPH bounds set
/// the outer step; when DEM needs a shorter one it is sub-cycled, never the SPH step shrunk.
fn choose_step(
    s: &Scene,
    b: &StepBounds,
    warnings: &mut Vec<String>,
) -> Result<(f64, String, u32), SceneError> {
    let sph = b.sph();
    let check = s.time.check_bounds;
    let (dt, binding) = match (s.time.dt, sph, b.contact) {
        (TimeStep::Automatic, Some((v, name)), _) => (v, name.to_string()),
        (TimeStep::Automatic, None, Some(c)) => (c, "contact".to_string()),
        (TimeStep::Automatic, None, None) => (1.0, "none (no forces)".to_string()),
        (TimeStep::Fixed(dt), sph, contact) => {
            positive("time.dt", dt)?;
            let mut limits: Vec<(f64, &str)> = sph.into_iter().collect();
            if sph.is_none() {
                // A DEM-only scene cannot sub-cycle: the step itself must resolve contacts.
                limits.extend(contact.map(|c| (c, "contact")));
            }
            for (bound, name) in limits {
                if dt > bound {
                    let msg = format!("is above the {name} bound {bound:.4e} s");
                    if check {
                        return Err(SceneError::invalid(
                            "time.dt",
                            format!("Fixed({dt:e})"),
                            format!("{msg}; use Automatic, a smaller step, or time.check_bounds: false at your own risk"),
                        ));
                    }
                    warnings.push(format!("time.dt = {dt:e} s {msg} (check_bounds is off)"));
                }
            }
            (dt, "fixed".to_string())
        }
    };
    let substeps = match (s.time.dem_substeps, b.contact) {
        (_, None) => 1,
        (Substeps::Automatic, Some(c)) => (dt / c).ceil().max(1.0) as u32,
        (Substeps::Fixed(n), Some(c)) => {
            if n == 0 {
                return Err(SceneError::invalid("time.dem_substeps", 0, "must be at least 1"));
            }
            let sub = dt / n as f64;
            if sub > c {
                let need = (dt / c).ceil();
                let msg = format!(
                    "gives a DEM step {sub:.4e} s above the contact bound {c:.4e} s (needs {need} or more)"
                );
                if check {
                    return Err(SceneError::invalid(
                        "time.dem_substeps",
                        format!("Fixed({n})"),
                        msg,
                    ));
                }
                warnings.push(format!("time.dem_substeps = {n} {msg} (check_bounds is off)"));
            }
            n
        }
    };
    if substeps > 100_000 {
        return Err(SceneError::invalid(
            "time.dem_substeps",
            substeps,
            "more than 1e5 DEM sub-steps per SPH step: the solids are far too stiff for this step (lower solids.young_modulus or the step)",
        ));
    }
    Ok((dt, binding, substeps))
}
