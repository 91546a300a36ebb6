//! Where a case folder stands: its summary.json read, its [`CaseState`] against the grid's scene,
//! its [`Outcome`], and the batch-means errors of its time series.

use std::path::Path;

use floc_analysis::record::{RunSummary, SummaryError, TimeSeries, Window, SCHEMA_VERSION};
use floc_analysis::stats;

use super::grid::scene_hash;
use super::lock::running_elsewhere;

/// Reads `dir/summary.json` (none if there is none): a renamed or missing data field, or a
/// newer layout, makes it unreadable, and the case counts as failed, never as not run.
pub(super) fn read_summary(dir: &Path) -> Option<Result<RunSummary, String>> {
    RunSummary::read(dir).map(|r| {
        r.map_err(|e| match e {
            SummaryError::NewerSchema(v) => {
                format!("summary.json has schema_version {v} (this sweep reads {SCHEMA_VERSION})")
            }
            e => e.to_string(),
        })
    })
}

/// Result of a finished case.
#[derive(Clone, Debug, Default)]
pub(crate) struct Outcome {
    pub(super) n_star: Option<f64>,
    pub(super) rg_star: Option<f64>,
    pub(super) shape: Option<String>,
    /// Whether the run reached its steady state (else n* is its last quarter's mean).
    pub(super) steady: bool,
    /// The vector unit of its pair loops, where its summary says.
    pub(super) vector_unit: Option<String>,
    /// The window n* and R_g* are averaged over (steady, or the last quarter).
    window: Option<Window>,
    /// Standard errors of n* and R_g* within the run, batch means over `window`: filled by
    /// [`Outcome::with_errors`] where the tables need them, not by [`case_state`].
    pub(super) n_star_se: Option<f64>,
    pub(super) rg_star_se: Option<f64>,
}

impl Outcome {
    /// The outcome with its within-run errors, from one read of `dir/timeseries.csv`.
    pub(super) fn with_errors(mut self, dir: &Path) -> Outcome {
        if let Some(w) = self.window {
            if let [n, rg] = batch_means_se(dir, &["n_star", "rg_star"], w)[..] {
                (self.n_star_se, self.rg_star_se) = (n, rg);
            }
        }
        self
    }
}

/// Batches of the batch-means standard error.
const BATCHES: usize = 10;

/// Standard errors of the means of `columns` of `dir/timeseries.csv` over `w` (one per
/// column, `None` where it is missing or the window too short), by the method of batch means
/// over [`BATCHES`] batches (`floc_analysis::stats::batch_means_se`).
pub(crate) fn batch_means_se(dir: &Path, columns: &[&str], w: Window) -> Vec<Option<f64>> {
    let Some(rows) = TimeSeries::read(dir).ok().and_then(|ts| ts.within(&w)) else {
        return vec![None; columns.len()];
    };
    columns
        .iter()
        .map(|c| {
            stats::batch_means_se(
                &rows.values(c)?.into_iter().flatten().collect::<Vec<_>>(),
                BATCHES,
            )
        })
        .collect()
}

/// Where a case folder stands against the scene the grid gives it.
#[derive(Clone, Debug)]
pub(crate) enum CaseState {
    /// No outputs.
    NotRun,
    /// Outputs of another scene (the reason says which difference).
    Stale(String),
    /// Finished, of this scene.
    Ok(Outcome),
    /// Failed (or unreadable), of this scene: the error.
    Failed(String),
    /// Stopped with a checkpoint to continue from.
    Interrupted,
    /// Started by another sweep into the same folder, which holds its lock and is running it
    /// now: its folder has no summary or checkpoint yet, and would otherwise read as failed
    /// (or, of another scene, as stale). Only [`case_state_in`] says so.
    Running,
}

/// The first line where two texts differ, as "`old` → `new`".
fn first_difference(old: &str, new: &str) -> String {
    let (mut a, mut b) = (old.lines(), new.lines());
    loop {
        match (a.next(), b.next()) {
            (Some(x), Some(y)) if x == y => continue,
            (None, None) => return "the same lines".into(),
            (x, y) => {
                return format!(
                    "`{}` → `{}`",
                    x.map_or("(end)", str::trim),
                    y.map_or("(end)", str::trim)
                )
            }
        }
    }
}

/// The state of case folder `dir`, whose scene should be `scene` (the text the grid writes).
pub(crate) fn case_state(dir: &Path, scene: &str) -> CaseState {
    let want = scene_hash(scene);
    let has = |f: &str| dir.join(f).exists();
    match std::fs::read_to_string(dir.join("scene-in.ron")) {
        Ok(old) if scene_hash(&old) != want => {
            return CaseState::Stale(format!(
                "its scene changed ({}, scene hash {} → {want})",
                first_difference(&old, scene),
                scene_hash(&old)
            ))
        }
        Ok(_) => {}
        Err(_) if has("summary.json") || has("checkpoint.json") || has("timeseries.csv") => {
            return CaseState::Stale("its folder holds outputs but no scene-in.ron".into())
        }
        Err(_) => return CaseState::NotRun,
    }
    match read_summary(dir) {
        Some(Ok(s)) => match s.scene_file_fnv1a64 {
            Some(h) if h != want => CaseState::Stale(format!(
                "its summary.json is of another scene (hash {h}, not {want})"
            )),
            _ if s.is_ok() => CaseState::Ok(Outcome {
                window: s.window(),
                n_star: s.n_star,
                rg_star: s.rg_star,
                shape: s.shape,
                steady: s.steady.unwrap_or(false),
                vector_unit: s.vector_unit,
                ..Outcome::default()
            }),
            _ if s.status == "interrupted" && has("checkpoint.json") => CaseState::Interrupted,
            _ => CaseState::Failed(
                s.error
                    .unwrap_or_else(|| format!("summary.json says \"status\": \"{}\"", s.status)),
            ),
        },
        Some(Err(e)) => CaseState::Failed(e),
        None if has("checkpoint.json") => CaseState::Interrupted,
        None => match std::fs::read_to_string(dir.join("stderr.txt")) {
            // floc ended without a summary: its last words say why.
            Ok(err) if !err.trim().is_empty() => CaseState::Failed(format!(
                "no summary.json; stderr.txt ends: {}",
                err.lines()
                    .rev()
                    .find(|l| !l.trim().is_empty())
                    .unwrap_or("")
                    .trim()
            )),
            _ => CaseState::NotRun,
        },
    }
}

/// The state of case `name` in the sweep folder `out` (its folder `out/cases/NAME`), whose
/// scene should be `scene`: [`case_state`], except that a case another sweep into `out` is
/// running now is [`CaseState::Running`] rather than not run, failed or stale.
pub(crate) fn case_state_in(out: &Path, name: &str, scene: &str) -> CaseState {
    match case_state(&out.join("cases").join(name), scene) {
        CaseState::NotRun | CaseState::Failed(_) | CaseState::Stale(_) if running_elsewhere(out, name) => {
            CaseState::Running
        }
        state => state,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::grid::{scene_text, Grid};
    use floc_analysis::record::write_records;

    #[test]
    fn a_renamed_summary_field_reads_as_a_failure_naming_it() {
        let dir = std::env::temp_dir().join(format!("floc-sweep-schema-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let grid = Grid::preset("quick").unwrap();
        let scene = scene_text(&grid.cases()[0], &grid);
        std::fs::write(dir.join("scene-in.ron"), &scene).unwrap();
        let with_summary = |json: &str| {
            std::fs::write(dir.join("summary.json"), json).unwrap();
            case_state(&dir, &scene)
        };
        let state = with_summary(
            r#"{"schema_version":1,"status":"ok","error":null,"nstar":0.1,"rg_star":1.0,"shape":"thread","scene_file_fnv1a64":null}"#,
        );
        assert!(
            matches!(&state, CaseState::Failed(e) if e.contains("missing field `n_star`")),
            "{state:?}"
        );
        let state = with_summary(
            r#"{"schema_version":2,"status":"ok","error":null,"n_star":0.1,"rg_star":1.0,"shape":"thread","scene_file_fnv1a64":null}"#,
        );
        assert!(
            matches!(&state, CaseState::Failed(e) if e.contains("schema_version 2")),
            "{state:?}"
        );
        // A summary of an older floc (no schema_version, no scene hash) with every data field
        // still counts: a finished sweep is not rerun whole after an upgrade.
        let state =
            with_summary(r#"{"status":"ok","error":null,"n_star":0.1,"rg_star":1.0,"shape":"thread"}"#);
        assert!(
            matches!(&state, CaseState::Ok(o) if o.n_star == Some(0.1) && o.vector_unit.is_none()),
            "{state:?}"
        );
        // The vector unit of the run's pair loops reaches the outcome (the maps' pages list it).
        let state = with_summary(
            r#"{"status":"ok","error":null,"n_star":0.1,"rg_star":1.0,"shape":"thread","vector_unit":"avx2"}"#,
        );
        assert!(
            matches!(&state, CaseState::Ok(o) if o.vector_unit.as_deref() == Some("avx2")),
            "{state:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn batch_means_see_the_correlation_that_sd_over_root_samples_hides() {
        // A window of 100 samples that sits at 1 for its first half and 3 for its second: the
        // ten batch means are 1 (five) and 3 (five), sd 1, SE 1/√10; sd/√samples would be 0.1.
        let dir = std::env::temp_dir().join(format!("floc-batch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut csv = String::from("time_s,n_star\n");
        for k in 0..120 {
            let v = if k < 70 { 1.0 } else { 3.0 };
            csv.push_str(&format!("{},{v}\n", k as f64));
        }
        std::fs::write(dir.join("timeseries.csv"), csv).unwrap();
        let se = batch_means_se(
            &dir,
            &["n_star"],
            Window {
                start_time_s: 20.0,
                end_time_s: 119.0,
                mean: 2.0,
                std: 1.0,
                samples: 100,
            },
        )[0]
        .unwrap();
        assert!((se - 1.0 / 10f64.sqrt()).abs() < 1e-12, "{se}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_record_keeps_the_window_and_gives_the_same_errors() {
        let dir = std::env::temp_dir().join(format!("floc-record-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let case = dir.join("sweep/cases/jkr-a4.2-re15-ad2e-3-s1");
        std::fs::create_dir_all(&case).unwrap();
        std::fs::write(case.join("scene-in.ron"), "(scene)").unwrap();
        // 60 samples, the window their last 40 (t = 2.0 … 5.9); n* wanders, R_g* grows.
        let mut series = String::from("time_s,step,n_mean,n_star,rg_star,aggregates,largest,max_mach\n");
        for k in 0..60 {
            let t = 0.1 * k as f64;
            let n = 0.01 + 0.001 * ((k * 7919) % 13) as f64;
            series.push_str(&format!(
                "{t:.9e},{},1.5,{n:.6e},{:.6},100,{},0.1\n",
                10 * k,
                0.01 * k as f64,
                k % 5 + 1
            ));
        }
        std::fs::write(case.join("timeseries.csv"), &series).unwrap();
        let summary = r#"{"schema_version":1,"status":"ok","error":null,"n_star":0.015,"rg_star":0.4,"shape":"compact","scene_file_fnv1a64":null,"steady_window":{"start_time_s":2.0,"end_time_s":5.9,"mean":2.3,"std":0.1,"samples":40}}"#;
        std::fs::write(case.join("summary.json"), summary).unwrap();
        // A failed case leaves no record.
        let failed = dir.join("sweep/cases/jkr-a4.2-re15-ad6e-3-s1");
        std::fs::create_dir_all(&failed).unwrap();
        std::fs::write(failed.join("scene-in.ron"), "(scene)").unwrap();
        std::fs::write(
            failed.join("summary.json"),
            summary.replace("\"ok\",\"error\":null", "\"failed\",\"error\":\"blew up\""),
        )
        .unwrap();

        let to = dir.join("records");
        assert_eq!(write_records(&dir.join("sweep"), &to).unwrap(), 1);
        let record = to.join("jkr-a4.2-re15-ad2e-3-s1");
        assert!(!to.join("jkr-a4.2-re15-ad6e-3-s1").exists());
        for f in ["scene-in.ron", "summary.json"] {
            assert_eq!(
                std::fs::read(record.join(f)).unwrap(),
                std::fs::read(case.join(f)).unwrap()
            );
        }
        let cut = std::fs::read_to_string(record.join("timeseries.csv")).unwrap();
        let mut lines = cut.lines();
        assert_eq!(lines.next(), Some("time_s,step,n_star,rg_star,largest"));
        assert_eq!(lines.count(), 40);
        let w = Window {
            start_time_s: 2.0,
            end_time_s: 5.9,
            mean: 2.3,
            std: 0.1,
            samples: 40,
        };
        let full = batch_means_se(&case, &["n_star", "rg_star"], w);
        assert!(full.iter().all(Option::is_some));
        assert_eq!(batch_means_se(&record, &["n_star", "rg_star"], w), full);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
