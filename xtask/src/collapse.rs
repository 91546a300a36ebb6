//! `cargo xtask collapse [--model jkr] [--alpha 4.2] [--out docs/maps/collapse] SOURCE...`: n*
//! of every cell of a map against the ratio S of a doublet's hydrodynamic tension to its
//! pull-off, one series per source (a folder of sweep cases or of their records, e.g.
//! docs/maps/cases, docs/maps/boundary-particles/cases, runs/paper-floc-jkr/cases), each
//! `LABEL=DIR` or `LABEL=DIR@floc`, `LABEL=DIR@reference` (only the cases run at those
//! settings: docs/maps/cases holds both).
//!
//! In Stokes flow a touching doublet in simple shear peaks at the tension 6.12πμa²γ̇ (Batchelor &
//! Green 1972; Arp & Mason 1977), and a JKR contact lets go at 3πγR (R = a/2, DMT: 4πγR), so
//!
//! ```text
//! S = 6.12 πμa²γ̇ / (3πγ a/2) = 4.08 μ a γ̇ / γ = 4.08 (a d ρp/(ρ H²)) Re/Ad = 1.836e-3 Re/Ad
//! ```
//!
//! in the reference cell (γ̇ = Re μ/(ρH²), γ = Ad μ²/(d ρp)). Where the liquid's force on a
//! primary is Stokes's, the regime of a cell can depend on Re and Ad only through Re/Ad: the
//! cells of one diagonal of the grid share S. The table gives, per diagonal, each source's n*
//! along it and their largest ratio.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use floc_analysis::record::{RunSummary, SummaryError, SUMMARY_FILE};

use crate::picture::{loglog_svg, write_png, Series};

/// The doublet's hydrodynamic tension over its pull-off in the reference cell at `re`, `ad`
/// (see the module documentation); `dmt`: the DMT pull-off 4πγR. The shear rate U/H and the
/// surface energy are the scene's own (`Scene::validate`), the pull-off the contact law's.
pub fn force_ratio(re: f64, ad: f64, dmt: bool) -> f64 {
    let scene = floc_core::Scene::embedded_default();
    let (h, mu) = (
        scene.domain.size[1],
        scene.fluid.as_ref().expect("a liquid").viscosity,
    );
    let a = scene.solids.as_ref().expect("primaries").diameter / 2.0;
    let derived = scene
        .with_override(&format!("walls.top=Reynolds({re:e})"))
        .and_then(|s| s.with_override(&format!("solids.surface_energy=AdhesionNumber({ad:e})")))
        .and_then(|s| s.validate())
        .unwrap_or_else(|e| panic!("the reference cell at Re {re}, Ad {ad}: {e}"));
    let (gdot, gamma) = (derived.top_velocity / h, derived.surface_energy);
    let pull_off = if dmt {
        floc_dem_contact::dmt::dmt_pull_off_force(gamma, a / 2.0)
    } else {
        floc_dem_contact::jkr::jkr_pull_off_force(gamma, a / 2.0)
    };
    6.12 * std::f64::consts::PI * mu * a * a * gdot / pull_off
}

/// One cell of a source: Re, Ad, n*, whether it reached its steady state.
#[derive(Clone, Debug)]
struct Cell {
    re: f64,
    ad: f64,
    n_star: f64,
    steady: bool,
}

/// The cells of `dir` (case folders with a summary.json) of the map `model`, `alpha`, run at
/// `settings` if given.
fn cells(dir: &Path, settings: Option<&str>, model: &str, alpha: f64) -> Result<Vec<Cell>> {
    let mut out = Vec::new();
    for entry in
        std::fs::read_dir(dir).with_context(|| format!("{}: cannot read the folder", dir.display()))?
    {
        let case_dir = entry?.path();
        let name = case_dir.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let Some(case) = crate::maps_page::parse_case_name(name) else {
            continue;
        };
        if case.model != model || case.alpha.parse::<f64>().ok() != Some(alpha) {
            continue;
        }
        let s = match RunSummary::read(&case_dir) {
            None => continue,
            Some(Ok(s)) => s,
            // A summary without the data fields (of a run that never started) is no cell.
            Some(Err(SummaryError::Unreadable(e))) if e.is_data() => continue,
            Some(Err(e)) => bail!("{}: {e}", case_dir.join(SUMMARY_FILE).display()),
        };
        if !s.is_ok() || settings.is_some_and(|want| s.settings.as_deref() != Some(want)) {
            continue;
        }
        let (Some(re), Some(ad), Some(n_star)) = (s.re, s.ad, s.n_star) else {
            continue;
        };
        out.push(Cell {
            re,
            ad,
            n_star,
            steady: s.steady.unwrap_or(false),
        });
    }
    out.sort_by(|a, b| (a.re, a.ad).partial_cmp(&(b.re, b.ad)).unwrap());
    Ok(out)
}

/// `v` to three significant digits, without trailing zeros (6.0000000000000015e-5 → 6e-5).
fn short(v: f64) -> String {
    let s = format!("{v:.2e}");
    let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
    match exp.parse::<i32>().unwrap_or(0) {
        0 => mantissa.to_string(),
        e @ -2..=2 => format!("{}", mantissa.parse::<f64>().unwrap_or(v) * 10f64.powi(e)),
        e => format!("{mantissa}e{e}"),
    }
}

/// `out` with `.ext` appended: the names hold dots of their own (`collapse-jkr-a4.2`), which
/// `Path::with_extension` would replace.
fn with_ext(out: &Path, ext: &str) -> PathBuf {
    let mut name = out.as_os_str().to_owned();
    name.push(".");
    name.push(ext);
    PathBuf::from(name)
}

/// The colours of the series, in order.
const COLOURS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];

/// A source as given: `LABEL=DIR` or `LABEL=DIR@SETTINGS`.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    pub label: String,
    pub dir: PathBuf,
    pub settings: Option<String>,
}

impl std::str::FromStr for Source {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        let Some((label, rest)) = s.split_once('=') else {
            bail!("{s}: a source is LABEL=DIR or LABEL=DIR@SETTINGS");
        };
        let (dir, settings) = match rest.rsplit_once('@') {
            Some((dir, set)) if set == "floc" || set == "reference" => (dir, Some(set.to_string())),
            // Any other '@' is the folder's own.
            _ => (rest, None),
        };
        Ok(Source {
            label: label.to_string(),
            dir: PathBuf::from(dir),
            settings,
        })
    }
}

/// `cargo xtask collapse`: the plot (OUT.svg, OUT.png) and the table (OUT.md, also printed).
pub fn run(sources: &[Source], model: &str, alpha: f64, out: &Path) -> Result<()> {
    if sources.is_empty() {
        bail!("collapse: no source given (LABEL=DIR)");
    }
    let dmt = model == "dmt";
    let mut series = Vec::new();
    let mut by_source = Vec::new();
    for (k, src) in sources.iter().enumerate() {
        let (label, dir) = (&src.label, &src.dir);
        let cs = cells(dir, src.settings.as_deref(), model, alpha)?;
        if cs.is_empty() {
            bail!(
                "{}: no finished case of the {model} map at α = {alpha} %{}",
                dir.display(),
                src.settings
                    .as_ref()
                    .map_or(String::new(), |s| format!(" at {s} settings"))
            );
        }
        series.push(Series {
            name: format!("{label} ({} cells)", cs.len()),
            colour: COLOURS[k % COLOURS.len()],
            points: cs
                .iter()
                .map(|c| (force_ratio(c.re, c.ad, dmt), c.n_star))
                .collect(),
            joined: false,
        });
        by_source.push((label.clone(), cs));
    }
    let svg = loglog_svg(
        &format!(
            "{} map, α = {alpha} %: n* against the doublet's force ratio S",
            model.to_uppercase()
        ),
        "S = 6.12πμa²γ̇ / pull-off (S ∝ Re/Ad)",
        "n* = ⟨n⟩/N",
        &series,
        Some((floc_analysis::REGIME_HIGH_ABOVE, "high above")),
    );
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(with_ext(out, "svg"), &svg)?;
    write_png(&svg, &with_ext(out, "png"))?;
    // The table: one row per Re/Ad, the cells of each source along it.
    let mut diagonals: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
    for (_, cs) in &by_source {
        for c in cs {
            let key = ((c.re / c.ad).log10() * 1000.0).round() as i64;
            let e = diagonals.entry(key).or_default();
            if !e.iter().any(|&(re, ad)| re == c.re && ad == c.ad) {
                e.push((c.re, c.ad));
            }
        }
    }
    let mut md = format!(
        "| Re/Ad | S | cells (Re, Ad) | {} |\n|---|---|---|{}\n",
        by_source
            .iter()
            .map(|(l, _)| format!("n* {l} (largest/smallest)"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(by_source.len())
    );
    for cells_on in diagonals.values().rev() {
        let (re0, ad0) = cells_on[0];
        let mut row = format!(
            "| {:.3e} | {:.3} | {} |",
            re0 / ad0,
            force_ratio(re0, ad0, dmt),
            cells_on
                .iter()
                .map(|&(re, ad)| format!("({}, {})", short(re), short(ad)))
                .collect::<Vec<_>>()
                .join(" ")
        );
        for (_, cs) in &by_source {
            let on: Vec<&Cell> = cells_on
                .iter()
                .filter_map(|&(re, ad)| cs.iter().find(|c| c.re == re && c.ad == ad))
                .collect();
            let values: Vec<String> = on
                .iter()
                .map(|c| format!("{:.4}{}", c.n_star, if c.steady { "" } else { "†" }))
                .collect();
            let (lo, hi) = on.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), c| {
                (lo.min(c.n_star), hi.max(c.n_star))
            });
            let ratio = if on.len() > 1 {
                format!(" ({:.2})", hi / lo)
            } else {
                String::new()
            };
            let _ = write!(row, " {}{ratio} |", values.join(", "));
        }
        md.push_str(&row);
        md.push('\n');
    }
    std::fs::write(with_ext(out, "md"), &md)?;
    print!("{md}");
    eprintln!("collapse: {}", with_ext(out, "png").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_force_ratio_depends_on_re_over_ad_alone() {
        // 4.08 μ a γ̇/γ with γ̇ = Re μ/(ρH²), γ = Ad μ²/(dρp): 1.836e-3 Re/Ad in the reference
        // cell (a = 3 µm, d = 6 µm, ρ = ρp = 1000 kg/m³, H = 200 µm).
        for (re, ad) in [(1.5, 6e-5), (15.0, 6e-4), (150.0, 6e-3)] {
            let s = force_ratio(re, ad, false);
            assert!(
                (s / (1.836e-3 * re / ad) - 1.0).abs() < 1e-3,
                "Re {re}, Ad {ad}: S = {s}"
            );
        }
        // DMT's pull-off is 4/3 of JKR's.
        assert!((force_ratio(15.0, 6e-4, true) / force_ratio(15.0, 6e-4, false) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn the_outputs_keep_the_dots_of_their_name() {
        let out = Path::new("docs/maps/collapse-jkr-a4.2");
        assert_eq!(
            with_ext(out, "png"),
            PathBuf::from("docs/maps/collapse-jkr-a4.2.png")
        );
    }

    #[test]
    fn a_source_reads_its_label_folder_and_settings() {
        let s: Source = "Stokes=docs/maps/cases@floc".parse().unwrap();
        assert_eq!(
            s,
            Source {
                label: "Stokes".into(),
                dir: "docs/maps/cases".into(),
                settings: Some("floc".into())
            }
        );
        let s: Source = "a, b=runs/x@y/cases".parse().unwrap();
        assert_eq!((s.label.as_str(), s.settings), ("a, b", None));
        assert_eq!(s.dir, PathBuf::from("runs/x@y/cases"));
        assert!("docs/maps/cases".parse::<Source>().is_err());
    }
}
