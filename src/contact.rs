//! `floc contact`: the quasi-static force–overlap curve of one pair of identical spheres.
//!
//! Loading branch: overlap from −D/4 (apart) up to D; unloading branch: from D back down past
//! zero and, for JKR, through pull-off at δ_c, to −D/4 or 1.5 δ_c, whichever is further apart.
//! The contact state (touch flag) carries from one point to the next, so the JKR hysteresis
//! shows: no force on loading until δ = 0, then the jump to −(8/3)πγR; on unloading the
//! tensile branch down to δ_c = −(3π²γ²R/(16E²))^{1/3} and −3πγR, then zero.

use anyhow::{bail, Result};
use floc_core::scene::{AdhesionModel, Solids, SurfaceEnergy};
use floc_dem_contact::dmt::dmt_zero_force_overlap;
use floc_dem_contact::{ContactLaws, NormalModel};

/// Options of `floc contact`.
pub struct ContactOptions {
    pub model: AdhesionModel,
    pub radius: f64,
    pub young: f64,
    pub poisson: f64,
    pub surface_energy: f64,
    pub max_overlap: Option<f64>,
    pub points: usize,
}

fn check(name: &str, v: f64, ok: bool, bound: &str) -> Result<()> {
    if !v.is_finite() || !ok {
        bail!("--{name} = {v}: {bound}");
    }
    Ok(())
}

/// The CSV text `branch,overlap_m,force_n,contact_radius_m`.
pub fn curve(o: &ContactOptions) -> Result<String> {
    check("radius", o.radius, o.radius > 0.0, "must be > 0 (m)")?;
    check("young", o.young, o.young > 0.0, "must be > 0 (Pa)")?;
    check(
        "poisson",
        o.poisson,
        (0.0..0.5).contains(&o.poisson),
        "must lie in [0, 0.5)",
    )?;
    check(
        "surface-energy",
        o.surface_energy,
        o.surface_energy >= 0.0,
        "must be ≥ 0 (J/m²)",
    )?;
    if o.model != AdhesionModel::Hertz && o.surface_energy == 0.0 {
        bail!("--surface-energy is needed (> 0 J/m²) for --model {:?}", o.model);
    }
    if o.points < 2 || o.points > 10_000_000 {
        bail!("--points = {}: must lie in [2, 1e7]", o.points);
    }
    // The pair law of primaries of this material, as a scene's would be (undamped and
    // frictionless: the curve is quasi-static and normal).
    let solids = Solids {
        diameter: 2.0 * o.radius,
        young_modulus: o.young,
        poisson_ratio: o.poisson,
        adhesion: o.model,
        surface_energy: SurfaceEnergy::Gamma(o.surface_energy),
        normal_damping: 0.0,
        friction: 0.0,
        rolling_friction: 0.0,
        ..Solids::default()
    };
    let law = ContactLaws::new(&solids, o.surface_energy, false).pair;
    let r_eff = o.radius / 2.0;
    let reach = law.reach(r_eff);
    // Default maximum overlap: 20 × the adhesive range (JKR: |δ_c|; DMT: the zero-force
    // overlap δ0); 1 % of the radius without adhesion.
    let scale = match law.model {
        NormalModel::Jkr => reach,
        NormalModel::Dmt => dmt_zero_force_overlap(law.e_eff, r_eff, o.surface_energy),
        NormalModel::Hertz => 0.0,
    };
    let dmax = o.max_overlap.unwrap_or(if scale > 0.0 {
        20.0 * scale
    } else {
        0.01 * o.radius
    });
    check(
        "max-overlap",
        dmax,
        dmax > 0.0 && dmax < o.radius,
        "must lie in (0, R) (m)",
    )?;
    let lo_load = -0.25 * dmax;
    let lo_unload = lo_load.min(-1.5 * reach);
    let n = o.points;
    let mut out = String::from("branch,overlap_m,force_n,contact_radius_m\n");
    let mut touching = false;
    let mut emit = |branch: &str, delta: f64, out: &mut String| {
        let c = law.normal_contact(r_eff, delta, touching);
        touching = c.is_some();
        let (f, a) = c.map_or((0.0, 0.0), |c| (c.force, c.contact_radius));
        // 17 significant digits: the CSV round-trips every f64 exactly.
        out.push_str(&format!("{branch},{delta:.16e},{f:.16e},{a:.16e}\n"));
    };
    for k in 0..n {
        let delta = lo_load + (dmax - lo_load) * k as f64 / (n - 1) as f64;
        emit("load", delta, &mut out);
    }
    for k in 0..n {
        let delta = dmax + (lo_unload - dmax) * k as f64 / (n - 1) as f64;
        emit("unload", delta, &mut out);
    }
    Ok(out)
}
