//! `floc analyse DUMP`: aggregates of a LAMMPS dump.

use std::path::Path;

use anyhow::{bail, Context, Result};
use floc_analysis::{contacts_by_distance, find_aggregates, summarize, Aggregate, Summary};
use serde_json::json;

use crate::dump::{read_dump, solid_atoms};

pub fn run(path: &Path, frame: Option<usize>, tolerance: f64, types: &[u32], json_out: bool) -> Result<()> {
    if !(tolerance.is_finite() && (0.0..1.0).contains(&tolerance)) {
        bail!("--tolerance = {tolerance}: must lie in [0, 1)");
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read dump {}", path.display()))?;
    let frames = read_dump(&text).with_context(|| format!("in {}", path.display()))?;
    let k = frame.unwrap_or(frames.len() - 1);
    let Some(f) = frames.get(k) else {
        bail!(
            "--frame = {k}: the dump has {} frames (0 to {})",
            frames.len(),
            frames.len() - 1
        );
    };
    let atoms = solid_atoms(f, types)?;
    if atoms.is_empty() {
        bail!(
            "frame {k} has no primaries (atoms with radius > 0{})",
            if types.is_empty() {
                ""
            } else {
                " of the given types"
            }
        );
    }
    let all_x = f.positions()?;
    let all_r = f.radii()?;
    let all_m = f.values("mass");
    let x: Vec<_> = atoms.iter().map(|&i| all_x[i]).collect();
    let r: Vec<f64> = atoms.iter().map(|&i| all_r[i]).collect();
    // Without a mass column, equal densities: mass ∝ r³.
    let m: Vec<f64> = match &all_m {
        Some(m) => atoms.iter().map(|&i| m[i]).collect(),
        None => r.iter().map(|r| r * r * r).collect(),
    };
    let ids: Vec<f64> = match f.values("id") {
        Some(id) => atoms.iter().map(|&i| id[i]).collect(),
        None => atoms.iter().map(|&i| (i + 1) as f64).collect(),
    };
    let contacts = contacts_by_distance(&f.sim_box, &x, &r, tolerance);
    let aggs = find_aggregates(&f.sim_box, &x, &r, &m, &contacts);
    let diameter = 2.0 * r.iter().sum::<f64>() / r.len() as f64;
    let summary = summarize(&aggs, diameter);
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(&report_json(f.timestep, &summary, &aggs, &ids, diameter))?
        );
    } else {
        print!(
            "{}",
            report_text(f.timestep, &summary, &aggs, diameter, contacts.len())
        );
    }
    Ok(())
}

fn report_json(timestep: u64, s: &Summary, aggs: &[Aggregate], ids: &[f64], d: f64) -> serde_json::Value {
    let list: Vec<_> = aggs
        .iter()
        .map(|a| {
            json!({
                "size": a.size(),
                "mass": a.mass,
                "centre": a.centre.to_array(),
                "radius_of_gyration_m": a.radius_of_gyration,
                "rg_star": 2.0 * a.radius_of_gyration / d,
                "eigenvalues_m2": a.invariants.eigenvalues,
                "asphericity_m2": a.invariants.asphericity,
                "acylindricity_m2": a.invariants.acylindricity,
                "anisotropy": a.invariants.anisotropy,
                "shape": a.shape.name(),
                "wraps": a.wraps,
                "ids": a.members.iter().map(|&i| ids[i] as u64).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "timestep": timestep,
        "primaries": s.primaries,
        "n_mean": s.n_mean,
        "n_star": s.n_star,
        "rg_star": s.rg_star,
        "aggregates": s.aggregates,
        "largest": s.largest,
        "regime": s.regime.name(),
        "shape": s.shape.name(),
        "wrapping": s.wrapping,
        "fractal_dimension": s.fractal_dimension,
        "diameter_m": d,
        "aggregate_list": list,
    })
}

fn report_text(timestep: u64, s: &Summary, aggs: &[Aggregate], d: f64, contacts: usize) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "timestep {timestep}: {} primaries, {contacts} contacts, d = {d:.4e} m",
        s.primaries
    );
    let _ = writeln!(
        out,
        "{:>5} {:>6} {:>11} {:>8} {:>8} {:<17} wraps",
        "agg", "size", "R_g (m)", "R_g*", "kappa2", "shape"
    );
    let mut order: Vec<usize> = (0..aggs.len()).collect();
    order.sort_by(|&a, &b| aggs[b].size().cmp(&aggs[a].size()).then(a.cmp(&b)));
    for (k, &i) in order.iter().enumerate() {
        let a = &aggs[i];
        let _ = writeln!(
            out,
            "{:>5} {:>6} {:>11.4e} {:>8.4} {:>8.4} {:<17} {}",
            k,
            a.size(),
            a.radius_of_gyration,
            2.0 * a.radius_of_gyration / d,
            a.invariants.anisotropy,
            a.shape.name(),
            if a.wraps { "yes" } else { "no" }
        );
    }
    let _ = writeln!(out, "n_mean = {:.4}", s.n_mean);
    let _ = writeln!(out, "n_star = {:.4e}", s.n_star);
    let _ = writeln!(out, "rg_star = {:.4}", s.rg_star);
    let _ = writeln!(out, "aggregates = {}, largest = {}", s.aggregates, s.largest);
    let _ = writeln!(out, "regime = {}, shape = {}", s.regime.name(), s.shape.name());
    if let Some(df) = s.fractal_dimension {
        let _ = writeln!(out, "fractal dimension = {df:.3}");
    }
    out
}
