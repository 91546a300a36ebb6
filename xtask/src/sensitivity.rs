//! `cargo xtask sensitivity-report DIR --out docs/sensitivity.md`: the table and picture of the
//! sensitivity study that `scripts/sensitivity.sh` runs into `DIR/<cell>/<variant>/`.
//!
//! For each cell, every variant's n* and R_g* (the run's steady window, or its last quarter)
//! with the batch-means standard error of that window, and its shift from the mean over the
//! cell's seeds (base, seed-2, seed-3) in units of their standard deviation, the seed noise.
//! A shift beyond 2 seed standard deviations is marked as moving n* beyond seed noise.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use floc_analysis::record::RunSummary;
use floc_analysis::stats::{mean, sample_sd};

use crate::sweep::{batch_means_se, shear_rate};

/// One run of the study.
struct Run {
    variant: String,
    n_star: f64,
    n_se: Option<f64>,
    rg_star: f64,
    steady: bool,
    strains: f64,
    wall_s: f64,
    substeps: u32,
}

/// Variants in the order of the script (unknown names after, alphabetically).
const ORDER: [&str; 17] = [
    "base",
    "seed-2",
    "seed-3",
    "E-1e3",
    "E-1e4",
    "damping-1e10",
    "damping-1e12",
    "friction-0.1",
    "friction-1.0",
    "top-wall-frozen",
    "wall-velocity-prescribed",
    "c0-1m-s",
    "c0-5U",
    "spacing-1.25e-5",
    "reference",
    "dem-step-0.05",
    "acoustic-cfl-0.25",
];

/// A cell's finished runs, and its failed ones (variant, status).
type CellRuns = (Vec<Run>, Vec<(String, String)>);

fn read_cell(dir: &Path) -> Result<CellRuns> {
    let mut runs = Vec::new();
    let mut failed = Vec::new();
    let mut names: Vec<String> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let rank = |n: &str| ORDER.iter().position(|o| *o == n).unwrap_or(ORDER.len());
    names.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.cmp(b)));
    for name in names {
        let d = dir.join(&name);
        let s = match RunSummary::read(&d) {
            None => continue, // not run yet, or running
            Some(Ok(s)) => s,
            Some(Err(e)) => {
                failed.push((name, e.to_string()));
                continue;
            }
        };
        match (s.status.as_str(), s.n_star, s.rg_star) {
            ("ok", Some(n), Some(rg)) => {
                let w = s.window();
                runs.push(Run {
                    variant: name,
                    n_star: n,
                    n_se: w.and_then(|w| batch_means_se(&d, &["n_star"], w)[0]),
                    rg_star: rg,
                    steady: s.steady.unwrap_or(false),
                    strains: s.sim_time_s.unwrap_or(0.0) * s.re.map_or(0.0, shear_rate),
                    wall_s: s.wall_time_s.unwrap_or(0.0),
                    substeps: s.dem_substeps.unwrap_or(0),
                });
            }
            (status, ..) => failed.push((name, status.to_string())),
        }
    }
    Ok((runs, failed))
}

fn plot(cells: &[(String, Vec<Run>, f64, f64)]) -> String {
    let rows: usize = ORDER.len();
    let (panel_w, l, t, row_h) = (300.0, 170.0, 40.0, 18.0);
    let w = l + panel_w * cells.len() as f64 + 30.0;
    let h = t + row_h * rows as f64 + 50.0;
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n");
    let _ = writeln!(s, "<text x=\"{}\" y=\"20\" font-size=\"14\" text-anchor=\"middle\">n* of each variant (± 2 SE); grey band: the seeds' mean ± 2 sd</text>", w / 2.0);
    for (k, name) in ORDER.iter().enumerate() {
        let y = t + row_h * (k as f64 + 0.5);
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{name}</text>",
            l - 8.0,
            y + 4.0
        );
    }
    for (c, (cell, runs, base, sd)) in cells.iter().enumerate() {
        let x0 = l + panel_w * c as f64 + 25.0;
        let pw = panel_w - 50.0;
        let hi = runs
            .iter()
            .map(|r| r.n_star + 2.0 * r.n_se.unwrap_or(0.0))
            .fold(base + 2.0 * sd, f64::max)
            * 1.1;
        let px = |v: f64| x0 + v / hi * pw;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"12\">{cell}</text>",
            x0 + pw / 2.0,
            t - 6.0
        );
        let _ = writeln!(
            s,
            "<rect x=\"{}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"#ddd\"/>",
            px((base - 2.0 * sd).max(0.0)),
            px(base + 2.0 * sd) - px((base - 2.0 * sd).max(0.0)),
            row_h * rows as f64
        );
        let _ = writeln!(
            s,
            "<rect x=\"{x0}\" y=\"{t}\" width=\"{pw}\" height=\"{}\" fill=\"none\" stroke=\"#333\"/>",
            row_h * rows as f64
        );
        for q in 0..=4 {
            let v = hi * q as f64 / 4.0;
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{v:.3}</text>",
                px(v),
                t + row_h * rows as f64 + 14.0
            );
        }
        for r in runs {
            let Some(k) = ORDER.iter().position(|o| *o == r.variant) else {
                continue;
            };
            let y = t + row_h * (k as f64 + 0.5);
            let e = 2.0 * r.n_se.unwrap_or(0.0);
            let _ = writeln!(
                s,
                "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"#1f77b4\" stroke-width=\"1.5\"/>",
                px((r.n_star - e).max(0.0)),
                px(r.n_star + e)
            );
            let fill = if r.steady { "#1f77b4" } else { "white" };
            let _ = writeln!(s, "<circle cx=\"{}\" cy=\"{y}\" r=\"4\" fill=\"{fill}\" stroke=\"#1f77b4\" stroke-width=\"1.5\"/>", px(r.n_star));
        }
    }
    let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">n* (filled: steady; open: the run's last quarter at its strain cap)</text>", w / 2.0, h - 10.0);
    s.push_str("</svg>\n");
    s
}

/// Writes `out` from the study folder `dir`: the prose between the page's generated markers is
/// kept, the generated part replaced.
pub fn report(dir: &Path, out: &Path) -> Result<()> {
    let mut cells: Vec<(String, Vec<Run>, f64, f64)> = Vec::new();
    let mut md = String::new();
    let mut cell_names: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    // The script's order (the cheap cell first), others after by name.
    const CELLS: [&str; 3] = ["re15-ad6e-4", "re15-ad6e-3", "re1.5-ad6e-3"];
    let rank = |n: &str| CELLS.iter().position(|c| *c == n).unwrap_or(CELLS.len());
    cell_names.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.cmp(b)));
    for cell in cell_names {
        let (runs, failed) = read_cell(&dir.join(&cell))?;
        let seeds: Vec<f64> = runs
            .iter()
            .filter(|r| matches!(r.variant.as_str(), "base" | "seed-2" | "seed-3"))
            .map(|r| r.n_star)
            .collect();
        if !runs.iter().any(|r| r.variant == "base") {
            continue;
        }
        // The reference value: the mean over the seeds run (the base and its two reseeds).
        let base = mean(&seeds);
        let sd = sample_sd(&seeds).unwrap_or(f64::NAN);
        let _ = writeln!(
            md,
            "### {cell}\n\nSeeds: n* = {base:.4} (mean), sd over {} seeds = {}; shifts below are from that mean.\n",
            seeds.len(),
            if sd.is_finite() {
                format!("{sd:.2e}")
            } else {
                "– (fewer than two seeds run)".into()
            }
        );
        md.push_str("| variant | n* ± SE | shift from the seeds' mean | in seed sd | beyond seed noise? | R_g* | steady | strains | DEM sub-steps | wall time (s) |\n|---|---|---|---|---|---|---|---|---|---|\n");
        for r in &runs {
            let shift = r.n_star - base;
            let in_sd = shift / sd;
            let _ = writeln!(
                md,
                "| {} | {:.4} ± {} | {:+.4} ({:+.0} %) | {} | {} | {:.3} | {} | {:.0} | {} | {:.0} |",
                r.variant,
                r.n_star,
                r.n_se.map_or("–".into(), |v| format!("{v:.4}")),
                shift,
                100.0 * shift / base,
                if in_sd.is_finite() {
                    format!("{in_sd:+.1}")
                } else {
                    "–".into()
                },
                if matches!(r.variant.as_str(), "base" | "seed-2" | "seed-3") || !in_sd.is_finite() {
                    "–"
                } else if in_sd.abs() > 2.0 {
                    "**yes**"
                } else {
                    "no"
                },
                r.rg_star,
                if r.steady { "yes" } else { "no" },
                r.strains,
                r.substeps,
                r.wall_s
            );
        }
        for (v, status) in &failed {
            let _ = writeln!(md, "| {v} | {status} | | | | | | | | |");
        }
        md.push('\n');
        cells.push((cell, runs, base, if sd.is_finite() { sd } else { 0.0 }));
    }
    let pics = out.with_extension("");
    std::fs::create_dir_all(&pics)?;
    let svg = plot(&cells);
    std::fs::write(pics.join("n-star.svg"), &svg)?;
    crate::picture::write_png(&svg, &pics.join("n-star.png"))?;
    let stem = pics.file_name().unwrap_or_default().to_string_lossy();
    let start = "<!-- sensitivity tables: generated, do not edit -->";
    let end = "<!-- end of sensitivity tables -->";
    let generated =
        format!("{start}\n![n* of every variant]({stem}/n-star.png) ([SVG]({stem}/n-star.svg))\n\n{md}{end}");
    let old = std::fs::read_to_string(out).unwrap_or_else(|_| "# Sensitivity\n".into());
    let page = crate::page::splice(&old, start, end, &generated);
    std::fs::write(out, page)?;
    eprintln!("sensitivity-report: {} cells → {}", cells.len(), out.display());
    Ok(())
}
