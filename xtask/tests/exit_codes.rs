//! `cargo xtask` reports an error as `floc` does: one line in its Display form (`error: what:
//! why`), exit 2 for bad input, 1 for any other failure.

use std::process::Command;

fn xtask(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .output()
        .expect("xtask runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_grid_point_with_an_invalid_scene_is_bad_input() {
    let out = std::env::temp_dir().join(format!("floc-xtask-exit-{}", std::process::id()));
    let (code, err) = xtask(&["sweep", "--ad", "1e5", "--out", out.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.starts_with("error: case jkr-a4.2-re1.5-ad1e5-s1: invalid scene: `solids.surface_energy`"),
        "{err}"
    );
    // One line, not the Debug form of an error chain ("Error: ...", "Caused by:").
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!out.exists());
}

#[test]
fn a_grid_option_out_of_range_is_bad_input() {
    let (code, err) = xtask(&["sweep", "--alpha", "0.01"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.starts_with("error: --alpha: 0.01 % gives 0 primaries"),
        "{err}"
    );
    let (code, err) = xtask(&["sweep", "--re", "-1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("-1 must be > 0"), "{err}");
}
