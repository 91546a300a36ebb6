//! A finished case's record: what a published map keeps of each case so that the map can be
//! regenerated, and extended, on a machine that never ran it. A record is a case folder with
//! only the small files the sweep's tables read: scene-in.ron (the case's identity), summary.json
//! (its outcome and cost) and timeseries.csv cut to the rows of the window n* is averaged over
//! and to the columns the tables and the page's prose read (the batch-means errors of n* and
//! R_g* come out the same from it). A sweep into a folder seeded with records keeps them as
//! finished cases: `scripts/paper-maps.sh` seeds its sweeps from docs/maps/cases/.

use std::path::Path;

use anyhow::{Context, Result};
use floc_analysis::record::{TimeSeries, Window, TIMESERIES_FILE};

use super::state::read_summary;

/// The time-series columns a record keeps (those present in the case's file).
const KEPT_COLUMNS: [&str; 6] = [
    "time_s",
    "step",
    "n_star",
    "rg_star",
    "largest",
    "wall_normal_spread",
];

/// Writes the record of every finished case under `sweep/cases/` to `to/<case>/`, replacing
/// an older record of the same case; cases that failed or have not finished are left out, and
/// records of cases not in the sweep are kept. Returns the number of records written.
pub fn write_records(sweep: &Path, to: &Path) -> Result<usize> {
    let cases = sweep.join("cases");
    let mut written = 0;
    let Ok(entries) = std::fs::read_dir(&cases) else {
        return Ok(0);
    };
    let mut dirs: Vec<_> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    dirs.sort();
    for dir in dirs {
        let Some(Ok(summary)) = read_summary(&dir) else {
            continue;
        };
        if !summary.is_ok() || !dir.join("scene-in.ron").is_file() {
            continue;
        }
        let name = dir.file_name().context("a case folder without a name")?;
        let record = to.join(name);
        if record.exists() {
            std::fs::remove_dir_all(&record).with_context(|| format!("cannot clear {}", record.display()))?;
        }
        std::fs::create_dir_all(&record)?;
        for file in ["scene-in.ron", "summary.json"] {
            std::fs::copy(dir.join(file), record.join(file))
                .with_context(|| format!("cannot copy {}", dir.join(file).display()))?;
        }
        if let Ok(series) = TimeSeries::read(&dir) {
            std::fs::write(
                record.join(TIMESERIES_FILE),
                cut_series(&series, summary.window()),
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
    pub case: String,
    pub status: String,
    pub steps: u64,
    pub dt: f64,
    pub wall: f64,
}

/// The cost of every record under `records` whose summary gives steps, Δt and wall time
/// (sorted by case name): the published cells' cost, whichever run made each.
pub fn record_costs(records: &Path) -> Result<Vec<RecordCost>> {
    let Ok(entries) = std::fs::read_dir(records) else {
        return Ok(Vec::new());
    };
    let mut dirs: Vec<_> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
    dirs.sort();
    let mut out = Vec::new();
    for dir in dirs {
        let Some(Ok(s)) = read_summary(&dir) else {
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
    Ok(out)
}

/// The rows of `series` within `window` (all rows without one, or without a `time_s` column),
/// in the [`KEPT_COLUMNS`] it has, as a timeseries.csv: values copied digit for digit.
fn cut_series(series: &TimeSeries, window: Option<Window>) -> String {
    let within = window.and_then(|w| series.within(&w));
    within.as_ref().unwrap_or(series).select(&KEPT_COLUMNS).to_csv()
}

#[cfg(test)]
mod tests {
    use super::super::state::batch_means_se;
    use super::*;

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
