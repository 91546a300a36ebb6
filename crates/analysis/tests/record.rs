//! The run record: every summary.json published under docs/ reads and writes back byte for
//! byte.

use std::path::{Path, PathBuf};

use floc_analysis::record::{RunSummary, SummaryError, SCHEMA_VERSION};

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
