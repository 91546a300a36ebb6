//! Helpers shared by the end-to-end tests.

use std::process::Command;

/// Runs the `floc` binary: (success, stdout, stderr).
pub fn floc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_floc"))
        .args(args)
        .output()
        .expect("floc runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The `summary.json` of a run folder.
#[allow(dead_code)]
pub fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"))
        .expect("JSON")
}

/// Runs the `floc` binary: (exit code, stdout, stderr).
#[allow(dead_code)]
pub fn floc_code(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_floc"))
        .args(args)
        .output()
        .expect("floc runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `--set`s of the embedded reference cell with 60 sticky primaries (Ad 6e-2) for 600 steps:
/// aggregates that form within a run of a second.
#[allow(dead_code)]
pub const STICKY_CELL_600_STEPS: [&str; 6] = [
    "--set",
    "solids.amount=Count(60)",
    "--set",
    "solids.surface_energy=AdhesionNumber(6e-2)",
    "--set",
    "time.end=Steps(600)",
];
