//! The sweep's tables: each cell's estimate and regime, the n*, R_g* and regime tables of
//! every settings × model × α, the cases table, and index.md.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use floc_analysis::stats::{mean, sample_sd};
use floc_analysis::{
    regime, MIN_STEADY_STRAINS, MIN_STEADY_WINDOW_STRAINS, REGIME_HIGH_ABOVE, REGIME_LOW_BELOW,
};

use super::grid::{primaries_at, scene_text, settings_prefix, Case, Grid};
use super::map::{map_svg, MapCell};
use super::state::{case_state_in, read_summary, CaseState, Outcome};

/// A cell's estimate of one quantity over its seeds.
#[derive(Clone, Copy, Debug)]
struct Estimate {
    mean: f64,
    /// Standard error: over seeds (sample sd/√k) with two or more, else the one run's batch
    /// means; `None` when neither is known.
    se: Option<f64>,
    seeds: usize,
}

impl Estimate {
    fn of(values: &[f64], within: &[Option<f64>]) -> Option<Estimate> {
        let k = values.len();
        if k == 0 {
            return None;
        }
        let mean = mean(values);
        let se = if k >= 2 {
            sample_sd(values).map(|sd| sd / (k as f64).sqrt())
        } else {
            within.first().copied().flatten()
        };
        Some(Estimate { mean, se, seeds: k })
    }

    /// Whether mean ± 2 SE reaches across a regime threshold of n*.
    fn regime_uncertain(&self) -> bool {
        let Some(se) = self.se else { return false };
        let (lo, hi) = (self.mean - 2.0 * se, self.mean + 2.0 * se);
        [REGIME_LOW_BELOW, REGIME_HIGH_ABOVE]
            .iter()
            .any(|&t| lo < t && hi >= t)
    }

    fn cell(&self) -> String {
        match self.se {
            Some(se) => format!("{:.3e} ± {se:.1e}", self.mean),
            None => format!("{:.3e}", self.mean),
        }
    }
}

/// The most frequent entry (the first of equals).
fn most_common(v: &[String]) -> Option<String> {
    let mut best: Option<(&String, usize)> = None;
    for x in v {
        let c = v.iter().filter(|y| *y == x).count();
        if best.is_none_or(|(_, bc)| c > bc) {
            best = Some((x, c));
        }
    }
    best.map(|(x, _)| x.clone())
}

/// Table and file tag of one settings × model × α map.
fn tag(settings: &str, model: &str, alpha: f64) -> String {
    format!("{}{model}-a{alpha}", settings_prefix(settings))
}

/// Shear strains a steady state needs: 50 before its window and a window of 200 (floc run's
/// `--until-steady`, docs/steady.md).
const STEADY_STRAINS: f64 = MIN_STEADY_STRAINS + MIN_STEADY_WINDOW_STRAINS;

/// A paragraph for index.md when the grid's cases are too short for a steady state (the
/// quick sweep: 0.2 s is 7.5 strains at Re 1.5): what such a map can and cannot show, and
/// where the steady maps are. Empty for a grid long enough.
pub(crate) fn what_it_can_show(grid: &Grid) -> String {
    let strains: Vec<(f64, f64)> = grid
        .re
        .iter()
        .map(|&re| (re, grid.case_time(re) * super::grid::shear_rate(re)))
        .collect();
    let (lo, hi) = strains
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, n)| {
            (lo.min(n), hi.max(n))
        });
    if lo >= STEADY_STRAINS {
        return String::new();
    }
    let fmt = |n: f64| {
        if n >= 10.0 {
            format!("{n:.0}")
        } else {
            format!("{n:.1}")
        }
    };
    let per_re: Vec<String> = strains
        .iter()
        .map(|(re, n)| format!("{} at Re {re}", fmt(*n)))
        .collect();
    let length = match grid.strains {
        Some(n) => format!("{n} shear strains each"),
        None => format!("{} s each", grid.time),
    };
    let range = if (hi - lo).abs() < 1e-9 {
        fmt(lo)
    } else {
        format!("{}–{}", fmt(lo), fmt(hi))
    };
    format!(
        "**What this map can show.** Its cases ran {length} ({range} shear strains: {}), \
         fewer than the {STEADY_STRAINS} a steady state needs ({MIN_STEADY_STRAINS} before its window, a window of \
         {MIN_STEADY_WINDOW_STRAINS}: docs/steady.md). It is a map of the first agglomeration, not of the steady regimes: \
         it shows where bonds hold against the shear (n* rises with Ad) and where primaries gather \
         first; it cannot show the regimes of the reference study, and most of its cells read low because their \
         primaries have barely met (every cell is marked †, not steady). The maps run to a steady \
         state (1 000 strains at most) are published in docs/maps.md of the floc repository; \
         `cargo xtask sweep --preset paper` runs that grid (150 cells: many hours on two \
         cores; docs/maps.md gives what its α = 4.2 % maps cost).\n\n",
        per_re.join(", ")
    )
}

/// Writes the tables and maps of every settings, α and model from the case folders under
/// `out`, and returns the failed cases (name, error), which index.md lists. A case folder of
/// another scene than the grid's counts as not run.
pub fn report(grid: &Grid, out: &Path) -> Result<Vec<(String, String)>> {
    let mut failed: Vec<(String, String)> = Vec::new();
    let tables = out.join("tables");
    std::fs::create_dir_all(&tables)?;
    let mut index = format!("# Sweep results\n\nRe rows from high to low, Ad columns from low to high (the reference study's orientation). Each value is the mean over seeds ± its standard error (over seeds with two or more, else batch means within the one run); a regime is uncertain (?) when mean ± 2 SE crosses a threshold (n* {REGIME_LOW_BELOW} or {REGIME_HIGH_ABOVE}), and † marks a cell with a run that ended before its steady state.\n\n");
    index.push_str(&what_it_can_show(grid));
    let mut res: Vec<f64> = grid.re.clone();
    res.sort_by(|a, b| b.total_cmp(a));
    let mut ads: Vec<f64> = grid.ad.clone();
    ads.sort_by(|a, b| a.total_cmp(b));
    for settings in &grid.settings {
        for model in &grid.model {
            for &alpha in &grid.alpha {
                let tag = tag(settings, model, alpha);
                let (md, regimes) = map_tables(grid, out, settings, model, alpha, &res, &ads, &mut failed)?;
                std::fs::write(tables.join(format!("{tag}.md")), &md)?;
                let title = format!("{model}, α = {alpha} %, settings {settings}");
                let svg = map_svg(&title, &res, &ads, &regimes);
                std::fs::write(tables.join(format!("{tag}-map.svg")), &svg)?;
                crate::picture::write_png(&svg, &tables.join(format!("{tag}-map.png")))?;
                let _ = writeln!(index, "- [{model}, α = {alpha} %, settings {settings}](tables/{tag}.md): map [PNG](tables/{tag}-map.png) [SVG](tables/{tag}-map.svg), CSV: [n*](tables/{tag}-n_star.csv), [R_g*](tables/{tag}-rg_star.csv), [regime and shape](tables/{tag}-regime.csv)");
            }
        }
    }
    if grid.settings.len() > 1 {
        index.push_str("\n## The settings side by side\n\n|  |");
        for st in &grid.settings {
            let _ = write!(index, " settings {st} |");
        }
        index.push_str("\n|---|");
        index.push_str(&"---|".repeat(grid.settings.len()));
        index.push('\n');
        for model in &grid.model {
            for &alpha in &grid.alpha {
                let _ = write!(index, "| {model}, α = {alpha} % |");
                for st in &grid.settings {
                    let t = tag(st, model, alpha);
                    let _ = write!(index, " ![{t}](tables/{t}-map.png) |");
                }
                index.push('\n');
            }
        }
    }
    if !failed.is_empty() {
        let _ = write!(
            index,
            "\n## Failed cases ({}; not in the tables)\n\n",
            failed.len()
        );
        for (name, e) in &failed {
            let _ = writeln!(
                index,
                "- [{name}](cases/{name}/): {} (details in its stderr.txt)",
                e.replace('\n', " ")
            );
        }
    }
    index.push_str(&cases_table(grid, out)?);
    index.push_str("\nEvery case keeps its scene, summary.json and timeseries.csv under cases/ (the table above also as cases.csv).\n");
    std::fs::write(out.join("index.md"), index)?;
    eprintln!("sweep: tables and maps in {}", out.join("index.md").display());
    Ok(failed)
}

/// The tables (markdown page and CSV files) of one settings × model × α, and its map cells.
#[allow(clippy::too_many_arguments)]
fn map_tables(
    grid: &Grid,
    out: &Path,
    settings: &str,
    model: &str,
    alpha: f64,
    res: &[f64],
    ads: &[f64],
    failed: &mut Vec<(String, String)>,
) -> Result<(String, Vec<Vec<Option<MapCell>>>)> {
    let tables = out.join("tables");
    let tag = tag(settings, model, alpha);
    // (re index, ad index) → outcomes over seeds, and the number of failed seeds
    let mut cells: BTreeMap<(usize, usize), Vec<Outcome>> = BTreeMap::new();
    let mut errors: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for (i, &re) in res.iter().enumerate() {
        for (j, &ad) in ads.iter().enumerate() {
            for seed in 1..=grid.seeds {
                let c = Case {
                    settings: settings.to_string(),
                    model: model.to_string(),
                    alpha,
                    re,
                    ad,
                    seed,
                };
                let dir = out.join("cases").join(c.name());
                match case_state_in(out, &c.name(), &scene_text(&c, grid)) {
                    CaseState::Ok(o) => cells.entry((i, j)).or_default().push(o.with_errors(&dir)),
                    CaseState::Running => eprintln!(
                        "sweep: {} is running in another sweep into this folder, so these \
                         tables leave it out (the sweep that finishes last writes them all)",
                        c.name()
                    ),
                    CaseState::Failed(e) => {
                        *errors.entry((i, j)).or_default() += 1;
                        failed.push((c.name(), e));
                    }
                    _ => {}
                }
            }
        }
    }
    let estimate = |i: usize, j: usize, n: bool| -> Option<Estimate> {
        let outs = cells.get(&(i, j))?;
        let (v, se): (Vec<f64>, Vec<Option<f64>>) = outs
            .iter()
            .filter_map(|o| {
                if n {
                    o.n_star.map(|v| (v, o.n_star_se))
                } else {
                    o.rg_star.map(|v| (v, o.rg_star_se))
                }
            })
            .unzip();
        Estimate::of(&v, &se)
    };
    let unsteady = |i: usize, j: usize| cells.get(&(i, j)).is_some_and(|o| o.iter().any(|o| !o.steady));
    let units: Vec<Option<String>> = cells.values().flatten().map(|o| o.vector_unit.clone()).collect();
    let mut md = format!(
        "# {model}, α = {alpha} % ({} primaries), settings {settings}\n\n![regime map]({tag}-map.png) ([SVG]({tag}-map.svg))\n\nMean over seeds ± standard error; † a run ended before its steady state.\n\n{}\n\n",
        primaries_at(alpha),
        vector_units_line(&units)
    );
    for (qname, file, is_n) in [("n*", "n_star", true), ("R_g*", "rg_star", false)] {
        let mut csv = String::from("re");
        let mut se_csv = String::from("re");
        let _ = write!(md, "## {qname}\n\n| Re \\ Ad |");
        for ad in ads {
            let _ = write!(csv, ",{ad:e}");
            let _ = write!(se_csv, ",{ad:e}");
            let _ = write!(md, " {ad:e} |");
        }
        csv.push('\n');
        se_csv.push('\n');
        md.push_str("\n|---|");
        md.push_str(&"---|".repeat(ads.len()));
        md.push('\n');
        for (i, re) in res.iter().enumerate() {
            let _ = write!(csv, "{re}");
            let _ = write!(se_csv, "{re}");
            let _ = write!(md, "| {re} |");
            for j in 0..ads.len() {
                match estimate(i, j, is_n) {
                    Some(e) => {
                        let _ = write!(csv, ",{:.5e}", e.mean);
                        let _ = write!(se_csv, ",{}", e.se.map_or(String::new(), |v| format!("{v:.3e}")));
                        let _ = write!(
                            md,
                            " {}{}{} |",
                            e.cell(),
                            if e.seeds > 1 {
                                format!(" ({} seeds)", e.seeds)
                            } else {
                                String::new()
                            },
                            if unsteady(i, j) { " †" } else { "" }
                        );
                    }
                    None => {
                        csv.push(',');
                        se_csv.push(',');
                        md.push_str(" – |");
                    }
                }
            }
            csv.push('\n');
            se_csv.push('\n');
            md.push('\n');
        }
        md.push('\n');
        std::fs::write(tables.join(format!("{tag}-{file}.csv")), csv)?;
        std::fs::write(tables.join(format!("{tag}-{file}_se.csv")), se_csv)?;
    }
    // Regime and shape tables.
    let mut csv = String::from("re,ad,n_star,n_star_se,regime,regime_uncertain,steady,shape,seeds,errors\n");
    md.push_str("## Regime and shape\n\n| Re \\ Ad |");
    for ad in ads {
        let _ = write!(md, " {ad:e} |");
    }
    md.push_str("\n|---|");
    md.push_str(&"---|".repeat(ads.len()));
    md.push('\n');
    let mut regimes = vec![vec![None; ads.len()]; res.len()];
    for (i, re) in res.iter().enumerate() {
        let _ = write!(md, "| {re} |");
        for (j, ad) in ads.iter().enumerate() {
            let outs = cells.get(&(i, j)).cloned().unwrap_or_default();
            let errors = errors.get(&(i, j)).copied().unwrap_or(0);
            let shapes: Vec<String> = outs.iter().filter_map(|o| o.shape.clone()).collect();
            let shape = most_common(&shapes).unwrap_or_else(|| "–".into());
            match estimate(i, j, true) {
                Some(e) => {
                    let r = regime(e.mean);
                    let cell = MapCell {
                        regime: r,
                        n_star: e.mean,
                        shape: shape.clone(),
                        uncertain: e.regime_uncertain(),
                        unsteady: unsteady(i, j),
                    };
                    let r = r.name();
                    let _ = writeln!(
                        csv,
                        "{re},{ad:e},{:.5e},{},{r},{},{},{shape},{},{errors}",
                        e.mean,
                        e.se.map_or(String::new(), |v| format!("{v:.3e}")),
                        cell.uncertain,
                        !cell.unsteady,
                        e.seeds
                    );
                    let _ = write!(
                        md,
                        " {r}{}, {shape}{} |",
                        if cell.uncertain { "?" } else { "" },
                        if cell.unsteady { " †" } else { "" }
                    );
                    regimes[i][j] = Some(cell);
                }
                None => {
                    let _ = writeln!(csv, "{re},{ad:e},,,,,,,0,{errors}");
                    md.push_str(" – |");
                }
            }
        }
        md.push('\n');
    }
    std::fs::write(tables.join(format!("{tag}-regime.csv")), csv)?;
    Ok((md, regimes))
}

/// Which vector units the runs' pair loops used (their summaries' `vector_unit`), as a line
/// of a map's page: runs on different units agree only to round-off at first, and a long
/// aggregating run amplifies that like a change of seed, so a reader must see a mix.
/// Runs whose summary does not say (older flocs) are counted apart, not as a unit of their own.
fn vector_units_line(units: &[Option<String>]) -> String {
    let mut count: BTreeMap<&str, usize> = BTreeMap::new();
    for u in units.iter().flatten() {
        *count.entry(u.as_str()).or_default() += 1;
    }
    let unrecorded = units.iter().filter(|u| u.is_none()).count();
    let mut list: Vec<String> = count.iter().map(|(u, n)| format!("{u} in {n}")).collect();
    if unrecorded > 0 {
        list.push(format!("not recorded in {unrecorded}"));
    }
    if list.is_empty() {
        return "Pair loops: no run yet.".into();
    }
    let line = format!(
        "Pair loops (summary.json `vector_unit`): {} of the runs.",
        list.join(", ")
    );
    if count.len() > 1 {
        format!(
            "{line} Runs on different vector units agree only to round-off, which a long \
             aggregating run amplifies as a change of seed would: these cells are not all the \
             same draw."
        )
    } else {
        line
    }
}

/// One row per case of the grid that has a summary: what it cost and how far the fluid
/// strayed from incompressibility (`cases.csv` and the cases table of index.md).
fn cases_table(grid: &Grid, out: &Path) -> Result<String> {
    let mut csv = String::from(
        "case,status,steps,dt_s,dem_substeps,max_mach,max_density_deviation,max_mean_density_drift,mean_density_bound,wall_time_s,n_star,steady,wall_normal_spread,vector_unit\n",
    );
    let mut md = String::from(
        "\n## Cases\n\n| case | status | steps | Δt (s) | DEM sub-steps | largest Mach | largest \\|ρ/ρ0 − 1\\| | largest \\|mean ρ/ρ0 − 1\\| | its bound | wall time (s) | n* | steady | spread about the mid-plane (0.289 even) | pair loops |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or_else(|| "–".to_string(), f);
    for c in grid.cases() {
        let Some(Ok(s)) = read_summary(&out.join("cases").join(c.name())) else {
            continue;
        };
        let peaks = s.fluid_peaks;
        let cells = [
            s.steps.map_or("–".into(), |v| v.to_string()),
            opt(s.dt_s, &|v| format!("{v:.3e}")),
            s.dem_substeps.map_or("–".into(), |v| v.to_string()),
            opt(peaks.map(|p| p.max_mach), &|v| format!("{v:.3}")),
            opt(peaks.map(|p| p.max_density_deviation), &|v| format!("{v:.2e}")),
            opt(peaks.map(|p| p.max_mean_density_drift), &|v| format!("{v:.2e}")),
            opt(peaks.and_then(|p| p.mean_density_bound), &|v| format!("{v:.2e}")),
            opt(s.wall_time_s, &|v| format!("{v:.0}")),
            opt(s.n_star, &|v| format!("{v:.4}")),
            s.steady.map_or("–".into(), |v| v.to_string()),
            opt(s.wall_normal_spread, &|v| format!("{v:.3}")),
            s.vector_unit.clone().unwrap_or_else(|| "–".into()),
        ];
        let _ = writeln!(
            csv,
            "{},{},{}",
            c.name(),
            s.status,
            cells.join(",").replace('–', "")
        );
        let _ = writeln!(md, "| {} | {} | {} |", c.name(), s.status, cells.join(" | "));
    }
    std::fs::write(out.join("cases.csv"), csv)?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_map_too_short_for_a_steady_state_says_what_it_can_show() {
        let quick = Grid::preset("quick").unwrap();
        let p = what_it_can_show(&quick);
        // 0.2 s is 7.5 strains at Re 1.5 and 75 at Re 15.
        assert!(
            p.contains("ran 0.2 s each (7.5–75 shear strains: 7.5 at Re 1.5, 75 at Re 15)")
                && p.contains("fewer than the 250 a steady state needs")
                && p.contains("docs/maps.md")
                && p.contains("--preset paper"),
            "{p}"
        );
        // The paper grid runs to a steady state: nothing to say.
        assert_eq!(what_it_can_show(&Grid::preset("paper").unwrap()), "");
    }

    #[test]
    fn a_cell_estimate_takes_its_error_from_the_seeds_or_the_one_run_and_flags_a_crossed_threshold() {
        // Two seeds: the sample standard deviation over √2.
        let e = Estimate::of(&[0.010, 0.014], &[Some(1e-4), Some(1e-4)]).unwrap();
        assert!((e.mean - 0.012).abs() < 1e-15);
        assert!((e.se.unwrap() - 0.002).abs() < 1e-12);
        // 0.012 ± 0.004 reaches past 0.015: the regime is uncertain.
        assert!(e.regime_uncertain());
        // One seed: its batch-means error; 0.05 ± 0.002 is surely intermediate.
        let e = Estimate::of(&[0.05], &[Some(0.002)]).unwrap();
        assert_eq!(e.se, Some(0.002));
        assert!(!e.regime_uncertain());
        assert!(Estimate::of(&[0.099], &[Some(0.001)]).unwrap().regime_uncertain());
        assert!(Estimate::of(&[], &[]).is_none());
    }

    #[test]
    fn a_map_says_which_vector_units_its_runs_used_and_warns_of_a_mix() {
        let v = |l: &[&str]| {
            l.iter()
                .map(|s| (!s.is_empty()).then(|| s.to_string()))
                .collect::<Vec<_>>()
        };
        let one = vector_units_line(&v(&["avx2", "avx2"]));
        assert!(
            one.contains("avx2 in 2 of the runs") && !one.contains("not all"),
            "{one}"
        );
        let mix = vector_units_line(&v(&["avx2", "avx512", "avx2"]));
        assert!(
            mix.contains("avx2 in 2, avx512 in 1") && mix.contains("not all the same draw"),
            "{mix}"
        );
        // A run of an older floc that did not record its unit is no unit of its own.
        let old = vector_units_line(&v(&["avx2", ""]));
        assert!(
            old.contains("avx2 in 1, not recorded in 1") && !old.contains("not all"),
            "{old}"
        );
    }
}
