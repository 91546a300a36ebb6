//! End-to-end: `floc analyse` on hand-written LAMMPS dumps.

mod common;
use common::floc;

fn write(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("floc-analyse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// A LAMMPS-style frame: two fluid atoms (diameter 0), a 3-chain of 6 µm primaries across the
/// periodic x face, and a lone primary; diameters as LAMMPS writes them for atom_style sphere.
const DUMP: &str = "ITEM: TIMESTEP
1000
ITEM: NUMBER OF ATOMS
6
ITEM: BOX BOUNDS pp ff pp
0.0 7.5e-5
-3.3e-5 2.33e-4
0.0 7.5e-5
ITEM: ATOMS id type x y z diameter
1 1 1.0e-5 1.0e-5 1.0e-5 0.0
2 1 1.1e-5 1.0e-5 1.0e-5 0.0
3 4 7.2e-5 5.0e-5 3.0e-5 6.0e-6
4 4 3.0e-6 5.0e-5 3.0e-5 6.0e-6
5 4 9.0e-6 5.0e-5 3.0e-5 6.0e-6
6 4 4.0e-5 1.5e-4 4.0e-5 6.0e-6
";

#[test]
fn analyse_finds_the_chain_across_the_face_and_the_lone_primary() {
    let p = write("chain.dump", DUMP);
    let (ok, out, err) = floc(&["analyse", &p, "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["primaries"], 4);
    assert_eq!(v["aggregates"], 2);
    assert_eq!(v["largest"], 3);
    assert_eq!(v["n_mean"], 2.0);
    assert_eq!(v["n_star"], 0.5);
    assert_eq!(v["regime"], "high");
    assert_eq!(v["shape"], "thread");
    // Straight 3-chain spaced d: R_g = d √(8/12); R_g* = 2 R_g/d averaged with the lone 0.
    let want = (2.0 * (8.0f64 / 12.0).sqrt() + 0.0) / 2.0;
    assert!(
        (v["rg_star"].as_f64().unwrap() - want).abs() < 1e-9,
        "{}",
        v["rg_star"]
    );
    let list = v["aggregate_list"].as_array().unwrap();
    assert_eq!(list[0]["ids"], serde_json::json!([3, 4, 5]));

    let (ok, text, _) = floc(&["analyse", &p]);
    assert!(ok);
    assert!(
        text.contains("n_mean = 2.0000") && text.contains("regime = high"),
        "{text}"
    );
    // Only type 1 atoms: those have diameter 0, so there are no primaries.
    let (ok, _, err) = floc(&["analyse", &p, "--type", "1"]);
    assert!(!ok && err.contains("no primaries"), "{err}");
}

#[test]
fn analyse_reports_bad_dumps_by_line() {
    let p = write(
        "bad.dump",
        &DUMP.replace("9.0e-6 5.0e-5 3.0e-5 6.0e-6", "9.0e-6 5.0e-5 oops 6.0e-6"),
    );
    let (ok, _, err) = floc(&["analyse", &p]);
    assert!(!ok && err.contains("line 14"), "{err}");
    let truncated = DUMP.lines().take(14).collect::<Vec<_>>().join("\n");
    let (ok, _, err) = floc(&["analyse", &write("short.dump", &truncated)]);
    assert!(!ok && err.contains("ends where an atom line"), "{err}");
    let p = write("cut.dump", &DUMP[..DUMP.len() - 8]);
    let (ok, _, err) = floc(&["analyse", &p]);
    assert!(
        !ok && err.contains("line 15") && err.contains("values for 6 columns"),
        "{err}"
    );
    let (ok, _, err) = floc(&["analyse", &write("chain2.dump", DUMP), "--frame", "3"]);
    assert!(!ok && err.contains("--frame"), "{err}");
}
