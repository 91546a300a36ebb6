//! A finished case's record: what a published map keeps of each case so that the map can be
//! regenerated, and extended, on a machine that never ran it. A record is a case folder with
//! only the small files the sweep's tables read: scene-in.ron (the case's identity), summary.json
//! (its outcome and cost) and timeseries.csv cut to the rows of the window n* is averaged over
//! and to the columns the tables and the page's prose read (the batch-means errors of n* and
//! R_g* come out the same from it). A sweep into a folder seeded with records keeps them as
//! finished cases: `scripts/paper-maps.sh` seeds its sweeps from docs/maps/cases/.

use std::io;
use std::path::Path;

use super::{RunSummary, TimeSeries, Window, SUMMARY_FILE, TIMESERIES_FILE};

/// The scene file of a sweep's case folder: its identity.
pub const CASE_SCENE_FILE: &str = "scene-in.ron";

/// The time-series columns a record keeps (those present in the case's file).
pub const KEPT_COLUMNS: [&str; 6] = [
    "time_s",
    "step",
    "n_star",
    "rg_star",
    "largest",
    "wall_normal_spread",
];

/// `e` with `what` before its message.
fn context(e: io::Error, what: String) -> io::Error {
    io::Error::new(e.kind(), format!("{what}: {e}"))
}

/// The case folders under `dir`, sorted by name.
fn folders(dir: &Path) -> Vec<std::path::PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut dirs: Vec<_> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    dirs.sort();
    dirs
}

/// Writes the record of every finished case under `sweep/cases/` to `to/<case>/`, replacing
/// an older record of the same case; cases that failed or have not finished are left out, and
/// records of cases not in the sweep are kept. Returns the number of records written.
pub fn write_records(sweep: &Path, to: &Path) -> io::Result<usize> {
    let mut written = 0;
    for dir in folders(&sweep.join("cases")) {
        let Some(Ok(summary)) = RunSummary::read(&dir) else {
            continue;
        };
        if !summary.is_ok() || !dir.join(CASE_SCENE_FILE).is_file() {
            continue;
        }
        let name = dir
            .file_name()
            .ok_or_else(|| io::Error::other("a case folder without a name"))?;
        let record = to.join(name);
        if record.exists() {
            std::fs::remove_dir_all(&record)
                .map_err(|e| context(e, format!("cannot clear {}", record.display())))?;
        }
        std::fs::create_dir_all(&record)?;
        for file in [CASE_SCENE_FILE, SUMMARY_FILE] {
            std::fs::copy(dir.join(file), record.join(file))
                .map_err(|e| context(e, format!("cannot copy {}", dir.join(file).display())))?;
        }
        if let Ok(series) = TimeSeries::read(&dir) {
            std::fs::write(
                record.join(TIMESERIES_FILE),
                record_series(&series, summary.window()).to_csv(),
            )?;
        }
        written += 1;
    }
    Ok(written)
}

/// What one record says a case cost: its folder's name, status, steps, step Δt (s) and wall
/// time (s), from its summary.json.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordCost {
    /// The case folder's name.
    pub case: String,
    /// The run's status.
    pub status: String,
    /// Outer steps run.
    pub steps: u64,
    /// The outer step, s.
    pub dt: f64,
    /// Wall time, s.
    pub wall: f64,
}

/// The cost of every record under `records` whose summary gives steps, Δt and wall time
/// (sorted by case name): the published cells' cost, whichever run made each.
pub fn record_costs(records: &Path) -> Vec<RecordCost> {
    let mut out = Vec::new();
    for dir in folders(records) {
        let Some(Ok(s)) = RunSummary::read(&dir) else {
            continue;
        };
        let (Some(steps), Some(dt), Some(wall)) = (s.steps, s.dt_s, s.wall_time_s) else {
            continue;
        };
        let case = dir.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
        out.push(RecordCost {
            case,
            status: s.status,
            steps,
            dt,
            wall,
        });
    }
    out
}

/// A record's time series: the rows of `series` within `window` (all rows without one, or
/// without a `time_s` column), in the [`KEPT_COLUMNS`] it has, each value as written.
pub fn record_series(series: &TimeSeries, window: Option<Window>) -> TimeSeries {
    let within = window.and_then(|w| series.within(&w));
    within.as_ref().unwrap_or(series).select(&KEPT_COLUMNS)
}
