//! End-to-end: `floc contact` curves against the closed forms of model §4.

use std::f64::consts::PI;
use std::process::Command;

struct Point {
    load: bool,
    delta: f64,
    force: f64,
    a: f64,
}

fn curve(args: &[&str]) -> Vec<Point> {
    let out = Command::new(env!("CARGO_BIN_EXE_floc"))
        .arg("contact")
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("branch,overlap_m,force_n,contact_radius_m"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Point {
                load: f[0] == "load",
                delta: f[1].parse().unwrap(),
                force: f[2].parse().unwrap(),
                a: f[3].parse().unwrap(),
            }
        })
        .collect()
}

const R: f64 = 3e-6;
const E: f64 = 1e5;
const NU: f64 = 0.33;
const G: f64 = 1e-7;

fn e_eff() -> f64 {
    1.0 / (2.0 * (1.0 - NU * NU) / E)
}

#[test]
fn jkr_curve_has_the_jump_the_tensile_branch_and_pull_off() {
    let pts = curve(&[
        "--model",
        "jkr",
        "--radius",
        "3e-6",
        "--young",
        "1e5",
        "--poisson",
        "0.33",
        "--surface-energy",
        "1e-7",
        "--points",
        "4000",
    ]);
    let (r, e) = (R / 2.0, e_eff());
    let dc = -(3.0 * PI * PI * G * G * r / (16.0 * e * e)).cbrt();
    let load: Vec<&Point> = pts.iter().filter(|p| p.load).collect();
    let unload: Vec<&Point> = pts.iter().filter(|p| !p.load).collect();
    // Loading: nothing until touching, then the jump towards −(8/3)πγR.
    assert!(load.iter().filter(|p| p.delta < 0.0).all(|p| p.force == 0.0));
    let first = load.iter().find(|p| p.delta >= 0.0).unwrap();
    assert!(
        (first.force / (PI * G * r) + 8.0 / 3.0).abs() < 0.05,
        "jump to {}",
        first.force / (PI * G * r)
    );
    // Every point satisfies the implicit JKR relation.
    for p in pts.iter().filter(|p| p.a > 0.0) {
        let back = p.a * p.a / r - 2.0 * (PI * G * p.a / e).sqrt();
        assert!(
            (back - p.delta).abs() < 1e-12 * (p.a * p.a / r),
            "δ {} vs {}",
            back,
            p.delta
        );
    }
    // Unloading: the contact holds in tension down to δ_c (within a grid step) at −3πγR, then breaks.
    let step = (unload[0].delta - unload[1].delta).abs();
    let last = unload.iter().rev().find(|p| p.a > 0.0).unwrap();
    assert!(
        last.delta >= dc && last.delta - dc < 1.01 * step,
        "broke at {} (δ_c {dc})",
        last.delta
    );
    assert!(
        (last.force + 3.0 * PI * G * r).abs() < 1e-3 * 3.0 * PI * G * r,
        "pull-off {}",
        last.force
    );
    assert!(unload.iter().filter(|p| p.delta < dc).all(|p| p.force == 0.0));
    // The zero-force radius a0 = (9πγR²/E)^{1/3}, at the sign change of the force.
    let a0 = (9.0 * PI * G * r * r / e).cbrt();
    let k = unload
        .windows(2)
        .position(|w| w[0].force > 0.0 && w[1].force <= 0.0)
        .unwrap();
    assert!((unload[k].a - a0).abs() < 0.01 * a0 && (unload[k + 1].a - a0).abs() < 0.01 * a0);
}

#[test]
fn dmt_and_hertz_curves() {
    let (r, e) = (R / 2.0, e_eff());
    let pts = curve(&[
        "--model",
        "dmt",
        "--radius",
        "3e-6",
        "--young",
        "1e5",
        "--poisson",
        "0.33",
        "--surface-energy",
        "1e-7",
    ]);
    let at0 = pts
        .iter()
        .filter(|p| p.delta >= 0.0)
        .min_by(|a, b| a.delta.total_cmp(&b.delta))
        .unwrap();
    let hertz = |d: f64| 4.0 / 3.0 * e * r.sqrt() * d.max(0.0).powf(1.5);
    assert!((at0.force - (hertz(at0.delta) - 4.0 * PI * G * r)).abs() < 1e-12 * 4.0 * PI * G * r);
    assert!(pts.iter().filter(|p| p.delta < 0.0).all(|p| p.force == 0.0));
    let pts = curve(&[
        "--model",
        "hertz",
        "--radius",
        "3e-6",
        "--young",
        "1e5",
        "--poisson",
        "0.33",
        "--points",
        "50",
    ]);
    for p in &pts {
        assert!((p.force - hertz(p.delta)).abs() <= 1e-12 * hertz(p.delta).max(1e-30));
        assert!((p.a - (r * p.delta.max(0.0)).sqrt()).abs() <= 1e-12 * R);
    }
    // Loading and unloading coincide without adhesion hysteresis.
    let n = pts.len() / 2;
    for k in 0..n {
        let (l, u) = (&pts[k], &pts[2 * n - 1 - k]);
        assert!((l.delta - u.delta).abs() < 1e-12 * R);
        assert!((l.force - u.force).abs() <= 1e-9 * l.force.abs());
    }
}

#[test]
fn contact_rejects_bad_input_with_the_bound() {
    let out = Command::new(env!("CARGO_BIN_EXE_floc"))
        .args([
            "contact",
            "--model",
            "jkr",
            "--radius",
            "-1",
            "--young",
            "1e5",
            "--poisson",
            "0.3",
            "--surface-energy",
            "1e-7",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--radius") && err.contains("> 0"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_floc"))
        .args([
            "contact",
            "--model",
            "jkr",
            "--radius",
            "3e-6",
            "--young",
            "1e5",
            "--poisson",
            "0.3",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--surface-energy"));
}
