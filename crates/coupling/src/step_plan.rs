//! The time step of a validated scene (model §6): its bounds, the outer step, the DEM
//! sub-steps, and the fluid–solid repulsion that the step must integrate.
//!
//! The bounds are physics the crates below own, taken from them here, where both are
//! visible: the acoustic, viscous and body-force bounds of the SPH
//! ([`floc_sph::step_bounds`]) and the contact time of the DEM
//! ([`ContactLaw::contact_time`] of the scene's [`ContactLaws`]). The SPH bounds set the outer
//! step; when the contacts need a shorter one, the DEM is sub-cycled inside it, never the SPH
//! step shrunk.

use std::f64::consts::PI;

use floc_core::derived::positive;
use floc_core::scene::{Scene, Substeps, TimeStep};
use floc_core::{DVec3, Derived, SceneError};
use floc_dem_contact::hertz::hertz_impact_overlap;
use floc_dem_contact::jkr::jkr_surface_energy_for_reach;
use floc_dem_contact::{ContactLaw, ContactLaws};
use floc_neighbour::PlaneShear;
use floc_sph::{
    acoustic_step_bound, body_force_step_bound, viscous_step_bound, SolidRepulsion, REPULSION_OMEGA_DT_MAX,
};
use serde::Serialize;

use crate::pair_reach::{pair_cutoff_and_skin, SKIN_PER_SUPPORT};

/// Time-step bounds of model §6, s (`None` where a bound does not apply).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StepBounds {
    /// Acoustic CFL  C_a h/(c0 + |v|max).
    pub acoustic: Option<f64>,
    /// Viscous  C_v h²/ν.
    pub viscous: Option<f64>,
    /// Body force  C_f √(h/|a|).
    pub body_force: Option<f64>,
    /// DEM contact: `contact_step_fraction` × the contact time.
    pub contact: Option<f64>,
    /// The DEM contact time itself (the shortest of a primary pair's and a primary–wall
    /// contact's, [`ContactLaw::contact_time`](floc_dem_contact::ContactLaw::contact_time)), s.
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

/// The fluid–solid repulsion of `sph.solid_repulsion` ([`SolidRepulsion::for_flow`]: range
/// r0 = R, stiffness k = m_f U_max²/R²) and its ω Δt at the outer step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Repulsion {
    /// k, N/m.
    pub stiffness: f64,
    /// r0, m.
    pub range: f64,
    /// ω Δt of the spring between a fluid particle and a primary.
    pub omega_dt: f64,
}

/// How a scene is stepped.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepPlan {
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
    /// Hertz overlap δ/R of a primary striking a wall head-on at the impact speed,
    /// δ = (15 m v²/(16 E* √R))^(2/5) (model §4); `None` without primaries or wall contact.
    pub wall_impact_overlap: Option<f64>,
    /// The plane Couette flow of the channel ([`PlaneShear::channel`]: U y/H along x from
    /// the wall at rest at y = 0), which the pair lists' flow-aware rebuild tests of the SPH
    /// and the DEM allow for; `None` without walls, with the top wall at rest, or across a
    /// periodic y. (Not part of `floc check`'s report.)
    #[serde(skip)]
    pub shear: Option<PlaneShear>,
    /// The contact laws of the scene's primaries ([`ContactLaws::new`], the one place they
    /// are built: the contact time here, the DEM module's forces); `None` without solids.
    /// (Not part of `floc check`'s report.)
    #[serde(skip)]
    pub contact_laws: Option<ContactLaws>,
}

/// [`validate`](crate::validate) but for the named settings' check (which itself validates
/// candidates).
pub(crate) fn plan_without_settings(scene: &Scene) -> Result<(Derived, StepPlan), SceneError> {
    let mut derived = scene.validate()?;
    let plan = StepPlan::new(scene, &mut derived)?;
    Ok((derived, plan))
}

impl StepPlan {
    /// The step of a scene whose `derived` quantities [`Scene::validate`] gave; refused when
    /// a fixed step breaks a bound (unless `time.check_bounds` is off), when a wall contact
    /// cannot stop a primary, or when the repulsion cannot be integrated at the step. Adds
    /// its warnings and modules (DEM sub-cycling, the repulsion) to those of `derived`.
    pub fn new(s: &Scene, derived: &mut Derived) -> Result<Self, SceneError> {
        if let Some(h) = derived.support {
            sph_reach_fits_box(s, h)?;
        }
        let contact_laws = s
            .solids
            .as_ref()
            .map(|so| ContactLaws::new(so, derived.surface_energy, s.walls.is_some()));
        let (contact_time, wall_impact_overlap) = contact_time(s, derived, contact_laws.as_ref())?;
        let mut bounds = StepBounds {
            contact_time,
            contact: contact_time.map(|tc| s.dem.contact_step_fraction * tc),
            ..Default::default()
        };
        if let (Some(f), Some(h), Some(c0)) = (&s.fluid, derived.support, derived.sound_speed) {
            bounds.acoustic = Some(acoustic_step_bound(s.time.acoustic_cfl, h, c0, derived.max_speed));
            bounds.viscous = Some(viscous_step_bound(s.time.viscous_cfl, h, f.density, f.viscosity));
            let g = DVec3::from_array(f.body_force).length();
            if g > 0.0 {
                bounds.body_force = Some(body_force_step_bound(s.time.force_cfl, h, g));
            }
        }
        let (dt, binding, dem_substeps) = choose_step(s, &bounds, &mut derived.warnings)?;
        if dem_substeps > 1 {
            derived
                .modules
                .push(format!("dem sub-cycling: {dem_substeps} sub-steps per SPH step"));
        }
        let repulsion = solid_repulsion(s, derived, dt)?;
        if let Some(r) = &repulsion {
            derived.modules.push(format!(
                "fluid–solid repulsion: k = {:.3e} N/m, r0 = {:.3e} m, ω Δt = {:.3}",
                r.stiffness, r.range, r.omega_dt
            ));
        }
        let shear = match s.walls {
            Some(_) => PlaneShear::channel(
                derived.top_velocity,
                s.domain.size[1],
                derived.sim_box.periodic[1],
            ),
            None => None,
        };
        Ok(StepPlan {
            bounds,
            dt,
            binding,
            dem_substeps,
            repulsion,
            wall_impact_overlap,
            shear,
            contact_laws,
        })
    }
}

/// The contact time the DEM step must resolve (`None` without primaries): the shorter of a
/// pair of primaries' and, with wall contact, a primary's against a wall (by the scene's
/// `laws`), at the impact speed `dem.impact_velocity` (default: the wall speed U, at least
/// 1 cm/s). Refuses a wall
/// contact too soft to stop a primary striking it at that speed before its centre reaches
/// the wall, and warns beyond a fifth of its radius. Also returns that wall impact's overlap
/// δ/R.
fn contact_time(
    s: &Scene,
    derived: &mut Derived,
    laws: Option<&ContactLaws>,
) -> Result<(Option<f64>, Option<f64>), SceneError> {
    let (Some(so), Some(laws)) = (s.solids.as_ref().filter(|_| derived.solid_count > 0), laws) else {
        return Ok((None, None));
    };
    let mut impact = None;
    let d = so.diameter;
    let r = d / 2.0;
    let m = so.density * (PI * d * d * d / 6.0);
    let v = s
        .dem
        .impact_velocity
        .unwrap_or(derived.top_velocity.abs().max(1.0e-2));
    pair_reach_fits_box(s, derived, &laws.pair, r)?;
    // Two equal primaries: the effective radius and mass R/2, m/2.
    let mut tc = laws.pair.contact_time(r / 2.0, m / 2.0, v);
    if let Some(wall) = laws.wall {
        // Against a wall (infinitely large and heavy): the primary's own R and m.
        tc = tc.min(wall.contact_time(r, m, v));
        let e_wall = wall.e_eff;
        let overlap = hertz_impact_overlap(m, r, e_wall, v);
        impact = Some(overlap / r);
        if overlap >= r {
            // The modulus at which δ_max = R.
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
            derived.warnings.push(format!(
                "a primary striking a wall at {v:.3e} m/s overlaps it by {:.2} of its radius \
                 (Hertz impact), beyond the small strains of the Hertz law",
                overlap / r
            ));
        }
    }
    Ok((Some(tc), impact))
}

/// Refuses a kernel support h whose SPH pair list (h plus a skin of
/// [`SKIN_PER_SUPPORT`] h) would reach half a periodic length, where a pair's
/// nearest image is no longer unique. (The scene's own check, h below half the length, does
/// not know the skin.)
fn sph_reach_fits_box(s: &Scene, h: f64) -> Result<(), SceneError> {
    let reach = (1.0 + SKIN_PER_SUPPORT) * h;
    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
        let half = 0.5 * s.domain.size[a];
        if s.domain.periodic[a] && reach > half {
            return Err(SceneError::invalid(
                "sph.support",
                format!("{h:.3e} m"),
                format!(
                    "the SPH pair list reaches h plus a skin of {} h, {reach:.3e} m, beyond half the \
                     periodic length along {axis} ({half:.3e} m), where a pair's nearest image is no \
                     longer unique; the support must be below {:.3e} m, or domain.size longer along {axis}",
                    SKIN_PER_SUPPORT,
                    half / (1.0 + SKIN_PER_SUPPORT)
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses primaries whose pair list ([`pair_cutoff_and_skin`]: contact at 2r, plus JKR's
/// |δ_c|, plus a skin of r/2) would reach half a periodic length, where a pair's nearest
/// image is no longer unique. With JKR adhesion the reach |δ_c| = (3π²γ²R/(16E*²))^{1/3}
/// (R = r/2, E* the pair's effective modulus) grows as γ^{2/3}, so the key is the surface
/// energy and the bound the γ that fits (`jkr_surface_energy_for_reach`), room = half the
/// length − 2r − r/2. (That a primary fits the box at all, d below its length, is the
/// scene's own check, `floc_core::derived`.)
fn pair_reach_fits_box(s: &Scene, derived: &Derived, law: &ContactLaw, r: f64) -> Result<(), SceneError> {
    let (cutoff, skin) = pair_cutoff_and_skin(law, r);
    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
        let half = 0.5 * s.domain.size[a];
        if !s.domain.periodic[a] || cutoff + skin <= half {
            continue;
        }
        let reach = cutoff - 2.0 * r;
        let listed = format!(
            "the DEM pair list reaches {:.3e} m (contact at 2r = {:.3e} m{}, plus a skin of r/2), \
             beyond half the periodic length along {axis} ({half:.3e} m), where a pair's nearest \
             image is no longer unique",
            cutoff + skin,
            2.0 * r,
            if reach > 0.0 {
                format!(", plus the separation |δ_c| = {reach:.3e} m to which a JKR contact holds")
            } else {
                String::new()
            }
        );
        let room = half - 2.5 * r;
        if reach > 0.0 && room > 0.0 {
            let gamma = law.gamma;
            let gamma_max = jkr_surface_energy_for_reach(law.e_eff, r / 2.0, room);
            let (value, max) = match derived.ad {
                Some(ad) => (
                    format!("{gamma:.3e} J/m² (Ad = {ad:.3e})"),
                    format!("{gamma_max:.3e} J/m² (Ad = {:.3e})", ad * gamma_max / gamma),
                ),
                None => (format!("{gamma:.3e} J/m²"), format!("{gamma_max:.3e} J/m²")),
            };
            return Err(SceneError::invalid(
                "solids.surface_energy",
                value,
                format!(
                    "{listed}; the surface energy must be below {max} at this effective modulus \
                     E* = {:.3e} Pa (solids.young_modulus and poisson_ratio; |δ_c| falls as \
                     E*^(-2/3)), or domain.size longer along {axis}",
                    law.e_eff
                ),
            ));
        }
        return Err(SceneError::invalid(
            "solids.diameter",
            format!("{:.3e} m", 2.0 * r),
            format!(
                "{listed}; the diameter must be below {:.3e} m{}",
                0.8 * half,
                if reach > 0.0 {
                    " (without adhesion; JKR's |δ_c| adds to the reach)"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(())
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

/// The repulsion of `sph.solid_repulsion` (see [`Repulsion`]), refused when the outer step
/// `dt` (s) cannot integrate it stably; `None` when it is off or has nothing to act on
/// (warned).
fn solid_repulsion(s: &Scene, derived: &mut Derived, dt: f64) -> Result<Option<Repulsion>, SceneError> {
    if !s.sph.solid_repulsion {
        return Ok(None);
    }
    let (Some(f), Some(lat), Some(so)) = (&s.fluid, derived.lattice, &s.solids) else {
        derived.warnings.push(
            "sph.solid_repulsion is on, but the scene has no fluid or no solids: it has no effect".into(),
        );
        return Ok(None);
    };
    if s.hydrodynamics() == floc_core::scene::Hydrodynamics::Stokes {
        return Err(SceneError::invalid(
            "sph.solid_repulsion",
            "true",
            "acts between fluid particles and primaries that are boundary particles of the SPH sums \
             (coupling.hydrodynamics BoundaryParticles); with Stokes the primaries are no part of \
             the sums",
        ));
    }
    let max_speed = derived.max_speed;
    if derived.solid_count == 0 || max_speed <= 0.0 {
        derived.warnings.push("sph.solid_repulsion is on, but the scene has no primaries or no flow (k ∝ U_max² = 0): it has no effect".into());
        return Ok(None);
    }
    let radius = 0.5 * so.diameter;
    // The pair sums see fluid–solid pairs within the kernel support only.
    if let Some(h) = derived.support {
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
    let law = SolidRepulsion::for_flow(m_fluid, max_speed, radius);
    let (stiffness, range) = (law.stiffness, law.range);
    let omega_dt = law.omega_dt(m_fluid, m_solid, dt);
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
