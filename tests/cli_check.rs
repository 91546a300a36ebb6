//! End-to-end: `floc check` on the embedded default and on bad scenes.

mod common;
use common::floc;

#[test]
fn check_default_scene_prints_groups_counts_and_binding_bound() {
    let (ok, out, err) = floc(&["check"]);
    assert!(ok, "{err}");
    assert!(out.contains("Re   = 15.000"), "{out}");
    assert!(out.contains("Ad   = 6.000e-4"), "{out}");
    assert!(
        out.contains("fluid = 882, wall = 294, solid = 157, total = 1333"),
        "{out}"
    );
    assert!(out.contains("bound by: acoustic"), "{out}");
    assert!(out.contains("active modules:"), "{out}");
}

#[test]
fn check_the_scene_file_equals_the_embedded_default() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/shear-cell.ron");
    let (ok, out, err) = floc(&["check", path]);
    assert!(ok, "{err}");
    assert_eq!(out, floc(&["check"]).1);
}

#[test]
fn check_warns_on_mach_and_refuses_bad_values() {
    let (ok, out, _) = floc(&["check", "--set", "walls.top=Reynolds(150.0)"]);
    assert!(ok);
    assert!(out.contains("Mach number 0.750 is above 0.1"), "{out}");

    let (ok, _, err) = floc(&["check", "--set", "solids.diameter=-1e-6"]);
    assert!(!ok);
    assert!(err.contains("solids.diameter") && err.contains("> 0"), "{err}");

    let dir = std::env::temp_dir().join(format!("floc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.ron");
    std::fs::write(&bad, "(fluid: Some((viscosty: 1e-3)))").unwrap();
    let (ok, _, err) = floc(&["check", bad.to_str().unwrap()]);
    assert!(!ok);
    assert!(err.contains("viscosty"), "{err}");
    let (ok, _, err) = floc(&["check", dir.join("missing.ron").to_str().unwrap()]);
    assert!(!ok && err.contains("cannot read scene"), "{err}");
}

#[test]
fn check_json_is_machine_readable() {
    let (ok, out, err) = floc(&["check", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["counts"]["total"], 1333);
    assert_eq!(v["binding"], "acoustic");
}

#[test]
fn check_settings_reference_applies_the_bundle_after_the_overrides_and_refuses_its_keys() {
    // After --set: the reference modulus follows the wall speed the override gives.
    let (ok, out, err) = floc(&[
        "check",
        "--settings",
        "reference",
        "--set",
        "walls.top=Reynolds(150.0)",
        "--json",
    ]);
    assert!(ok, "{err}");
    let d: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(d["wall_impact_overlap"].as_f64().unwrap() <= 0.5, "{out}");
    let (ok, out, _) = floc(&["check", "--settings", "reference"]);
    assert!(ok);
    assert!(out.contains("settings: reference"), "{out}");
    let (code, _, err) = common::floc_code(&[
        "check",
        "--settings",
        "reference",
        "--set",
        "solids.young_modulus=1e4",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("`solids.young_modulus` is fixed by --settings reference"),
        "{err}"
    );
}

/// Every scene the repository ships (scenes/ and its folders) is one `floc check` accepts: a
/// renamed or retyped key breaks a shipped scene here, not in a reader's hands.
#[test]
fn every_shipped_scene_passes_check() {
    fn ron_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                ron_files(&p, out);
            } else if p.extension().is_some_and(|x| x == "ron") {
                out.push(p);
            }
        }
    }
    let mut scenes = Vec::new();
    ron_files(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes")),
        &mut scenes,
    );
    assert!(scenes.len() >= 10, "{scenes:?}");
    for s in &scenes {
        let (ok, out, err) = floc(&["check", s.to_str().unwrap()]);
        assert!(ok && out.contains("warnings:"), "{}: {err}", s.display());
    }
}

#[test]
fn check_prints_the_steps_strains_wall_time_and_memory_of_the_run() {
    let (ok, out, err) = floc(&["check"]);
    assert!(ok, "{err}");
    // The reference cell to 1 s: 330 770 steps, 375 strains, 4.4 minutes on two cores.
    assert!(
        out.contains("steps    = 330770 to t = 1.0000e0 s, 375.0 shear strains"),
        "{out}"
    );
    assert!(
        out.contains("wall time ≈ 4:24 (at 1.67e6 particle-steps/s"),
        "{out}"
    );
    assert!(out.contains("memory    ≈ 7 MB (peak, 1333 particles)"), "{out}");
    let (_, out, _) = floc(&["check", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["steps"], 330770);
    assert!((v["strains"].as_f64().unwrap() - 375.0).abs() < 0.01, "{v}");
    assert!(
        (v["wall_time_estimate_s"].as_f64().unwrap() - 264.0).abs() < 1.0,
        "{v}"
    );
    assert!(v["memory_estimate_bytes"].as_f64().unwrap() > 1e6, "{v}");
}

#[test]
fn check_warns_when_until_steady_cannot_stop_the_run() {
    // Re 1.5 to 1 s is 37.5 strains: a steady state needs 50 + 200.
    let (ok, out, err) = floc(&[
        "check",
        "--set",
        "walls.top=Reynolds(1.5)",
        "--set",
        "time.until_steady=true",
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("! --until-steady cannot stop this run: it ends at 1.0000e0 s after 37.5 shear strains")
            && out.contains("(250 in all); `--until 6.667e0` or later"),
        "{out}"
    );
    // At Re 15 the same second is 375 strains: no warning.
    let (_, out, _) = floc(&["check", "--set", "time.until_steady=true"]);
    assert!(out.contains("warnings: none"), "{out}");
}

#[test]
fn scenes_too_large_to_count_or_grid_are_refused_naming_the_key_and_the_bound() {
    // 8.3 million lattice cells per axis: 5.8e20 fluid particles, which a 64-bit product of
    // the counts wrapped round.
    let (code, _, err) = common::floc_code(&[
        "check",
        "--set",
        "domain.size=(1.0, 1.0, 1.0)",
        "--set",
        "fluid.spacing=1.2e-7",
        "--set",
        "sph.support=Ratio(2.4)",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("`fluid.spacing`")
            && err.contains("8333333 × 8333333 × 8333333 = 578703634259262037037 fluid particles")
            && err.contains("at most 536870911 particles"),
        "{err}"
    );
    // 157 primaries of 6 µm in a dry box of 1 cm: 4.6e9 cells of one diameter.
    let (code, _, err) = common::floc_code(&[
        "check",
        "--set",
        "domain.size=(0.01, 0.01, 0.01)",
        "--set",
        "fluid=None",
        "--set",
        "walls.top=Velocity(0.01)",
        "--set",
        "solids.surface_energy=Gamma(1e-7)",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("`solids.diameter` = 0.000006") && err.contains("4.624e9 cells, more than 134217728"),
        "{err}"
    );
}

#[test]
fn the_help_quotes_its_set_examples_for_the_shell() {
    for cmd in ["run", "check"] {
        let (ok, out, err) = floc(&[cmd, "--help"]);
        assert!(ok, "{err}");
        assert!(out.contains("--set 'walls.top=Reynolds(50.0)'"), "{out}");
        assert!(!out.contains("--set walls.top=Reynolds"), "{out}");
    }
}
