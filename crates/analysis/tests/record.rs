//! The run record: every summary.json published under docs/ reads and writes back byte for
//! byte, and timeseries.csv rows read back as written.

use std::path::{Path, PathBuf};

use floc_analysis::record::{
    DemColumns, RunSummary, SeriesRow, SummaryError, TimeSeries, Window, SCHEMA_VERSION, TIMESERIES_HEADER,
};

fn summaries_under(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            summaries_under(&p, out);
        } else if p.file_name().is_some_and(|n| n == "summary.json") {
            out.push(p);
        }
    }
}

#[test]
fn every_published_summary_reads_and_writes_back_byte_for_byte() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs");
    let mut files = Vec::new();
    summaries_under(&docs, &mut files);
    assert!(files.len() >= 100, "{} summaries under docs/", files.len());
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let s = RunSummary::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        // Written anew, less the fields the older floc that wrote it did not have, the file
        // comes back: no field of it is lost, and each prints as floc printed it.
        let had: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text).unwrap();
        let mut again: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(&s.to_json()).unwrap();
        again.retain(|k, _| had.contains_key(k));
        let again = serde_json::to_string_pretty(&again).unwrap() + "\n";
        assert!(again == text, "{}: written back as\n{again}", f.display());
    }
}

#[test]
fn an_older_summary_reads_and_a_renamed_or_newer_one_is_refused() {
    // An older floc's: no schema_version, none of the later fields.
    let s = RunSummary::parse(r#"{"status":"ok","error":null,"n_star":0.1,"rg_star":1.0,"shape":"thread"}"#)
        .unwrap();
    assert_eq!((s.schema_version, s.n_star, s.steps), (0, Some(0.1), None));
    assert!(s.is_ok() && s.window().is_none());
    // A data field renamed: unreadable, naming it.
    let e = RunSummary::parse(r#"{"status":"ok","error":null,"nstar":0.1,"rg_star":1.0,"shape":"thread"}"#)
        .unwrap_err();
    assert!(e.to_string().contains("missing field `n_star`"), "{e}");
    let newer = format!(
        r#"{{"schema_version":{},"status":"ok","error":null,"n_star":0.1,"rg_star":1.0,"shape":"thread"}}"#,
        SCHEMA_VERSION + 1
    );
    assert!(
        matches!(RunSummary::parse(&newer), Err(SummaryError::NewerSchema(v)) if v == SCHEMA_VERSION + 1)
    );
}

#[test]
fn a_summary_of_a_run_that_never_started_holds_its_identity_alone_on_one_line() {
    let s = RunSummary {
        status: "failed".into(),
        error: Some("cannot write scene.ron".into()),
        scene: Some("shear-cell".into()),
        seed: Some(7),
        steps: Some(0),
        n_star: Some(0.5),
        schema_version: SCHEMA_VERSION,
        ..RunSummary::default()
    };
    let text = s.not_started_json();
    assert_eq!(text.lines().count(), 1);
    let v: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text).unwrap();
    let keys: Vec<&str> = v.keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        [
            "command_line",
            "error",
            "floc_commit",
            "floc_version",
            "scene",
            "scene_file",
            "scene_file_fnv1a64",
            "schema_version",
            "seed",
            "settings",
            "status",
            "steps"
        ]
    );
    assert_eq!(v["seed"], 7);
}

fn row(step: u64, time_s: f64, n_star: f64) -> SeriesRow {
    SeriesRow {
        time_s,
        step,
        dem: Some(DemColumns {
            n_mean: 157.0 * n_star,
            n_star,
            rg_star: 0.25,
            aggregates: 100,
            largest: 3,
            contacts: 40,
        }),
        ke_fluid_j: 1.5e-13,
        ke_solid_j: 2.0e-15,
        ke_solid_rot_j: 0.0,
        max_mach: f64::NAN,
        u_x_mean_fluid_m_per_s: f64::NAN,
        rho_fluid_mean_rel: f64::NAN,
        rho_fluid_max_dev: f64::NAN,
        wall_normal_spread: 0.2875,
    }
}

#[test]
fn rows_are_written_in_the_header_columns_and_read_back() {
    let without = SeriesRow {
        dem: None,
        ..row(0, 0.0, 0.0)
    };
    assert_eq!(
        without.to_line(),
        "0.000000000e0,0,nan,nan,nan,0,0,0,1.500000e-13,2.000000e-15,0.000000e0,NaN,NaN,NaN,NaN,2.875000e-1"
    );
    let mut text = format!("{TIMESERIES_HEADER}\n");
    for k in 0..8u32 {
        text.push_str(&row(10 * u64::from(k), 0.1 * f64::from(k), 0.01 * f64::from(k)).to_line());
        text.push('\n');
    }
    let ts = TimeSeries::parse(&text);
    assert_eq!(ts.columns().join(","), TIMESERIES_HEADER);
    assert!(ts.rows().iter().all(|r| r.len() == ts.columns().len()));
    assert_eq!(ts.to_csv(), text);
    assert_eq!(ts.values("step").unwrap()[3], Some(30.0));
    assert_eq!(ts.last_value("largest"), Some(3.0));
    assert!(ts.values("max_mach").unwrap()[0].unwrap().is_nan());
    assert!(ts.values("no_such_column").is_none());
    // The window 0.2–0.5 s holds samples 2 to 5; a record keeps its columns digit for digit.
    let w = Window {
        start_time_s: 0.2,
        end_time_s: 0.5,
        mean: 0.0,
        std: 0.0,
        samples: 4,
    };
    let cut = ts.within(&w).unwrap().select(&["time_s", "n_star", "absent"]);
    assert_eq!(
        cut.to_csv(),
        "time_s,n_star\n2.000000000e-1,2.000000e-2\n3.000000000e-1,3.000000e-2\n4.000000000e-1,4.000000e-2\n5.000000000e-1,5.000000e-2\n"
    );
    assert!(TimeSeries::parse("step,n_star\n1,2\n").within(&w).is_none());
}
