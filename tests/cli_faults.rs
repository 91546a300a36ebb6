//! End-to-end: faults in writing a run's files. The fault is a real one: a file-size limit
//! (`ulimit -f`, with SIGXFSZ ignored as a shell passes it on), under which a write beyond the
//! limit fails with EFBIG as a write to a full disk fails with ENOSPC. Each fault names the
//! file, leaves what was written before whole, and a run still writes its summary.

mod common;
use common::{floc, summary};

use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("floc-faults-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `floc ARGS` with files limited to `kib` KiB: (exit code, stderr).
fn floc_limited(kib: u64, args: &[&str]) -> (Option<i32>, String) {
    let out = std::process::Command::new("bash")
        .arg("-c")
        .arg(format!("trap '' XFSZ; ulimit -f {kib}; exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_floc"))
        .args(args)
        .output()
        .expect("bash runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A run of the reference cell sampled every step: about 160 bytes of timeseries.csv a step.
const EVERY_STEP: [&str; 4] = ["--set", "output.sample_interval=3e-6", "--threads", "1"];

fn read(dir: &Path, file: &str) -> Vec<u8> {
    std::fs::read(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

#[test]
fn a_run_whose_disk_fills_names_the_file_and_still_writes_its_summary() {
    let out = tmp("run");
    let mut args = vec!["run", "--out", out.to_str().unwrap(), "--steps", "600"];
    args.extend(EVERY_STEP);
    // 600 rows are about 100 KiB: the limit stops timeseries.csv at 64 KiB.
    let (code, err) = floc_limited(64, &args);
    let ts = out.join("timeseries.csv");
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!("cannot write {}", ts.display())) && err.contains("File too large"),
        "{err}"
    );
    let s = summary(&out);
    assert_eq!(s["status"], "failed");
    assert!(
        s["error"]
            .as_str()
            .unwrap()
            .contains(&format!("cannot write {}", ts.display())),
        "{s}"
    );
    // What was written stays, and the file ends with a whole row.
    let text = String::from_utf8(read(&out, "timeseries.csv")).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert!(rows.len() > 100 && text.ends_with('\n'), "{} rows", rows.len());
    let columns = rows[0].split(',').count();
    assert!(rows.iter().all(|r| r.split(',').count() == columns));
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_resume_that_cannot_rewrite_its_files_leaves_the_run_folder_as_it_was() {
    let dir = tmp("resume");
    let mut args = vec![
        "run",
        "--out",
        dir.to_str().unwrap(),
        "--steps",
        "600",
        "--set",
        "output.checkpoint_interval=Some(1.0)",
    ];
    args.extend(EVERY_STEP);
    let (ok, _, err) = floc(&args);
    assert!(ok, "{err}");
    let files = [
        "timeseries.csv",
        "scene.ron",
        "summary.json",
        "checkpoint.json",
        "profile.csv",
    ];
    let before: Vec<Vec<u8>> = files.iter().map(|f| read(&dir, f)).collect();
    // timeseries.csv (about 92 KiB) is rewritten first: the limit stops that at 64 KiB. An
    // in-place rewrite would have cut the file there (and written the new end into scene.ron).
    let (code, err) = floc_limited(
        64,
        &[
            "resume",
            dir.to_str().unwrap(),
            "--steps",
            "700",
            "--threads",
            "1",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!("cannot write {}", dir.join("timeseries.csv").display())),
        "{err}"
    );
    for (f, old) in files.iter().zip(&before) {
        assert!(read(&dir, f) == *old, "{f} changed");
    }
    assert!(!dir.join("timeseries.tmp").exists() && !dir.join("scene.tmp").exists());
    // The folder resumes as if the fault had never been.
    let (ok, _, err) = floc(&[
        "resume",
        dir.to_str().unwrap(),
        "--steps",
        "700",
        "--threads",
        "1",
    ]);
    assert!(ok, "{err}");
    assert_eq!(summary(&dir)["steps"], 700);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_checkpoint_that_cannot_be_written_keeps_the_last_one_and_the_summary_says_so() {
    let dir = tmp("checkpoint");
    let mut args = vec![
        "run",
        "--out",
        dir.to_str().unwrap(),
        "--steps",
        "600",
        "--set",
        "output.checkpoint_interval=Some(1.0)",
    ];
    args.extend(EVERY_STEP);
    let (ok, _, err) = floc(&args);
    assert!(ok, "{err}");
    let checkpoint = read(&dir, "checkpoint.json");
    assert!(checkpoint.len() > 400 << 10, "{} bytes", checkpoint.len());
    // 300 KiB: the time series fits, the checkpoint at the new end (about 670 KiB) does not.
    let (code, err) = floc_limited(
        300,
        &[
            "resume",
            dir.to_str().unwrap(),
            "--steps",
            "700",
            "--threads",
            "1",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    let cp = dir.join("checkpoint.json");
    assert!(err.contains(&format!("cannot write {}", cp.display())), "{err}");
    assert!(
        read(&dir, "checkpoint.json") == checkpoint,
        "the last checkpoint changed"
    );
    let s = summary(&dir);
    assert_eq!(s["status"], "failed");
    assert!(s["error"].as_str().unwrap().contains("checkpoint.json"), "{s}");
    // The summary is of the run's whole state, not of an empty one.
    assert_eq!(s["steps"], 700);
    assert!(s["n_star"].as_f64().unwrap() > 0.0, "{s}");
    // From the checkpoint that stayed, the run goes on to its end.
    let (ok, _, err) = floc(&[
        "resume",
        dir.to_str().unwrap(),
        "--steps",
        "700",
        "--threads",
        "1",
    ]);
    assert!(ok, "{err}");
    assert_eq!(summary(&dir)["status"], "ok");
    let _ = std::fs::remove_dir_all(dir);
}
