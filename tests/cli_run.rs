//! End-to-end: `floc run` on DEM-only scenes, its outputs, and its failures.

mod common;
use common::{floc, floc_code, summary};

use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("floc-run-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Checks that summary.json's ⟨n⟩ is the steady-window mean or, not steady, the mean over the
/// last quarter of timeseries.csv (at least 4 samples); returns it.
fn assert_n_mean_is_its_window_mean(out: &std::path::Path) -> f64 {
    let s = summary(out);
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let n: Vec<f64> = ts
        .lines()
        .skip(1)
        .map(|r| r.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let want = if s["steady"] == true {
        s["steady_window"]["mean"].as_f64().unwrap()
    } else {
        let q = &n[n.len() - n.len() / 4..];
        assert!(q.len() >= 4, "{} samples", n.len());
        assert_eq!(s["average_window"]["samples"], q.len());
        q.iter().sum::<f64>() / q.len() as f64
    };
    assert!(
        (s["n_mean"].as_f64().unwrap() - want).abs() < 1e-5,
        "{} vs {want}",
        s["n_mean"]
    );
    want
}

fn scene(name: &str) -> String {
    format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn dem_pair_run_writes_the_contract_outputs() {
    let out = tmp("pair");
    let (ok, _, err) = floc(&["run", &scene("dem-pair-jkr.ron"), "--out", out.to_str().unwrap()]);
    assert!(ok, "{err}");
    let s = summary(&out);
    for key in [
        "steps",
        "sim_time_s",
        "wall_time_s",
        "particles",
        "particle_steps_per_s",
        "vector_unit",
        "re",
        "ad",
        "mach",
        "dt_s",
        "dem_substeps",
        "dem_coasted_fraction",
        "n_mean",
        "n_star",
        "rg_star",
        "regime",
        "shape",
        "steady",
    ] {
        assert!(s.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(s["status"], "ok");
    assert_eq!(s["particles"]["solid"], 2);
    assert_eq!(s["particles"]["total"], 2);
    // The pair met, stuck for a while and broke free: two lone primaries at the end.
    assert_eq!(s["aggregates"], 2);
    // The contact loop's counts: one evaluation a sub-step (and the first), the one pair listed
    // throughout, touching for part of the run, its JKR radius from the table (its scaled
    // overlap stays below the table's end, Δ = 63, so no Newton step is taken).
    let c = &s["dem_per_evaluation"];
    let evaluations = c["evaluations"].as_u64().unwrap();
    let substeps = s["steps"].as_u64().unwrap() * s["dem_substeps"].as_u64().unwrap();
    assert!(
        evaluations >= substeps,
        "{evaluations} evaluations in {substeps} sub-steps"
    );
    let (listed, touching) = (
        c["listed_pairs"].as_f64().unwrap(),
        c["touching_pairs"].as_f64().unwrap(),
    );
    assert!(listed <= 1.0 && touching > 0.0 && touching < listed, "{c}");
    assert_eq!(c["jkr_newton_steps"].as_f64().unwrap(), 0.0, "{c}");
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let rows: Vec<&str> = ts.lines().collect();
    assert!(rows[0].starts_with("time_s,step,n_mean,n_star,rg_star,aggregates,largest"));
    assert!(rows.len() > 900, "{} rows", rows.len());
    assert!(
        rows.iter().skip(1).any(|r| r.split(',').nth(5) == Some("1")),
        "never one aggregate: no contact"
    );
    assert!(out.join("scene.ron").exists());
    assert_n_mean_is_its_window_mean(&out);
}

#[test]
fn overrides_apply_and_bad_ones_are_refused() {
    let out = tmp("override");
    let (ok, _, err) = floc(&[
        "run",
        &scene("dem-pair-jkr.ron"),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.end=Steps(50)",
    ]);
    assert!(ok, "{err}");
    let s = summary(&out);
    assert_eq!(s["steps"], 50);
    let (ok, _, err) = floc(&[
        "run",
        &scene("dem-pair-jkr.ron"),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.dt=Fixed(1e-3)",
    ]);
    assert!(
        !ok && err.contains("time.dt") && err.contains("contact bound"),
        "{err}"
    );
}

#[test]
fn a_failing_run_names_step_particle_and_quantity_and_keeps_its_outputs() {
    // A primary flying at a wall with wall contact off leaves the channel.
    let dir = tmp("fail");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("escape.ron");
    std::fs::write(
        &path,
        r#"(
    domain: (size: (3e-5, 3e-5, 3e-5), periodic: (true, false, true)),
    fluid: None,
    walls: Some((top: AtRest)),
    solids: Some((
        amount: Count(1),
        adhesion: Hertz,
        wall_contact: (enabled: false),
        placement: Explicit([(position: (1.5e-5, 1.5e-5, 1.5e-5), velocity: (0.0, -1.0, 0.0))]),
    )),
    time: (end: Steps(100000)),
    output: (sample_interval: 1e-7),
)"#,
    )
    .unwrap();
    let out = dir.join("out");
    let (code, stdout, err) = floc_code(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(3), "a guard stop exits 3: {err}");
    assert!(stdout.is_empty(), "no result line for a failed run: {stdout}");
    assert!(
        err.contains("step") && err.contains("solid particle 0") && err.contains("bottom wall"),
        "{err}"
    );
    let s = summary(&out);
    assert_eq!(s["status"], "failed");
    assert!(s["error"].as_str().unwrap().contains("left the channel"));
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert!(ts.lines().count() > 10, "the samples before the failure are kept");
}

#[test]
fn fluid_only_run_writes_the_profile() {
    let out = tmp("couette");
    let (ok, _, err) = floc(&[
        "run",
        &scene("couette.ron"),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.end=Steps(200)",
        "--set",
        "time.until_steady=false",
    ]);
    assert!(ok, "{err}");
    let prof = std::fs::read_to_string(out.join("profile.csv")).unwrap();
    let rows: Vec<&str> = prof.lines().collect();
    assert_eq!(rows[0], "y_m,u_x_m_per_s,count");
    assert_eq!(rows.len(), 11, "10 bins");
    let s = summary(&out);
    assert_eq!(s["particles"]["fluid"], 882);
    assert_eq!(s["particles"]["wall"], 294);
    // The liquid stays weakly compressible: the mean density of the closed cell stays within
    // Ma² = 5.6e-3 of ρ0 (Ma = 0.075), the density variation of a weakly compressible flow.
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let header: Vec<&str> = ts.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|&c| c == "rho_fluid_mean_rel")
        .expect("rho_fluid_mean_rel column");
    for r in ts.lines().skip(1) {
        let d: f64 = r.split(',').nth(col).unwrap().parse().unwrap();
        assert!(d.abs() < 5.6e-3, "mean fluid density off ρ0 by {d}");
    }
    assert!((s["re"].as_f64().unwrap() - 15.0).abs() < 1e-9);
    // The top wall drags the fluid: after 200 steps the top bin moves, the bottom one barely.
    let u = |k: usize| rows[k].split(',').nth(1).unwrap().parse::<f64>().unwrap();
    assert!(u(10) > 10.0 * u(1).abs(), "top {} vs bottom {}", u(10), u(1));
}

#[test]
fn a_blow_up_stops_with_step_particle_and_quantity_and_keeps_the_files() {
    // Six times the acoustic bound, allowed by check_bounds: false, must blow up and say so.
    let out = tmp("blow");
    let (code, _, err) = floc_code(&[
        "run",
        &scene("couette.ron"),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.dt=Fixed(2e-5)",
        "--set",
        "time.check_bounds=false",
        "--set",
        "time.end=Steps(20000)",
    ]);
    assert_eq!(code, Some(3), "a guard stop exits 3: {err}");
    assert!(
        err.contains("above the acoustic bound"),
        "the risk is warned: {err}"
    );
    assert!(
        err.contains("step ") && err.contains("Fluid particle") && err.contains("density"),
        "{err}"
    );
    let s = summary(&out);
    assert_eq!(s["status"], "failed");
    assert!(s["steps"].as_u64().unwrap() < 20000);
    assert!(
        std::fs::read_to_string(out.join("timeseries.csv"))
            .unwrap()
            .lines()
            .count()
            >= 2
    );
    assert!(out.join("profile.csv").exists());
}

#[test]
fn an_unsteady_run_reports_the_last_quarter_mean_of_its_samples() {
    // 2000 steps of the reference cell (6 ms, 2 shear strains): far from steady.
    let out = tmp("unsteady");
    let (ok, _, err) = floc(&[
        "run",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.end=Steps(2000)",
        "--set",
        "output.sample_interval=2e-4",
    ]);
    assert!(ok, "{err}");
    let s = summary(&out);
    assert_eq!(s["steady"], false);
    let want = assert_n_mean_is_its_window_mean(&out);
    let primaries = s["particles"]["solid"].as_f64().unwrap();
    assert!((s["n_star"].as_f64().unwrap() - want / primaries).abs() < 1e-7);
}

/// FNV-1a 64, written out again here from its definition.
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

#[test]
fn a_finished_run_prints_its_result_and_names_version_command_and_scene() {
    let out = tmp("result");
    let path = scene("dem-pair-jkr.ron");
    let (code, stdout, err) = floc_code(&[
        "run",
        &path,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "time.end=Steps(300)",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let s = summary(&out);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "one result line: {stdout}");
    let want = format!(
        "floc: done: n* = {:.4e}, regime {}, {}, ",
        s["n_star"].as_f64().unwrap(),
        s["regime"].as_str().unwrap(),
        if s["steady"] == true {
            "steady"
        } else {
            "not steady"
        }
    );
    assert!(lines[0].starts_with(&want), "{} vs {want}", lines[0]);
    assert!(
        lines[0].contains(" s wall; ") && lines[0].ends_with("summary.json"),
        "{}",
        lines[0]
    );
    assert_eq!(s["schema_version"], 1);
    assert_eq!(s["floc_version"], env!("CARGO_PKG_VERSION"));
    // The commit it was built from: 12 hex digits (with -dirty from a modified tree), or
    // `unknown` outside a git checkout.
    let commit = s["floc_commit"].as_str().expect("floc_commit");
    let hex = commit.strip_suffix("-dirty").unwrap_or(commit);
    assert!(
        commit == "unknown" || (hex.len() == 12 && hex.chars().all(|c| c.is_ascii_hexdigit())),
        "{commit}"
    );
    let cl = s["command_line"].as_str().unwrap();
    assert!(
        cl.contains(" run ") && cl.contains(&path) && cl.contains("'time.end=Steps(300)'"),
        "{cl}"
    );
    assert_eq!(s["scene_file"], path);
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        s["scene_file_fnv1a64"],
        format!("{:016x}", fnv1a64(text.as_bytes()))
    );
}

#[test]
fn bad_input_exits_2_and_help_lists_the_codes() {
    let (code, _, err) = floc_code(&[
        "run",
        "--set",
        "solids.diameter=-1e-6",
        "--out",
        tmp("bad").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("solids.diameter"), "{err}");
    assert!(!tmp("bad").exists(), "a refused scene writes nothing");
    let (code, _, err) = floc_code(&["run", "/no/such/scene.ron"]);
    assert_eq!(
        (code, err.contains("cannot read scene")),
        (Some(2), true),
        "{err}"
    );
    let (code, _, _) = floc_code(&["run", "--threads", "many"]);
    assert_eq!(code, Some(2));
    let (code, _, _) = floc_code(&["run", "--threads", "0", "--out", tmp("t0").to_str().unwrap()]);
    assert_eq!(code, Some(2));
    let (code, _, _) = floc_code(&["check", "--set", "walls.top=Reynolds(-1.0)"]);
    assert_eq!(code, Some(2));
    let (code, _, _) = floc_code(&["resume", tmp("nothing-here").to_str().unwrap()]);
    assert_eq!(code, Some(2));
    let (code, help, _) = floc_code(&["--help"]);
    assert_eq!(code, Some(0));
    for want in ["Exit codes:", "2    bad input", "3    a run stopped by a guard"] {
        assert!(help.contains(want), "floc --help lacks `{want}`:\n{help}");
    }
}

#[test]
fn a_folder_holding_another_run_is_refused_and_force_removes_only_flocs_files() {
    let out = tmp("reuse");
    let o = out.to_str().unwrap();
    let pair = scene("dem-pair-jkr.ron");
    let first = [
        "run",
        &pair,
        "--out",
        o,
        "--set",
        "time.end=Steps(200)",
        "--set",
        "output.snapshot_interval=Some(1e-5)",
        "--set",
        "output.checkpoint_interval=Some(1e-5)",
    ];
    let (code, _, err) = floc_code(&first);
    assert_eq!(code, Some(0), "{err}");
    let dumps = |o: &std::path::Path| -> usize {
        std::fs::read_dir(o.join("snapshots")).map_or(0, |d| {
            d.filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with("dump.")
            })
            .count()
        })
    };
    assert!(dumps(&out) > 1 && out.join("checkpoint.json").exists());
    // The researcher's own files beside the outputs.
    std::fs::write(out.join("notes.txt"), "keep me").unwrap();
    std::fs::write(out.join("snapshots").join("picked.png"), "keep me too").unwrap();
    let second = ["run", &pair, "--out", o, "--set", "time.end=Steps(50)"];
    let (code, _, err) = floc_code(&second);
    assert_eq!(code, Some(2), "{err}");
    for want in [
        "another run's outputs",
        "summary.json",
        "checkpoint.json",
        "timeseries.csv",
        "snapshots/",
        "--force",
    ] {
        assert!(err.contains(want), "`{want}` not in: {err}");
    }
    assert_eq!(summary(&out)["steps"], 200, "the old run untouched");
    let mut forced = second.to_vec();
    forced.push("--force");
    let (code, _, err) = floc_code(&forced);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(summary(&out)["steps"], 50);
    assert_eq!(dumps(&out), 0, "the old dumps are gone");
    assert!(
        !out.join("checkpoint.json").exists(),
        "the old checkpoint is gone"
    );
    assert!(!out.join("snapshots.pvd").exists());
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "keep me");
    assert!(out.join("snapshots").join("picked.png").exists());
    // So `floc resume` cannot continue the old run.
    let (code, _, err) = floc_code(&["resume", o]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("cannot read checkpoint"), "{err}");
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let last: u64 = ts
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(last, 50, "the timeseries is the new run's alone");
}

#[test]
fn run_until_and_steps_set_the_end_as_time_end_does() {
    let (by_flag, by_set) = (tmp("until-flag"), tmp("until-set"));
    let (ok, _, err) = floc(&[
        "run",
        "--out",
        by_flag.to_str().unwrap(),
        "--until",
        "1e-4",
        "--threads",
        "1",
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = floc(&[
        "run",
        "--out",
        by_set.to_str().unwrap(),
        "--set",
        "time.end=Time(1e-4)",
        "--threads",
        "1",
    ]);
    assert!(ok, "{err}");
    let read = |d: &PathBuf, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    assert_eq!(read(&by_flag, "timeseries.csv"), read(&by_set, "timeseries.csv"));
    assert_eq!(read(&by_flag, "scene.ron"), read(&by_set, "scene.ron"));
    let steps = tmp("steps-flag");
    let (ok, _, err) = floc(&["run", "--out", steps.to_str().unwrap(), "--steps", "7"]);
    assert!(ok, "{err}");
    assert_eq!(summary(&steps)["steps"], 7);
    // A bad end, or two ends, is bad input naming the flag.
    for (args, want) in [
        (vec!["--until", "-1"], "--until -1: must be a finite time > 0 s"),
        (vec!["--until", "nan"], "--until NaN: must be a finite time > 0 s"),
        (vec!["--steps", "0"], "--steps 0: must be at least 1"),
        (
            vec!["--steps", "5", "--set", "time.end=Time(1.0)"],
            "--steps and --set time.end=Time(1.0) both set the end",
        ),
    ] {
        let out = tmp("bad-end");
        let mut a = vec!["run", "--out", out.to_str().unwrap()];
        a.extend(args);
        let (code, _, err) = floc_code(&a);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains(want), "{err}");
        assert!(!out.exists(), "a refused run wrote {}", out.display());
    }
    for d in [by_flag, by_set, steps] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_run_too_short_for_until_steady_is_warned_of_before_it_starts() {
    let out = tmp("short-steady");
    let (ok, _, err) = floc(&[
        "run",
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "5",
        "--until-steady",
    ]);
    assert!(ok, "{err}");
    let first = err.lines().next().unwrap_or_default();
    assert!(
        first.starts_with("warning: --until-steady cannot stop this run")
            && first.contains("after 50 strains, over a window of at least 200 (250 in all)"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_run_with_one_primary_has_no_regime() {
    let out = tmp("one-primary");
    let (ok, stdout, err) = floc(&[
        "run",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "solids.amount=Count(1)",
        "--steps",
        "5",
    ]);
    assert!(ok, "{err}");
    assert!(
        stdout.contains("n* = 1.0000e0, regime n/a (fewer than 2 primaries),"),
        "{stdout}"
    );
    let s = summary(&out);
    assert_eq!(s["regime"], serde_json::Value::Null, "{s}");
    assert_eq!(s["n_star"], 1.0);
    let _ = std::fs::remove_dir_all(out);
}
