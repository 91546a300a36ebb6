//! `cargo xtask sweep`: Re × Ad × α × adhesion-model grids of shear-cell runs, resumable, in
//! parallel, with the tables and regime maps of each α and model.
//!
//! Every case is a plain scene file `cases/<name>/scene-in.ron` run by `floc run`; a case whose
//! `summary.json` says `"status": "ok"` is never rerun, and an interrupted one continues from
//! its checkpoint (`floc resume`, every tenth of the case's time). α is given in the reference study's
//! per cent (its 4.2 % holds 157 primaries in the reference cell, so N = round(157 α / 4.2)).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{bail, Context, Result};

/// One case of the grid.
#[derive(Clone, Debug)]
pub struct Case {
    pub model: String,
    pub alpha: f64,
    pub re: f64,
    pub ad: f64,
    pub seed: u64,
}

impl Case {
    pub fn name(&self) -> String {
        format!(
            "{}-a{}-re{}-ad{:e}-s{}",
            self.model, self.alpha, self.re, self.ad, self.seed
        )
    }

    pub fn primaries(&self) -> u32 {
        (157.0 * self.alpha / 4.2).round() as u32
    }
}

/// Sweep settings.
#[derive(Clone, Debug)]
pub struct Grid {
    pub re: Vec<f64>,
    pub ad: Vec<f64>,
    pub alpha: Vec<f64>,
    pub model: Vec<String>,
    pub seeds: u64,
    /// Simulated time per case, s.
    pub time: f64,
    /// Stop a case once ⟨n⟩ is steady.
    pub until_steady: bool,
}

impl Grid {
    pub fn preset(name: &str) -> Result<Grid> {
        match name {
            // Reduced grid, 0.2 s per case: a few minutes on 2 cores.
            "quick" => Ok(Grid {
                re: vec![1.5, 15.0],
                ad: vec![6e-5, 6e-4, 6e-3],
                alpha: vec![4.2],
                model: vec!["jkr".into()],
                seeds: 1,
                time: 0.2,
                until_steady: false,
            }),
            // The reference study's grid (spec §2), each case until steady, 20 s at most.
            "paper" => Ok(Grid {
                re: vec![1.5, 5.0, 15.0, 50.0, 150.0],
                ad: vec![6e-5, 2e-4, 6e-4, 2e-3, 6e-3],
                alpha: vec![1.2, 2.4, 4.2],
                model: vec!["jkr".into(), "dmt".into()],
                seeds: 1,
                time: 20.0,
                until_steady: true,
            }),
            other => bail!("--preset {other}: unknown (quick or paper)"),
        }
    }

    pub fn validate(&self) -> Result<()> {
        for (key, list) in [("--re", &self.re), ("--ad", &self.ad), ("--alpha", &self.alpha)] {
            if list.is_empty() {
                bail!("{key}: the list is empty");
            }
            if let Some(v) = list.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                bail!("{key}: {v} must be > 0");
            }
        }
        if self.model.is_empty() {
            bail!("--model: the list is empty");
        }
        if let Some(m) = self
            .model
            .iter()
            .find(|m| !matches!(m.as_str(), "jkr" | "dmt" | "hertz"))
        {
            bail!("--model: unknown model `{m}` (jkr, dmt or hertz)");
        }
        if self.seeds == 0 {
            bail!("--seeds: must be at least 1");
        }
        if !self.time.is_finite() || self.time <= 0.0 {
            bail!("--time: {} must be > 0 s", self.time);
        }
        Ok(())
    }

    pub fn cases(&self) -> Vec<Case> {
        let mut v = Vec::new();
        for model in &self.model {
            for &alpha in &self.alpha {
                for &re in &self.re {
                    for &ad in &self.ad {
                        for seed in 1..=self.seeds {
                            v.push(Case {
                                model: model.clone(),
                                alpha,
                                re,
                                ad,
                                seed,
                            });
                        }
                    }
                }
            }
        }
        v
    }
}

fn scene_text(c: &Case, g: &Grid) -> String {
    let model = match c.model.as_str() {
        "jkr" => "Jkr",
        "dmt" => "Dmt",
        _ => "Hertz",
    };
    format!(
        "// Sweep case {name}: written by `cargo xtask sweep`; rerun with `floc run` on this file.\n(\n    name: \"{name}\",\n    seed: {seed},\n    walls: Some((top: Reynolds({re:?}))),\n    solids: Some((amount: Count({n}), adhesion: {model}, surface_energy: AdhesionNumber({ad:e}))),\n    // c0 = 10 U_max keeps Ma = 0.1 at every Re (the reference c0 = 1 m/s gives Ma 0.75 at Re 150).\n    sph: (sound_speed: MachFactor(10.0)),\n    time: (end: Time({t:?}), until_steady: {us}),\n    output: (sample_interval: {si:e}, checkpoint_interval: Some({ci:e})),\n)\n",
        name = c.name(),
        seed = 1000 + c.seed,
        re = c.re,
        n = c.primaries(),
        ad = c.ad,
        t = g.time,
        us = g.until_steady,
        si = g.time / 200.0,
        ci = g.time / 10.0,
    )
}

/// Result of a finished case.
#[derive(Clone, Debug, Default)]
struct Outcome {
    n_star: Option<f64>,
    rg_star: Option<f64>,
    shape: Option<String>,
    error: Option<String>,
}

fn read_outcome(dir: &Path) -> Option<Outcome> {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).ok()?).ok()?;
    Some(Outcome {
        n_star: s["n_star"].as_f64(),
        rg_star: s["rg_star"].as_f64(),
        shape: s["shape"].as_str().map(str::to_string),
        error: s["error"].as_str().map(str::to_string),
    })
}

/// Runs the grid's cases (slice `shard` = (i, n): every case k with k mod n = i − 1).
pub fn run(floc: &Path, grid: &Grid, out: &Path, jobs: usize, shard: (usize, usize)) -> Result<()> {
    grid.validate()?;
    let cases: Vec<Case> = grid
        .cases()
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % shard.1 == shard.0 - 1)
        .map(|(_, c)| c)
        .collect();
    std::fs::create_dir_all(out.join("cases"))?;
    let todo: Vec<Case> = cases
        .iter()
        .filter(|c| {
            let dir = out.join("cases").join(c.name());
            !matches!(read_outcome(&dir), Some(o) if o.error.is_none())
        })
        .cloned()
        .collect();
    eprintln!(
        "sweep: {} cases, {} to run, {jobs} at a time, into {}",
        cases.len(),
        todo.len(),
        out.display()
    );
    let queue = Arc::new(Mutex::new(todo.clone()));
    let done = Arc::new(Mutex::new(0usize));
    let running = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let start = Instant::now();
    let total = todo.len();
    let handles: Vec<_> = (0..jobs.max(1))
        .map(|_| {
            let running = running.clone();
            let (queue, done, floc, out, grid) = (
                queue.clone(),
                done.clone(),
                floc.to_path_buf(),
                out.to_path_buf(),
                grid.clone(),
            );
            std::thread::spawn(move || loop {
                let Some(case) = queue.lock().unwrap().pop() else {
                    break;
                };
                running.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let dir = out.join("cases").join(case.name());
                let _ = std::fs::create_dir_all(&dir);
                let scene = dir.join("scene-in.ron");
                // An interrupted case continues from its last checkpoint.
                let resume = dir.join("checkpoint.json").exists();
                let mut cmd = Command::new(&floc);
                if resume {
                    cmd.arg("resume").arg(&dir);
                } else {
                    let _ = std::fs::write(&scene, scene_text(&case, &grid));
                    cmd.arg("run").arg(&scene).arg("--out").arg(&dir);
                }
                let status = cmd
                    .args(["--threads", "1"])
                    .stderr(
                        std::fs::File::create(dir.join("stderr.txt"))
                            .map(std::process::Stdio::from)
                            .unwrap_or(std::process::Stdio::null()),
                    )
                    .status();
                if let Err(e) = &status {
                    // floc did not start: say why where the case's errors go.
                    let _ = std::fs::write(
                        dir.join("stderr.txt"),
                        format!("cannot start {}: {e}\n", floc.display()),
                    );
                }
                let mut d = done.lock().unwrap();
                *d += 1;
                let now_running = running.fetch_sub(1, std::sync::atomic::Ordering::SeqCst) - 1;
                let elapsed = start.elapsed().as_secs_f64();
                let eta = elapsed / *d as f64 * (total - *d) as f64;
                let ok = matches!(status, Ok(s) if s.success());
                eprintln!(
                    "sweep: {}/{total} done, {now_running} running, ETA {eta:.0} s (last: {} {})",
                    *d,
                    case.name(),
                    if ok { "ok" } else { "FAILED, see its stderr.txt" }
                );
            })
        })
        .collect();
    for h in handles {
        let _ = h.join();
    }
    report(grid, out)
}

/// Quotes `s` for bash (single quotes).
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// `--emit-slurm FILE`: writes a bash script that submits the grid to SLURM as a job array of
/// `shards` tasks (task I runs `xtask sweep <grid> --shard I/shards` into `OUT/shard-I`, with
/// `cpus` cases at a time) and a merge job that runs after every task succeeded and writes the
/// tables and maps into `OUT`. `bash FILE` builds the binaries once on the submit host and
/// submits; extra sbatch options (partition, account, time) go in `FLOC_SBATCH_OPTS`.
pub fn emit_slurm(
    file: &Path,
    root: &Path,
    target: &Path,
    grid_args: &[String],
    out: &Path,
    shards: usize,
    cpus: usize,
) -> Result<()> {
    let grid: Vec<String> = grid_args.iter().map(|a| shell_quote(a)).collect();
    let script = format!(
        r#"#!/usr/bin/env bash
# floc sweep on SLURM, written by `cargo xtask sweep --emit-slurm`.
#   bash THIS_FILE             builds once, then submits {shards} array tasks and a merge job
#   FLOC_SBATCH_OPTS="--partition=p --time=2:00:00" bash THIS_FILE   adds sbatch options
# Task I runs shard I/{shards} of the grid into OUT/shard-I (resumable: resubmitting skips
# finished cases); the merge job, after every task succeeded, writes OUT/index.md, the tables
# and the maps.
set -euo pipefail
REPO={repo}
TARGET={target}
OUT={out}
SHARDS={shards}
CPUS={cpus}
GRID=({grid})
XTASK="$TARGET/release/xtask"
export FLOC_BIN="$TARGET/release/floc"
case "${{1:-submit}}" in
shard)
    exec "$XTASK" sweep "${{GRID[@]}}" --jobs "$CPUS" --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" --out "$OUT/shard-$SLURM_ARRAY_TASK_ID"
    ;;
merge)
    dirs=()
    for i in $(seq 1 "$SHARDS"); do dirs+=("$OUT/shard-$i"); done
    exec "$XTASK" sweep merge "${{GRID[@]}}" --out "$OUT" "${{dirs[@]}}"
    ;;
submit)
    (cd "$REPO" && CARGO_TARGET_DIR="$TARGET" cargo build --release -p xtask -p floc)
    mkdir -p "$OUT/slurm"
    read -r -a extra <<< "${{FLOC_SBATCH_OPTS:-}}"
    array=$(sbatch --parsable "${{extra[@]}}" --job-name=floc-sweep --array="1-$SHARDS"         --cpus-per-task="$CPUS" --output="$OUT/slurm/shard-%a.out" "$0" shard)
    array=${{array%%;*}}
    merge=$(sbatch --parsable "${{extra[@]}}" --job-name=floc-merge --dependency="afterok:$array"         --output="$OUT/slurm/merge.out" "$0" merge)
    echo "submitted job array $array ($SHARDS tasks) and merge job ${{merge%%;*}}; results in $OUT/index.md"
    ;;
*)
    echo "usage: bash $0 [submit|shard|merge]" >&2
    exit 2
    ;;
esac
"#,
        repo = shell_quote(&root.display().to_string()),
        target = shell_quote(&target.display().to_string()),
        out = shell_quote(&out.display().to_string()),
        grid = grid.join(" "),
    );
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(file, script).with_context(|| format!("writing {}", file.display()))?;
    Ok(())
}

/// `sweep merge`: gathers the case folders of several shard outputs into `out` (a case is
/// taken from the first folder where it finished) and writes the tables and maps of the grid.
pub fn merge(grid: &Grid, out: &Path, shards: &[PathBuf]) -> Result<()> {
    grid.validate()?;
    if shards.is_empty() {
        bail!("sweep merge: give the shard folders to merge");
    }
    std::fs::create_dir_all(out.join("cases"))?;
    for case in grid.cases() {
        let target = out.join("cases").join(case.name());
        if matches!(read_outcome(&target), Some(o) if o.error.is_none()) {
            continue;
        }
        for shard in shards {
            let source = shard.join("cases").join(case.name());
            if read_outcome(&source).is_some() {
                copy_dir(&source, &target)?;
                break;
            }
        }
    }
    report(grid, out)
}

fn copy_dir(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let dest = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_dir(&entry.path(), &dest)?;
        } else {
            std::fs::copy(entry.path(), &dest)
                .with_context(|| format!("cannot copy {}", entry.path().display()))?;
        }
    }
    Ok(())
}

fn regime(n_star: f64) -> &'static str {
    if n_star < 0.015 {
        "low"
    } else if n_star <= 0.1 {
        "intermediate"
    } else {
        "high"
    }
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt())
}

/// Writes the tables and maps of every α and model from the case folders under `out`.
pub fn report(grid: &Grid, out: &Path) -> Result<()> {
    let tables = out.join("tables");
    std::fs::create_dir_all(&tables)?;
    let mut index = String::from("# Sweep results\n\nRe rows from high to low, Ad columns from low to high (the reference study's orientation).\n\n");
    let mut res: Vec<f64> = grid.re.clone();
    res.sort_by(|a, b| b.total_cmp(a));
    let mut ads: Vec<f64> = grid.ad.clone();
    ads.sort_by(|a, b| a.total_cmp(b));
    for model in &grid.model {
        for &alpha in &grid.alpha {
            let tag = format!("{model}-a{alpha}");
            // (re index, ad index) → outcomes over seeds
            let mut cells: BTreeMap<(usize, usize), Vec<Outcome>> = BTreeMap::new();
            for (i, &re) in res.iter().enumerate() {
                for (j, &ad) in ads.iter().enumerate() {
                    for seed in 1..=grid.seeds {
                        let c = Case {
                            model: model.clone(),
                            alpha,
                            re,
                            ad,
                            seed,
                        };
                        if let Some(o) = read_outcome(&out.join("cases").join(c.name())) {
                            cells.entry((i, j)).or_default().push(o);
                        }
                    }
                }
            }
            let value = |i: usize, j: usize, f: &dyn Fn(&Outcome) -> Option<f64>| -> Option<(f64, f64)> {
                let v: Vec<f64> = cells.get(&(i, j))?.iter().filter_map(f).collect();
                (!v.is_empty()).then(|| mean_std(&v))
            };
            let mut md = format!(
                "# {model}, α = {alpha} % ({} primaries)\n\n![regime map]({tag}-map.png) ([SVG]({tag}-map.svg))\n\n",
                (157.0 * alpha / 4.2_f64).round()
            );
            for (qname, f) in [
                (
                    "n*",
                    &(|o: &Outcome| o.n_star) as &dyn Fn(&Outcome) -> Option<f64>,
                ),
                ("R_g*", &|o: &Outcome| o.rg_star),
            ] {
                let mut csv = String::from("re");
                let _ = write!(md, "## {qname}\n\n| Re \\ Ad |");
                for ad in &ads {
                    let _ = write!(csv, ",{ad:e}");
                    let _ = write!(md, " {ad:e} |");
                }
                csv.push('\n');
                md.push_str("\n|---|");
                md.push_str(&"---|".repeat(ads.len()));
                md.push('\n');
                for (i, re) in res.iter().enumerate() {
                    let _ = write!(csv, "{re}");
                    let _ = write!(md, "| {re} |");
                    for j in 0..ads.len() {
                        match value(i, j, f) {
                            Some((m, s)) if grid.seeds > 1 => {
                                let _ = write!(csv, ",{m:.5e}");
                                let _ = write!(md, " {m:.3e} ± {s:.1e} |");
                            }
                            Some((m, _)) => {
                                let _ = write!(csv, ",{m:.5e}");
                                let _ = write!(md, " {m:.3e} |");
                            }
                            None => {
                                csv.push(',');
                                md.push_str(" – |");
                            }
                        }
                    }
                    csv.push('\n');
                    md.push('\n');
                }
                md.push('\n');
                let file = if qname == "n*" { "n_star" } else { "rg_star" };
                std::fs::write(tables.join(format!("{tag}-{file}.csv")), csv)?;
            }
            // Regime and shape tables.
            let mut csv = String::from("re,ad,n_star,regime,shape,errors\n");
            md.push_str("## Regime and shape\n\n| Re \\ Ad |");
            for ad in &ads {
                let _ = write!(md, " {ad:e} |");
            }
            md.push_str("\n|---|");
            md.push_str(&"---|".repeat(ads.len()));
            md.push('\n');
            let mut grid_regimes = vec![vec![None; ads.len()]; res.len()];
            for (i, re) in res.iter().enumerate() {
                let _ = write!(md, "| {re} |");
                for (j, ad) in ads.iter().enumerate() {
                    let outs = cells.get(&(i, j)).cloned().unwrap_or_default();
                    let errors = outs.iter().filter(|o| o.error.is_some()).count();
                    let shape = outs
                        .iter()
                        .filter_map(|o| o.shape.clone())
                        .next()
                        .unwrap_or_else(|| "–".into());
                    match value(i, j, &|o: &Outcome| o.n_star) {
                        Some((m, _)) => {
                            let r = regime(m);
                            grid_regimes[i][j] = Some((r, m, shape.clone()));
                            let _ = writeln!(csv, "{re},{ad:e},{m:.5e},{r},{shape},{errors}");
                            let _ = write!(md, " {r}, {shape} |");
                        }
                        None => {
                            let _ = writeln!(csv, "{re},{ad:e},,,,{errors}");
                            md.push_str(" – |");
                        }
                    }
                }
                md.push('\n');
            }
            std::fs::write(tables.join(format!("{tag}-regime.csv")), csv)?;
            std::fs::write(tables.join(format!("{tag}.md")), &md)?;
            let svg = map_svg(&format!("{model}, α = {alpha} %"), &res, &ads, &grid_regimes);
            std::fs::write(tables.join(format!("{tag}-map.svg")), &svg)?;
            crate::picture::write_png(&svg, &tables.join(format!("{tag}-map.png")))?;
            let _ = writeln!(index, "- [{model}, α = {alpha} %](tables/{tag}.md): map [PNG](tables/{tag}-map.png) [SVG](tables/{tag}-map.svg), CSV: [n*](tables/{tag}-n_star.csv), [R_g*](tables/{tag}-rg_star.csv), [regime and shape](tables/{tag}-regime.csv)");
        }
    }
    index.push_str("\nEvery case keeps its scene, summary.json and timeseries.csv under cases/.\n");
    std::fs::write(out.join("index.md"), index)?;
    eprintln!("sweep: tables and maps in {}", out.join("index.md").display());
    Ok(())
}

/// Regime map: log-spaced Ad (x) and Re (y) cells coloured by regime, with n* and the shape,
/// thick lines where the regime changes between neighbouring cells.
/// A map cell: regime, n*, shape.
type MapCell<'a> = Option<(&'a str, f64, String)>;

fn map_svg(title: &str, res: &[f64], ads: &[f64], cells: &[Vec<MapCell>]) -> String {
    let (cw, ch, left, top) = (130.0, 70.0, 90.0, 50.0);
    let (w, h) = (
        left + cw * ads.len() as f64 + 20.0,
        top + ch * res.len() as f64 + 60.0,
    );
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n");
    let _ = writeln!(s, "<text x=\"{}\" y=\"25\" font-size=\"15\" text-anchor=\"middle\">{title}: agglomeration regimes</text>", w / 2.0);
    for (i, re) in res.iter().enumerate() {
        let y = top + ch * i as f64;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">Re {re}</text>",
            left - 8.0,
            y + ch / 2.0 + 4.0
        );
        for (j, ad) in ads.iter().enumerate() {
            let x = left + cw * j as f64;
            if i == 0 {
                let _ = writeln!(
                    s,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">Ad {ad:e}</text>",
                    x + cw / 2.0,
                    top + ch * res.len() as f64 + 20.0
                );
            }
            let (fill, label, shape) = match &cells[i][j] {
                Some((r, n, shape)) => (
                    match *r {
                        "low" => "#cfe3f3",
                        "intermediate" => "#f8e2a0",
                        _ => "#f2a07b",
                    },
                    format!("n* = {n:.3}"),
                    shape.replace('_', " "),
                ),
                None => ("#eeeeee", "not run".into(), String::new()),
            };
            let _ = writeln!(
                s,
                "<rect x=\"{x}\" y=\"{y}\" width=\"{cw}\" height=\"{ch}\" fill=\"{fill}\" stroke=\"#999\"/>"
            );
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{label}</text>",
                x + cw / 2.0,
                y + ch / 2.0 - 4.0
            );
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"10\">{shape}</text>",
                x + cw / 2.0,
                y + ch / 2.0 + 12.0
            );
            // Regime boundaries.
            let r = cells[i][j].as_ref().map(|c| c.0);
            if j + 1 < ads.len() && r != cells[i][j + 1].as_ref().map(|c| c.0) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{0}\" y1=\"{y}\" x2=\"{0}\" y2=\"{1}\" stroke=\"black\" stroke-width=\"3\"/>",
                    x + cw,
                    y + ch
                );
            }
            if i + 1 < res.len() && r != cells[i + 1][j].as_ref().map(|c| c.0) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{x}\" y1=\"{0}\" x2=\"{1}\" y2=\"{0}\" stroke=\"black\" stroke-width=\"3\"/>",
                    y + ch,
                    x + cw
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">adhesion number Ad (log spacing) →</text>",
        left + cw * ads.len() as f64 / 2.0,
        h - 12.0
    );
    s.push_str("</svg>\n");
    s
}

/// Parses a comma-separated list of numbers.
pub fn parse_list(key: &str, v: &str) -> Result<Vec<f64>> {
    v.split(',')
        .filter(|t| !t.trim().is_empty())
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .with_context(|| format!("{key}: `{t}` is not a number"))
        })
        .collect()
}

/// Default folder of a sweep.
pub fn default_out() -> PathBuf {
    PathBuf::from("runs/sweep")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slurm_script_is_valid_bash_with_an_array_and_a_dependent_merge() {
        let dir = std::env::temp_dir().join(format!("floc-slurm-emit-{}", std::process::id()));
        let file = dir.join("sweep.sbatch");
        let grid = vec![
            "--preset".to_string(),
            "quick".into(),
            "--re".into(),
            "1.5,15".into(),
            "--model".into(),
            "it's".into(),
        ];
        let target = Path::new("/repo dir/target");
        emit_slurm(
            &file,
            Path::new("/repo dir"),
            target,
            &grid,
            Path::new("/out"),
            3,
            2,
        )
        .unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        let syntax = Command::new("bash").arg("-n").arg(&file).status().unwrap();
        assert!(syntax.success(), "bash -n rejects the script:\n{text}");
        for want in [
            "SHARDS=3",
            "CPUS=2",
            "REPO='/repo dir'",
            "TARGET='/repo dir/target'",
            "XTASK=\"$TARGET/release/xtask\"",
            "GRID=('--preset' 'quick' '--re' '1.5,15' '--model' 'it'\\''s')",
            "--array=\"1-$SHARDS\"",
            "--dependency=\"afterok:$array\"",
            "--shard \"$SLURM_ARRAY_TASK_ID/$SHARDS\"",
        ] {
            assert!(text.contains(want), "missing `{want}` in\n{text}");
        }
        // An unknown mode is refused.
        let st = Command::new("bash")
            .arg(&file)
            .arg("bogus")
            .stderr(std::process::Stdio::null())
            .status()
            .unwrap();
        assert_eq!(st.code(), Some(2));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_grids_are_refused_with_the_key() {
        let mut g = Grid::preset("quick").unwrap();
        g.model = vec!["sticky".into()];
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("unknown model `sticky`"));
        let mut g = Grid::preset("quick").unwrap();
        g.re = vec![15.0, 0.0];
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--re: 0 must be > 0"));
        let mut g = Grid::preset("quick").unwrap();
        g.ad.clear();
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--ad: the list is empty"));
        assert!(Grid::preset("huge").is_err());
        assert_eq!(Grid::preset("paper").unwrap().cases().len(), 5 * 5 * 3 * 2);
    }

    #[test]
    fn finished_cases_are_never_rerun_and_tables_are_written() {
        let dir = std::env::temp_dir().join(format!("floc-sweep-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        // A stand-in for `floc run SCENE --out DIR --threads 1`: logs each call and writes a
        // summary whose n* grows with Ad (read back from the scene name).
        let fake = dir.join("fake-floc.sh");
        let log = dir.join("calls.log");
        std::fs::write(
            &fake,
            format!(
                "#!/bin/sh\necho \"$2\" >> {log}\nad=$(basename \"$4\" | sed 's/.*-ad\\(.*\\)-s[0-9]*$/\\1/')\nmkdir -p \"$4\"\nprintf '{{\"status\":\"ok\",\"error\":null,\"n_star\":%s,\"rg_star\":1.0,\"shape\":\"thread\"}}' \"$(awk \"BEGIN{{print $ad*10}}\")\" > \"$4/summary.json\"\n",
                log = log.display()
            ),
        )
        .unwrap();
        Command::new("chmod").arg("+x").arg(&fake).status().unwrap();
        let grid = Grid::preset("quick").unwrap();
        let out = dir.join("sweep");
        let calls = || {
            std::fs::read_to_string(&log)
                .map(|s| s.lines().count())
                .unwrap_or(0)
        };
        run(&fake, &grid, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(), 6);
        // Interrupted and restarted: nothing finished is rerun.
        run(&fake, &grid, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(), 6);
        // A case without a good summary (killed mid-way) is rerun, alone.
        std::fs::remove_file(
            out.join("cases")
                .join(grid.cases()[0].name())
                .join("summary.json"),
        )
        .unwrap();
        run(&fake, &grid, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(), 7);
        let csv = std::fs::read_to_string(out.join("tables/jkr-a4.2-n_star.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows[0], "re,6e-5,6e-4,6e-3");
        assert!(
            rows[1].starts_with("15,") && rows[2].starts_with("1.5,"),
            "Re rows from high to low: {csv}"
        );
        // n* grows with Ad along each row (the stand-in's rule, read through the tables).
        for row in &rows[1..] {
            let v: Vec<f64> = row.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
            assert!(v.windows(2).all(|w| w[0] < w[1]), "{row}");
        }
        assert_eq!(
            &std::fs::read(out.join("tables/jkr-a4.2-map.png")).unwrap()[1..4],
            b"PNG"
        );
        assert!(std::fs::read_to_string(out.join("tables/jkr-a4.2-map.svg"))
            .unwrap()
            .contains("<svg"));
        assert!(out.join("index.md").exists());
        // Shards split the cases without overlap.
        let (a, b) = (dir.join("s1"), dir.join("s2"));
        run(&fake, &grid, &a, 1, (1, 2)).unwrap();
        run(&fake, &grid, &b, 1, (2, 2)).unwrap();
        let count = |d: &Path| std::fs::read_dir(d.join("cases")).unwrap().count();
        assert_eq!(count(&a) + count(&b), 6);
        // Their merge gives the unsharded sweep's tables.
        let merged = dir.join("merged");
        merge(&grid, &merged, &[a.clone(), b.clone()]).unwrap();
        for file in [
            "jkr-a4.2-n_star.csv",
            "jkr-a4.2-rg_star.csv",
            "jkr-a4.2-regime.csv",
            "jkr-a4.2.md",
        ] {
            let read = |d: &Path| std::fs::read_to_string(d.join("tables").join(file)).unwrap();
            assert_eq!(read(&merged), read(&out), "{file}");
        }
    }
}
