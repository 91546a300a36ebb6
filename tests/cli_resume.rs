//! End-to-end: checkpoints, `floc resume`, snapshots, and a killed run's outputs.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod common;

/// Runs `floc`: (success, stderr).
fn floc(args: &[&str]) -> (bool, String) {
    let (ok, _, err) = common::floc(args);
    (ok, err)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("floc-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// With [`common::STICKY_CELL_600_STEPS`]: samples, snapshots and checkpoints.
const OUTPUTS: [&str; 8] = [
    "--set",
    "output.sample_interval=3e-5",
    "--set",
    "output.snapshot_interval=Some(3e-4)",
    "--set",
    "output.checkpoint_interval=Some(9e-4)",
    "--set",
    "output.vtk=true",
];

fn run_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["run", "--out", out];
    v.extend_from_slice(&common::STICKY_CELL_600_STEPS);
    v.extend_from_slice(&OUTPUTS);
    v.extend_from_slice(extra);
    v
}

fn summary(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    // Wall-clock figures differ between any two runs.
    v.as_object_mut().unwrap().remove("wall_time_s");
    v.as_object_mut().unwrap().remove("particle_steps_per_s");
    // Counted over the last part of a resumed run, which rebuilds the list as it resumes.
    v.as_object_mut().unwrap().remove("sph_pair_list_builds");
    // The command lines name each run's own folder.
    v.as_object_mut().unwrap().remove("command_line");
    v.as_object_mut().unwrap().remove("resume_command_line");
    v
}

fn full_summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn a_killed_and_resumed_run_equals_the_unbroken_one() {
    let (a, b) = (tmp("unbroken"), tmp("broken"));
    let (ok, err) = floc(&run_args(a.to_str().unwrap(), &[]));
    assert!(ok, "{err}");
    // The same run, "killed" right after step 350 (the last checkpoint was at step 298 or so).
    let (ok, _) = floc(&run_args(b.to_str().unwrap(), &["--stop-after", "350"]));
    assert!(!ok, "the hook exits like a killed run");
    assert!(!b.join("summary.json").exists());
    assert!(b.join("checkpoint.json").exists());
    let cp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("checkpoint.json")).unwrap()).unwrap();
    let wall_before = cp["run"]["wall_before"].as_f64().unwrap();
    let (ok, err) = floc(&["resume", b.to_str().unwrap()]);
    assert!(ok, "{err}");
    // The wall time counts every part of the run, also after a checkpoint of the resumed part.
    let wall = full_summary(&b)["wall_time_s"].as_f64().unwrap();
    assert!(
        wall > wall_before,
        "{wall} s total, {wall_before} s before the break"
    );
    let ts = |d: &Path| std::fs::read_to_string(d.join("timeseries.csv")).unwrap();
    assert_eq!(ts(&a), ts(&b), "timeseries differ");
    assert_eq!(summary(&a), summary(&b));
    // The resumed run's summary names both commands.
    let (sa, sb) = (full_summary(&a), full_summary(&b));
    assert_eq!(sa["resume_command_line"], serde_json::Value::Null);
    assert!(sb["command_line"].as_str().unwrap().contains("--stop-after 350"));
    assert!(sb["resume_command_line"].as_str().unwrap().contains(" resume "));
    let dumps = |d: &Path| {
        let mut v: Vec<_> = std::fs::read_dir(d.join("snapshots"))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        v.sort();
        v
    };
    assert_eq!(dumps(&a), dumps(&b));
    for name in dumps(&a) {
        let (x, y) = (
            std::fs::read(a.join("snapshots").join(&name)).unwrap(),
            std::fs::read(b.join("snapshots").join(&name)).unwrap(),
        );
        assert!(x == y, "snapshot {name:?} differs");
    }
    assert_eq!(
        std::fs::read_to_string(a.join("snapshots.pvd")).unwrap(),
        std::fs::read_to_string(b.join("snapshots.pvd")).unwrap()
    );
}

#[test]
fn the_dump_reads_back_with_its_columns_and_counts() {
    let a = tmp("dump");
    let (ok, err) = floc(&run_args(a.to_str().unwrap(), &["--set", "time.end=Steps(100)"]));
    assert!(ok, "{err}");
    let dump = a.join("snapshots").join("dump.000000100.lammpstrj");
    let text = std::fs::read_to_string(&dump).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // The time first, as LAMMPS writes it with `dump_modify time yes`.
    assert_eq!(lines[0], "ITEM: TIME");
    let dt = full_summary(&a)["dt_s"].as_f64().unwrap();
    let t: f64 = lines[1].parse().unwrap();
    assert!(
        (t - 100.0 * dt).abs() < 1e-9 * t,
        "{t} s after 100 steps of {dt} s"
    );
    let lines = &lines[2..];
    assert_eq!(lines[0], "ITEM: TIMESTEP");
    assert_eq!(lines[1], "100");
    assert_eq!(
        lines[3],
        "882\n294\n60"
            .lines()
            .map(|n| n.parse::<usize>().unwrap())
            .sum::<usize>()
            .to_string()
    );
    assert_eq!(lines[4], "ITEM: BOX BOUNDS pp ff pp");
    assert_eq!(lines[8], "ITEM: ATOMS id type x y z vx vy vz radius aggregate");
    assert_eq!(lines.len(), 9 + 1236);
    let solids = lines[9..]
        .iter()
        .filter(|l| l.split(' ').nth(1) == Some("3"))
        .count();
    assert_eq!(solids, 60);
    // Any reader of the format — ours here — measures the primaries in it.
    let out = Command::new(env!("CARGO_BIN_EXE_floc"))
        .args(["analyse", dump.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["primaries"], 60);
    let vtp = std::fs::read_to_string(a.join("snapshots").join("snap.000000100.vtp")).unwrap();
    assert!(vtp.contains("NumberOfPoints=\"1236\"") && vtp.contains("Name=\"aggregate\""));
}

#[test]
fn a_run_killed_mid_way_leaves_readable_outputs() {
    let a = tmp("kill");
    let mut child = Command::new(env!("CARGO_BIN_EXE_floc"))
        .args(run_args(
            a.to_str().unwrap(),
            &["--set", "time.end=Steps(1000000)"],
        ))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for a checkpoint and a few samples, then kill without warning.
    let t0 = std::time::Instant::now();
    while !a.join("checkpoint.json").exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    child.kill().unwrap();
    child.wait().unwrap();
    let ts = std::fs::read_to_string(a.join("timeseries.csv")).unwrap();
    let cols = ts.lines().next().unwrap().split(',').count();
    assert!(ts.lines().count() > 3);
    for line in ts.lines() {
        assert_eq!(line.split(',').count(), cols, "a torn row: {line}");
    }
    assert!(ts.ends_with('\n'));
    // The checkpoint is whole, and the run resumes from it.
    let cp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(cp["world"]["format"], "floc-checkpoint");
    let (ok, err) = floc(&[
        "resume",
        a.to_str().unwrap(),
        "--stop-after",
        &(cp["world"]["step"].as_u64().unwrap() + 5).to_string(),
    ]);
    assert!(!ok && !err.contains("error"), "{err}");
    // A truncated checkpoint is refused with a clear message.
    let text = std::fs::read_to_string(a.join("checkpoint.json")).unwrap();
    std::fs::write(a.join("checkpoint.json"), &text[..text.len() / 2]).unwrap();
    let (ok, err) = floc(&["resume", a.to_str().unwrap()]);
    assert!(
        !ok && err.contains("is truncated (the JSON ends at line"),
        "{err}"
    );
}

/// Runs `floc` and returns its exit code and stderr.
fn floc_code(args: &[&str]) -> (Option<i32>, String) {
    let (code, _, err) = common::floc_code(args);
    (code, err)
}

#[test]
fn a_checkpoint_holding_nan_or_infinity_is_refused_as_such() {
    let a = tmp("nan");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/dem-pair-jkr.ron");
    let (ok, err) = floc(&[
        "run",
        scene,
        "--out",
        a.to_str().unwrap(),
        "--set",
        "time.end=Steps(40)",
        "--set",
        "output.checkpoint_interval=Some(1e-12)",
    ]);
    assert!(ok, "{err}");
    let path = a.join("checkpoint.json");
    let good = std::fs::read_to_string(&path).unwrap();
    let mut cp: serde_json::Value = serde_json::from_str(&good).unwrap();
    assert!(cp["world"]["particles"]["velocity"][1][0].is_number());
    // serde_json writes a NaN or an infinity as null.
    cp["world"]["particles"]["velocity"][1][0] = serde_json::Value::Null;
    std::fs::write(&path, serde_json::to_string(&cp).unwrap()).unwrap();
    let (code, err) = floc_code(&["resume", a.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("non-finite number at world.particles.velocity[1][0]")
            && err.contains("NaN or infinity")
            && !err.contains("truncated"),
        "{err}"
    );
    // A number too large for a double (an infinity written out in full).
    cp["world"]["particles"]["velocity"][1][0] = serde_json::json!(1.0);
    let text = serde_json::to_string(&cp).unwrap();
    let at = text.find("\"velocity\":[[").unwrap();
    let big = format!(
        "{}\"velocity\":[[1e999{}",
        &text[..at],
        &text[at + 13..].trim_start_matches(|c: char| c != ',')
    );
    std::fs::write(&path, big).unwrap();
    let (code, err) = floc_code(&["resume", a.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("number out of range (an infinity)"), "{err}");
    // The untouched checkpoint still resumes.
    std::fs::write(&path, good).unwrap();
    let (code, err) = floc_code(&["resume", a.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn sigterm_writes_a_checkpoint_and_an_interrupted_summary_and_exits_130() {
    let a = tmp("sigterm");
    // No checkpoints in the scene: the interrupt writes one all the same.
    let child = Command::new(env!("CARGO_BIN_EXE_floc"))
        .args([
            "run",
            "--out",
            a.to_str().unwrap(),
            "--set",
            "solids.amount=Count(60)",
            "--set",
            "time.end=Steps(1000000)",
            "--set",
            "output.sample_interval=3e-5",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let rows = || {
        std::fs::read_to_string(a.join("timeseries.csv"))
            .map(|t| t.lines().count())
            .unwrap_or(0)
    };
    let t0 = std::time::Instant::now();
    while rows() < 4 && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(!a.join("checkpoint.json").exists());
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(out.stdout.is_empty(), "no result line for an unfinished run");
    assert!(
        err.contains("interrupted at step") && err.contains("floc resume"),
        "{err}"
    );
    let s = full_summary(&a);
    assert_eq!(s["status"], "interrupted");
    let cp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("checkpoint.json")).unwrap()).unwrap();
    let step = cp["world"]["step"].as_u64().unwrap();
    assert_eq!(s["steps"], step, "the checkpoint is of the last step");
    let ts = std::fs::read_to_string(a.join("timeseries.csv")).unwrap();
    assert!(ts.ends_with('\n'));
    // And the run continues from it.
    let (ok, err) = floc(&[
        "resume",
        a.to_str().unwrap(),
        "--stop-after",
        &(step + 3).to_string(),
    ]);
    assert!(
        !ok && err.contains(&format!("at step {step} of 1000000")),
        "{err}"
    );
}

#[test]
fn a_resumed_runs_wall_time_counts_the_parts_before_it() {
    // Checkpoints every ~100 steps; killed at 450, so the resumed part (from step ~396) is
    // half as long as the first and writes checkpoints of its own.
    let b = tmp("wall");
    let (ok, _) = floc(&run_args(
        b.to_str().unwrap(),
        &[
            "--set",
            "output.checkpoint_interval=Some(3e-4)",
            "--stop-after",
            "450",
        ],
    ));
    assert!(!ok);
    let cp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("checkpoint.json")).unwrap()).unwrap();
    assert!(cp["world"]["step"].as_u64().unwrap() < 420);
    let wall_before = cp["run"]["wall_before"].as_f64().unwrap();
    let (ok, err) = floc(&["resume", b.to_str().unwrap()]);
    assert!(ok, "{err}");
    let wall = full_summary(&b)["wall_time_s"].as_f64().unwrap();
    assert!(
        wall > wall_before,
        "{wall} s in all, but {wall_before} s before the break"
    );
}

#[test]
fn a_finished_run_extended_by_resume_until_or_steps_equals_the_longer_run() {
    let (a, b, c) = (tmp("long"), tmp("extended-steps"), tmp("extended-until"));
    let end = |n: u64| format!("time.end=Steps({n})");
    let long = end(300);
    let (ok, err) = floc(&run_args(a.to_str().unwrap(), &["--set", &long]));
    assert!(ok, "{err}");
    let dt = full_summary(&a)["dt_s"].as_f64().unwrap();
    let every = (3e-5 / dt).round() as u64;
    assert!(every >= 2, "{every} steps between samples");
    // The short run ends off its sampling grid: its end's own sample is not in the longer run.
    let short = 2 * every + every / 2;
    assert!(!short.is_multiple_of(every) && short < 300);
    let short_end = end(short);
    for d in [&b, &c] {
        let (ok, err) = floc(&run_args(d.to_str().unwrap(), &["--set", &short_end]));
        assert!(ok, "{err}");
        // A finished run checkpoints its end.
        let cp: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("checkpoint.json")).unwrap()).unwrap();
        assert_eq!(cp["world"]["step"], short);
    }
    let ts = |d: &Path| std::fs::read_to_string(d.join("timeseries.csv")).unwrap();
    assert_ne!(ts(&a), ts(&b), "the short run is shorter");
    // A new end before the checkpoint is refused, naming the flag, the value and the bound.
    let (code, err) = floc_code(&["resume", b.to_str().unwrap(), "--steps", "10"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--steps 10") && err.contains(&format!("at least {short} steps")),
        "{err}"
    );
    let (code, err) = floc_code(&["resume", b.to_str().unwrap(), "--until", "1e-9"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--until 1e-9") && err.contains("at least"), "{err}");
    let (code, err) = floc_code(&["resume", b.to_str().unwrap(), "--until", "-1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--until -1: must be a finite time > 0 s"), "{err}");
    // Refusals leave the run as it was.
    assert_eq!(full_summary(&b)["steps"], short);
    let (ok, err) = floc(&["resume", b.to_str().unwrap(), "--steps", "300"]);
    assert!(ok, "{err}");
    // 299.5 steps' time is counted up to 300 steps, as `time.end=Time(..)` would be.
    let until = format!("{:e}", 299.5 * dt);
    let (ok, err) = floc(&["resume", c.to_str().unwrap(), "--until", &until]);
    assert!(ok, "{err}");
    for d in [&b, &c] {
        assert_eq!(ts(&a), ts(d), "timeseries of {} differs", d.display());
        assert_eq!(summary(&a), summary(d), "summary of {}", d.display());
        for name in ["profile.csv", "snapshots.pvd"] {
            assert_eq!(
                std::fs::read_to_string(a.join(name)).unwrap(),
                std::fs::read_to_string(d.join(name)).unwrap(),
                "{name} of {}",
                d.display()
            );
        }
        let names = |d: &Path| {
            let mut v: Vec<_> = std::fs::read_dir(d.join("snapshots"))
                .unwrap()
                .map(|e| e.unwrap().file_name())
                .collect();
            v.sort();
            v
        };
        assert_eq!(names(&a), names(d), "snapshots of {}", d.display());
        for name in names(&a) {
            let (x, y) = (
                std::fs::read(a.join("snapshots").join(&name)).unwrap(),
                std::fs::read(d.join("snapshots").join(&name)).unwrap(),
            );
            assert!(x == y, "snapshot {name:?} of {} differs", d.display());
        }
    }
    // scene.ron records the new end.
    let scene = std::fs::read_to_string(b.join("scene.ron")).unwrap();
    assert!(scene.contains("Steps(300)"), "{scene}");
}

#[test]
fn resume_set_changes_only_how_the_dem_sub_steps() {
    let (a, b, c) = (tmp("set-unbroken"), tmp("set-same"), tmp("set-finer"));
    let (ok, err) = floc(&run_args(a.to_str().unwrap(), &["--set", "time.end=Steps(200)"]));
    assert!(ok, "{err}");
    for d in [&b, &c] {
        let (ok, err) = floc(&run_args(d.to_str().unwrap(), &["--set", "time.end=Steps(100)"]));
        assert!(ok, "{err}");
    }
    let base = full_summary(&a)["dem_substeps"].as_u64().unwrap();
    let fraction = |d: &Path| {
        let scene = std::fs::read_to_string(d.join("scene.ron")).unwrap();
        scene.contains("contact_step_fraction: 0.02,")
    };
    // A key the state fixes is refused, naming it and the keys that may change; the run is kept.
    let (code, err) = floc_code(&["resume", b.to_str().unwrap(), "--set", "solids.friction=0.1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--set solids.friction=0.1") && err.contains("dem.contact_step_fraction"),
        "{err}"
    );
    assert_eq!(full_summary(&b)["steps"], 100);
    // The scene's own value through --set resumes bit for bit as the unbroken run.
    let same = "dem.contact_step_fraction=0.05";
    let (ok, err) = floc(&["resume", b.to_str().unwrap(), "--steps", "200", "--set", same]);
    assert!(ok, "{err}");
    let ts = |d: &Path| std::fs::read_to_string(d.join("timeseries.csv")).unwrap();
    assert_eq!(ts(&a), ts(&b));
    // A finer DEM step: the sub-steps scale as 1 / fraction (to the ceiling), recorded in
    // scene.ron and summary.json.
    let finer = "dem.contact_step_fraction=0.02";
    let (ok, err) = floc(&["resume", c.to_str().unwrap(), "--steps", "200", "--set", finer]);
    assert!(ok, "{err}");
    let n = full_summary(&c)["dem_substeps"].as_u64().unwrap();
    assert!(
        (n as f64 / base as f64 - 2.5).abs() <= 2.5 / base as f64 + 1e-9,
        "{n} sub-steps at 0.02 against {base} at 0.05"
    );
    assert!(fraction(&c) && !fraction(&a));
}

#[test]
fn a_run_from_before_the_wall_normal_spread_resumes_with_it_as_nan_before_the_checkpoint() {
    let (a, b) = (tmp("spread-unbroken"), tmp("spread-old"));
    let (ok, err) = floc(&run_args(a.to_str().unwrap(), &[]));
    assert!(ok, "{err}");
    let (ok, _) = floc(&run_args(b.to_str().unwrap(), &["--stop-after", "350"]));
    assert!(!ok, "the hook exits like a killed run");
    // Make b as an older floc wrote it: no spread column, no spread series in the checkpoint.
    let ts_path = b.join("timeseries.csv");
    let old: String = std::fs::read_to_string(&ts_path)
        .unwrap()
        .lines()
        .map(|l| format!("{}\n", &l[..l.rfind(',').unwrap()]))
        .collect();
    std::fs::write(&ts_path, old).unwrap();
    let cp_path = b.join("checkpoint.json");
    let mut cp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cp_path).unwrap()).unwrap();
    let series = cp["run"]["series"].as_object_mut().expect("the run's series");
    assert!(
        series.remove("spreads").is_some(),
        "the checkpoint holds the spreads"
    );
    let checkpoint_step = cp["world"]["step"].as_u64().expect("the checkpoint's step");
    std::fs::write(&cp_path, serde_json::to_string(&cp).unwrap()).unwrap();
    let (ok, err) = floc(&["resume", b.to_str().unwrap()]);
    assert!(ok, "{err}");
    let rows = |d: &Path| -> Vec<Vec<String>> {
        std::fs::read_to_string(d.join("timeseries.csv"))
            .unwrap()
            .lines()
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let (ra, rb) = (rows(&a), rows(&b));
    assert_eq!(ra[0], rb[0], "the header has the new column");
    assert_eq!(ra[0].last().unwrap(), "wall_normal_spread");
    assert_eq!(ra.len(), rb.len());
    let mut nan_rows = 0;
    for (x, y) in ra.iter().zip(&rb).skip(1) {
        assert_eq!(x.len(), y.len(), "every row has every column");
        // All but the spread as in the unbroken run; the spread NaN up to the checkpoint, then
        // the unbroken run's.
        assert_eq!(x[..x.len() - 1], y[..y.len() - 1]);
        let spread: f64 = x.last().unwrap().parse().unwrap();
        assert!((0.0..0.5).contains(&spread), "spread {spread}");
        if y.last().unwrap() == "nan" {
            nan_rows += 1;
            assert!(y[1].parse::<u64>().unwrap() <= checkpoint_step);
        } else {
            assert_eq!(x.last(), y.last());
        }
    }
    assert!(
        nan_rows > 1 && nan_rows < ra.len() - 2,
        "{nan_rows} NaN rows of {}",
        ra.len()
    );
}
