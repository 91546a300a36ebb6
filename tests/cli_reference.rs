//! End-to-end: the reference scene runs 10 000 steps and its dump reads back.

mod common;
use common::{floc, summary};

#[test]
fn the_reference_scene_runs_ten_thousand_steps_and_its_dump_reads_back() {
    let out = std::env::temp_dir().join(format!("floc-reference-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = out.to_str().unwrap();
    // The embedded reference cell as it is, with one snapshot at the end (interval 1 s).
    let (ok, _, err) = floc(&[
        "run",
        "--out",
        o,
        "--set",
        "time.end=Steps(10000)",
        "--set",
        "output.snapshot_interval=Some(1.0)",
    ]);
    assert!(ok, "{err}");
    let s = summary(&out);
    assert_eq!(s["status"], "ok");
    assert_eq!(s["steps"], 10000);
    assert_eq!(s["particles"]["total"], 1333);
    // Primaries coast through an SPH step when the DEM list lists them with no other. Right
    // after a build that is a primary with none other within the list's reach r_l = 2R +
    // JKR reach + skin ≈ 7.6 µm: in a uniform random placement of n_p = 1.4e14 /m³ the share
    // e^(−n_p 4π r_l³/3) ≈ 0.77. A list kept by the flow's test may leave a pair that came
    // closer than r_l since unlisted, but never one closer than the cutoff r_c = r_l − skin
    // ≈ 6.1 µm: at most e^(−n_p 4π r_c³/3) ≈ 0.875 coast, less those near a wall, and
    // clustering lowers it (measured 0.83 over 10 000 steps; 0.60 with the half-skin test
    // alone, which rebuilt the list every 3 steps).
    let coasted = s["dem_coasted_fraction"].as_f64().unwrap();
    assert!(coasted > 0.3 && coasted < 0.875, "coasted fraction {coasted}");
    let dump = out.join("snapshots").join("dump.000010000.lammpstrj");
    let text = std::fs::read_to_string(&dump).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // `ITEM: TIME` first, as LAMMPS writes it, then the frame as before.
    assert_eq!(lines[0], "ITEM: TIME");
    let t: f64 = lines[1].parse().unwrap();
    assert_eq!(t, s["sim_time_s"].as_f64().unwrap());
    let lines = &lines[2..];
    assert_eq!(lines[1], "10000");
    assert_eq!(lines[3], "1333");
    assert_eq!(lines[8], "ITEM: ATOMS id type x y z vx vy vz radius aggregate");
    assert_eq!(lines.len(), 9 + 1333);
    for line in &lines[9..] {
        let v: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 10);
        assert!(v.iter().all(|x| x.is_finite()));
        // Every particle inside the box along the bounded axis (walls included).
        assert!(v[3] > -3.4e-5 && v[3] < 2.34e-4, "{line}");
    }
    let (ok, json, err) = floc(&["analyse", dump.to_str().unwrap(), "--json"]);
    assert!(ok, "{err}");
    let a: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(a["primaries"], 157);
    // The dump's aggregate column comes from the contact state (JKR contacts in tension
    // included). Counting by distance brackets it: touching only (tolerance 0) misses the
    // tensile contacts, so it finds at least as many aggregates; the 2 % default also joins
    // primaries about to touch, so it finds at most as many.
    let from_dump: std::collections::BTreeSet<u64> = lines[9..]
        .iter()
        .map(|l| l.split(' ').nth(9).unwrap().parse::<u64>().unwrap())
        .filter(|&g| g > 0)
        .collect();
    let (ok, strict, err) = floc(&["analyse", dump.to_str().unwrap(), "--json", "--tolerance", "0"]);
    assert!(ok, "{err}");
    let strict: serde_json::Value = serde_json::from_str(&strict).unwrap();
    let (loose, exact, touching) = (
        a["aggregates"].as_u64().unwrap(),
        from_dump.len() as u64,
        strict["aggregates"].as_u64().unwrap(),
    );
    eprintln!("aggregates: 2 % tolerance {loose}, contact state {exact}, touching only {touching}");
    assert!(
        loose <= exact && exact <= touching,
        "{loose} ≤ {exact} ≤ {touching} fails"
    );
}
