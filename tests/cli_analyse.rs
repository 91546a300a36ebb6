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
    // Across the walls (y) the chain lies at y = 5e-5 and the lone primary at 1.5e-4. Along the
    // periodic x (period 75 µm) the chain's centres 3, 9 and 72 µm are one arc through the
    // face, from 72 µm to 9 + 75 = 84 µm (the widest gap, 9 to 72 µm, is what it leaves out),
    // not the 3–72 µm a plain range would give; along z each lies at one z.
    let close = |v: &serde_json::Value, want: [[f64; 2]; 3]| {
        (0..3).all(|a| (0..2).all(|e| (v[a][e].as_f64().unwrap() - want[a][e]).abs() < 1e-18))
    };
    let chain = &list[0]["centre_range_m"];
    assert!(
        close(chain, [[7.2e-5, 8.4e-5], [5.0e-5, 5.0e-5], [3.0e-5, 3.0e-5]]),
        "{chain}"
    );
    let lone = &list[1]["centre_range_m"];
    assert!(
        close(lone, [[4.0e-5, 4.0e-5], [1.5e-4, 1.5e-4], [4.0e-5, 4.0e-5]]),
        "{lone}"
    );

    let (ok, text, _) = floc(&["analyse", &p]);
    assert!(ok);
    assert!(
        text.contains("n_mean = 2.0000") && text.contains("regime = high"),
        "{text}"
    );
    assert!(
        text.contains("y (m) from–to")
            && text.contains("z (m) from–to")
            && text.contains("7.2000e-5–8.4000e-5")
            && text.contains("5.0000e-5–5.0000e-5"),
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

/// The chain frame as LAMMPS itself writes it with `dump_modify units yes time yes` and an
/// `element` column (words), then a second frame in which the chain has broken up.
fn lammps_layout() -> String {
    let first = DUMP
        .replace(
            "ITEM: TIMESTEP\n",
            "ITEM: UNITS\nsi\nITEM: TIME\n0.0010000000000000000208\nITEM: TIMESTEP\n",
        )
        .replace("id type x y z diameter", "id type element x y z diameter")
        .lines()
        .map(|l| match l.split_once(' ') {
            Some((id, rest)) if id.parse::<u32>().is_ok() && !rest.contains('.') => l.to_string(),
            Some((id, rest)) if id.parse::<u32>().is_ok() => {
                let (ty, xyz) = rest.split_once(' ').unwrap();
                format!("{id} {ty} {} {xyz}", if ty == "1" { "H" } else { "Si" })
            }
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    let apart = DUMP
        .replace("ITEM: TIMESTEP\n1000", "ITEM: TIME\n0.002\nITEM: TIMESTEP\n2000")
        .replace("id type x y z diameter", "id type element x y z diameter")
        .replace("3 4 7.2e-5", "3 4 Si 7.2e-5")
        .replace("4 4 3.0e-6 5.0e-5", "4 4 Si 3.0e-6 1.0e-4")
        .replace("5 4 9.0e-6 5.0e-5 3.0e-5", "5 4 Si 9.0e-6 5.0e-5 6.0e-5")
        .replace("6 4 4.0e-5", "6 4 Si 4.0e-5")
        .replace("1 1 1.0e-5", "1 1 H 1.0e-5")
        .replace("2 1 1.1e-5", "2 1 H 1.1e-5");
    first + &apart
}

/// The `--csv` rows of `floc analyse ARGS --csv`, parsed.
fn csv_rows(args: &[&str]) -> (String, Vec<Vec<f64>>) {
    let mut a = vec!["analyse"];
    a.extend_from_slice(args);
    a.push("--csv");
    let (ok, out, err) = floc(&a);
    assert!(ok, "{err}");
    let mut lines = out.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn analyse_reads_lammps_own_layout_with_units_time_and_an_element_column() {
    let text = lammps_layout();
    assert!(text.contains("ITEM: UNITS\nsi\nITEM: TIME\n") && text.contains(" Si 7.2e-5"));
    let p = write("lammps.dump", &text);
    let (ok, out, err) = floc(&["analyse", &p, "--json", "--frame", "0"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (v["timestep"].clone(), v["aggregates"].clone()),
        (1000.into(), 2.into())
    );
    let (header, rows) = csv_rows(&[&p]);
    assert_eq!(header, "time,n_mean,n_star,rg_star,aggregates,largest");
    let want = 2.0 * (8.0f64 / 12.0).sqrt() / 2.0;
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0][0], 1e-3);
    assert_eq!(&rows[0][1..3], &[2.0, 0.5]);
    assert!((rows[0][3] - want).abs() < 1e-9, "{:?}", rows[0]);
    assert_eq!(&rows[0][4..], &[2.0, 3.0]);
    assert_eq!(rows[1], vec![2e-3, 1.0, 0.25, 0.0, 4.0, 1.0]);
    // A word in a column read as numbers is still an error, naming the line.
    let bad = write("lammps-bad.dump", &text.replacen(" Si 7.2e-5", " Si Si", 1));
    let (ok, _, err) = floc(&["analyse", &bad]);
    assert!(
        !ok && err.contains("line 16") && err.contains("atom values"),
        "{err}"
    );
}

#[test]
fn analyse_reads_gzipped_dumps_and_several_files_or_a_pattern_in_order() {
    use std::io::Write;
    let dir = std::env::temp_dir().join(format!("floc-analyse-many-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = lammps_layout();
    let at = text.find("ITEM: TIME\n0.002").unwrap();
    // Frame 1000 gzipped, frame 2000 plain and without its time, and a file the pattern skips.
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(&text.as_bytes()[..at]).unwrap();
    std::fs::write(dir.join("dump.000001000.lammpstrj.gz"), gz.finish().unwrap()).unwrap();
    let second = text[at..].replace("ITEM: TIME\n0.002\n", "");
    std::fs::write(dir.join("dump.000002000.lammpstrj"), &second).unwrap();
    std::fs::write(dir.join("notes.txt"), "not a dump").unwrap();
    let gz_path = dir.join("dump.000001000.lammpstrj.gz");
    let (ok, out, err) = floc(&["analyse", gz_path.to_str().unwrap(), "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (v["timestep"].clone(), v["largest"].clone()),
        (1000.into(), 3.into())
    );
    // One frame has no time: the rows are by timestep.
    let pattern = dir.join("dump.*");
    let (header, rows) = csv_rows(&[pattern.to_str().unwrap()]);
    assert_eq!(header, "timestep,n_mean,n_star,rg_star,aggregates,largest");
    assert_eq!(rows.iter().map(|r| r[0]).collect::<Vec<_>>(), [1000.0, 2000.0]);
    assert_eq!(rows[1], vec![2000.0, 1.0, 0.25, 0.0, 4.0, 1.0]);
    // Files named one by one keep their order.
    let (_, rows) = csv_rows(&[
        dir.join("dump.000002000.lammpstrj").to_str().unwrap(),
        gz_path.to_str().unwrap(),
    ]);
    assert_eq!(rows.iter().map(|r| r[0]).collect::<Vec<_>>(), [2000.0, 1000.0]);
    // Without --csv, one dump only; a pattern matching nothing is named.
    let (ok, _, err) = floc(&["analyse", pattern.to_str().unwrap()]);
    assert!(
        !ok && err.contains("2 dumps given") && err.contains("--csv"),
        "{err}"
    );
    let none = dir.join("snap.*.vtp");
    let (ok, _, err) = floc(&["analyse", none.to_str().unwrap(), "--csv"]);
    assert!(!ok && err.contains("no file matches"), "{err}");
    // A plain dump named .gz is refused as not gzip.
    std::fs::write(dir.join("plain.gz"), &second).unwrap();
    let (ok, _, err) = floc(&["analyse", dir.join("plain.gz").to_str().unwrap()]);
    assert!(!ok && err.contains("cannot unzip"), "{err}");
}

/// A run's checkpoint.json reads as the frame of the state it saved: the same report as the
/// snapshot dump written at that step, and its primaries' centres lie between the walls, at
/// least a radius (less a contact's overlap) from each.
#[test]
fn analyse_reads_a_checkpoint_as_the_dump_of_the_same_step() {
    let dir = std::env::temp_dir().join(format!("floc-analyse-{}-checkpoint", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().unwrap();
    let mut args = vec!["run", "--out", out];
    args.extend_from_slice(&common::STICKY_CELL_600_STEPS);
    args.extend_from_slice(&[
        "--set",
        "output.snapshot_interval=Some(3e-4)",
        "--set",
        "output.checkpoint_interval=Some(3e-4)",
    ]);
    let (ok, _, err) = floc(&args);
    assert!(ok, "{err}");
    let checkpoint = dir.join("checkpoint.json");
    let (ok, from_checkpoint, err) = floc(&["analyse", "--json", checkpoint.to_str().unwrap()]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&from_checkpoint).unwrap();
    let step = v["timestep"].as_u64().unwrap();
    assert!(step > 0, "{v}");
    let dump = std::fs::read_dir(dir.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            let (_, text, _) = floc(&["analyse", "--json", p.to_str().unwrap()]);
            serde_json::from_str::<serde_json::Value>(&text).is_ok_and(|d| d["timestep"] == step)
        })
        .unwrap_or_else(|| panic!("no snapshot of the checkpoint's step {step}"));
    let (_, from_dump, _) = floc(&["analyse", "--json", dump.to_str().unwrap()]);
    assert_eq!(
        from_checkpoint,
        from_dump,
        "checkpoint against {}",
        dump.display()
    );
    assert_eq!(v["primaries"], 60);
    // The embedded reference cell: H = 200 µm between the walls' faces at y = 0 and H, 6 µm
    // primaries; a contact's overlap is far below a tenth of a radius.
    let (h, r) = (2.0e-4, 3.0e-6);
    for a in v["aggregate_list"].as_array().unwrap() {
        let range = &a["centre_range_m"];
        // Along the periodic x and z (75 µm each) an arc starts inside the box and is shorter
        // than the period: it leaves out the widest gap between the members' centres.
        for (axis, period) in [(0, 7.5e-5), (2, 7.5e-5)] {
            let (lo, hi) = (range[axis][0].as_f64().unwrap(), range[axis][1].as_f64().unwrap());
            assert!((0.0..period).contains(&lo) && lo <= hi && hi < lo + period, "{a}");
        }
        let (lo, hi) = (range[1][0].as_f64().unwrap(), range[1][1].as_f64().unwrap());
        assert!(0.9 * r <= lo && lo <= hi && hi <= h - 0.9 * r, "{a}");
        if a["size"] == 1 {
            // A lone primary's range is its centre (which is a mass-weighted mean: one ulp).
            assert_eq!(lo, hi);
            assert!((lo - a["centre"][1].as_f64().unwrap()).abs() <= 1e-15 * lo, "{a}");
        }
    }
    // A checkpoint that is not one is refused, naming the file.
    let bad = dir.join("not-a-checkpoint.json");
    std::fs::write(&bad, "{}").unwrap();
    let (ok, _, err) = floc(&["analyse", bad.to_str().unwrap()]);
    assert!(
        !ok && err.contains("not-a-checkpoint.json") && err.contains("not a floc checkpoint"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A lone primary has no shape and no regime: R_g is 0 exactly (not the round-off of its
/// centre of mass), there is no κ², and n* = 1 names no regime.
#[test]
fn a_lone_primary_has_r_g_zero_no_kappa2_and_no_regime() {
    let dir = std::env::temp_dir().join(format!("floc-analyse-{}-lone", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let dump = dir.join("lone.lammpstrj");
    // 0.1 × 3 / 3 is 0.10000000000000002: a centre of mass that is not the primary's own.
    std::fs::write(
        &dump,
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n\
         ITEM: ATOMS id type x y z radius mass\n1 3 0.1 0.1 0.1 0.01 3\n",
    )
    .unwrap();
    let (ok, out, err) = floc(&["analyse", dump.to_str().unwrap(), "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let a = &v["aggregate_list"][0];
    assert_eq!(a["radius_of_gyration_m"], 0.0, "{a}");
    assert_eq!(a["anisotropy"], serde_json::Value::Null, "{a}");
    assert_eq!(v["regime"], serde_json::Value::Null, "{v}");
    assert_eq!(v["n_star"], 1.0);
    let (ok, out, err) = floc(&["analyse", dump.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(
        out.contains("regime = none (fewer than 2 primaries), shape = lone_primary"),
        "{out}"
    );
    let row = out.lines().find(|l| l.trim_start().starts_with("0 ")).unwrap();
    assert!(
        row.contains("0.0000e0") && row.contains(" – lone_primary"),
        "{row}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
