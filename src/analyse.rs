//! `floc analyse DUMP...`: aggregates of LAMMPS dumps (one frame's report, or with `--csv`
//! one row per frame of every dump), or of a run's checkpoint.json read as the one frame of
//! the state it saved.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use floc_analysis::Aggregate;
use floc_core::SimBox;
use floc_dump::{frame_aggregates, open_dump, Frame, FrameAggregates, Frames};
use serde_json::json;

/// What `floc analyse` is asked.
pub struct AnalyseOptions<'a> {
    /// `--frame`: one frame of a single dump (default the last).
    pub frame: Option<usize>,
    /// `--tolerance`.
    pub tolerance: f64,
    /// `--type`.
    pub types: &'a [u32],
    /// `--json`.
    pub json: bool,
    /// `--csv`: one row per frame of every dump.
    pub csv: bool,
}

/// The files named by `args`, in order: a name with `*` or `?` in its last component is a
/// pattern over the files of its folder (one level), expanded in name order.
pub fn expand(args: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for a in args {
        let name = a
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if !name.contains(['*', '?']) {
            files.push(a.clone());
            continue;
        }
        let dir = match a.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if dir.to_string_lossy().contains(['*', '?']) {
            bail!(
                "dump pattern {}: only the file name may hold `*` or `?`, not the folder",
                a.display()
            );
        }
        let mut found: Vec<PathBuf> = std::fs::read_dir(&dir)
            .with_context(|| format!("dump pattern {}: cannot list {}", a.display(), dir.display()))?
            .flatten()
            .filter(|e| e.path().is_file())
            .filter(|e| matches(name.as_bytes(), e.file_name().to_string_lossy().as_bytes()))
            .map(|e| dir.join(e.file_name()))
            .collect();
        if found.is_empty() {
            bail!("dump pattern {}: no file matches it", a.display());
        }
        found.sort();
        files.extend(found);
    }
    Ok(files)
}

/// The frames of `path`, read one at a time: a LAMMPS dump file, or a floc checkpoint (a
/// `.json` file, as `checkpoint.json`) as the one frame its saved state would write (`floc
/// run`'s snapshot layout), so that the final state of a run without snapshots can be
/// measured.
fn frames_of(path: &Path) -> Result<Box<dyn Iterator<Item = Result<Frame>>>> {
    if path.extension().is_some_and(|e| e == "json") {
        let world = crate::run::checkpoint_world(path)?;
        let text = crate::snapshot::lammps_dump(&world);
        Ok(Box::new(Frames::new(std::io::Cursor::new(text.into_bytes()))))
    } else {
        Ok(Box::new(open_dump(path)?))
    }
}

/// Whether `name` matches the shell pattern `pat` (`*` any run of characters, `?` one): a
/// greedy scan that, on a mismatch, lets the last `*` take one more character, so the time
/// is at most the product of the lengths, whatever the number of `*` (a recursion that tries
/// every split is exponential in it).
fn matches(pat: &[u8], name: &[u8]) -> bool {
    let pat: Vec<char> = String::from_utf8_lossy(pat).chars().collect();
    let name: Vec<char> = String::from_utf8_lossy(name).chars().collect();
    let (mut p, mut n) = (0, 0);
    // The last `*` seen and the first character of the name it has not taken yet.
    let mut star: Option<(usize, usize)> = None;
    while n < name.len() {
        match pat.get(p) {
            Some('*') => {
                star = Some((p, n));
                p += 1;
            }
            Some(&c) if c == '?' || c == name[n] => {
                p += 1;
                n += 1;
            }
            _ => match star {
                Some((sp, sn)) => {
                    star = Some((sp, sn + 1));
                    p = sp + 1;
                    n = sn + 1;
                }
                None => return false,
            },
        }
    }
    pat[p..].iter().all(|&c| c == '*')
}

pub fn run(args: &[PathBuf], opts: &AnalyseOptions) -> Result<()> {
    let tolerance = opts.tolerance;
    if !(tolerance.is_finite() && (0.0..1.0).contains(&tolerance)) {
        bail!("--tolerance = {tolerance}: must lie in [0, 1)");
    }
    let files = expand(args)?;
    if opts.csv {
        return csv(&files, opts);
    }
    let [path] = &files[..] else {
        bail!(
            "{} dumps given ({}): --csv measures every frame of several, the report is of one \
             dump's frame",
            files.len(),
            files
                .iter()
                .map(|f| f.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    };
    // The frames are read one at a time; only the one asked for (default the last) is kept.
    let mut count = 0;
    let mut chosen = None;
    for f in frames_of(path)? {
        let f = f.with_context(|| format!("in {}", path.display()))?;
        let wanted = opts.frame.is_none_or(|k| k == count);
        count += 1;
        if wanted {
            chosen = Some(f);
            if opts.frame.is_some() {
                break;
            }
        }
    }
    let k = opts.frame.unwrap_or(count - 1);
    let Some(f) = &chosen else {
        bail!("--frame = {k}: the dump has {count} frames (0 to {})", count - 1);
    };
    let m = frame_aggregates(f, opts.types, tolerance).with_context(|| format!("frame {k}"))?;
    if opts.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report_json(f.timestep, &f.sim_box, &m))?
        );
    } else {
        print!("{}", report_text(f.timestep, &f.sim_box, &m));
    }
    Ok(())
}

/// `--csv`: one row per frame of every file, in order: the time (`ITEM: TIME`; the time step
/// when a frame has none), then n_mean, n_star, rg_star, aggregates, largest.
fn csv(files: &[PathBuf], opts: &AnalyseOptions) -> Result<()> {
    if opts.frame.is_some() {
        bail!("--frame with --csv: --csv measures every frame");
    }
    if opts.json {
        bail!("--json with --csv: choose one");
    }
    // Each frame is measured as it is read (a series is never held whole), its row kept
    // until the end: the first column is the time only if every frame has one.
    let mut rows = Vec::new();
    for path in files {
        for (k, f) in frames_of(path)?.enumerate() {
            let f = f.with_context(|| format!("in {}", path.display()))?;
            let m = frame_aggregates(&f, opts.types, opts.tolerance)
                .with_context(|| format!("{} frame {k} (timestep {})", path.display(), f.timestep))?;
            let s = &m.summary;
            let values = format!(
                "{},{:e},{:e},{},{}",
                s.n_mean, s.n_star, s.rg_star, s.aggregates, s.largest
            );
            rows.push((f.time, f.timestep, values));
        }
    }
    let timed = rows.iter().all(|(t, _, _)| t.is_some());
    let mut out = String::from(if timed { "time" } else { "timestep" });
    out.push_str(",n_mean,n_star,rg_star,aggregates,largest\n");
    for (time, timestep, values) in &rows {
        let at = match time {
            Some(t) if timed => format!("{t:e}"),
            _ => timestep.to_string(),
        };
        out.push_str(&format!("{at},{values}\n"));
    }
    print!("{out}");
    Ok(())
}

/// Along each axis of `b`, the lowest and highest centre of `a`'s members, m. Across the walls
/// (a bounded axis, the wall-normal y of a channel) that is the plain range; along a periodic
/// axis it is the shortest arc of the period that holds every centre (the complement of the
/// widest gap between neighbouring centres), from `lo` in [b.lo, b.hi) to `hi` = `lo` + the
/// arc's length, so a `hi` beyond b.hi is an arc through the face. Two aggregates whose arcs
/// along the spanwise z are more than a diameter apart cannot meet while the shear only
/// carries them along x.
fn centre_range(b: &SimBox, m: &FrameAggregates, a: &Aggregate) -> [(f64, f64); 3] {
    std::array::from_fn(|axis| {
        // Wrapped into the box along the periodic axes (bounded ones are left as they are).
        let xs = a.members.iter().map(|&i| b.wrap(m.positions[i]).to_array()[axis]);
        if b.periodic[axis] {
            periodic_arc(xs.collect(), b.lengths().to_array()[axis])
        } else {
            xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            })
        }
    })
}

/// The shortest arc of a period `len` holding every one of `xs` (each within one period):
/// start at the point after the widest gap (the gap through the face included), end at the
/// point before it, unwrapped past the face.
fn periodic_arc(mut xs: Vec<f64>, len: f64) -> (f64, f64) {
    xs.sort_by(f64::total_cmp);
    let (first, last) = (xs[0], xs[xs.len() - 1]);
    // The gap through the face, from the last point round to the first.
    let (mut gap, mut start) = (first + len - last, 0);
    for k in 1..xs.len() {
        if xs[k] - xs[k - 1] > gap {
            (gap, start) = (xs[k] - xs[k - 1], k);
        }
    }
    if start == 0 {
        (first, last)
    } else {
        (xs[start], xs[start - 1] + len)
    }
}

fn report_json(timestep: u64, b: &SimBox, m: &FrameAggregates) -> serde_json::Value {
    let (s, ids, d) = (&m.summary, &m.ids, m.diameter);
    let list: Vec<_> = m
        .aggregates
        .iter()
        .map(|a| {
            json!({
                "size": a.size(),
                "mass": a.mass,
                "centre": a.centre.to_array(),
                "centre_range_m": centre_range(b, m, a).map(|(lo, hi)| [lo, hi]),
                "radius_of_gyration_m": a.radius_of_gyration,
                "rg_star": 2.0 * a.radius_of_gyration / d,
                "eigenvalues_m2": a.invariants.eigenvalues,
                "asphericity_m2": a.invariants.asphericity,
                "acylindricity_m2": a.invariants.acylindricity,
                // κ²: none for a lone primary.
                "anisotropy": (a.size() > 1).then_some(a.invariants.anisotropy),
                "shape": a.shape.name(),
                "wraps": a.wraps,
                "ids": a.members.iter().map(|&i| ids[i]).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "timestep": timestep,
        "primaries": s.primaries,
        "n_mean": s.n_mean,
        "n_star": s.n_star,
        "rg_star": s.rg_star,
        "aggregates": s.aggregates,
        "largest": s.largest,
        // Null with fewer than two primaries, which have no regime.
        "regime": s.regime.map(|r| r.name()),
        "shape": s.shape.name(),
        "wrapping": s.wrapping,
        "fractal_dimension": s.fractal_dimension,
        "diameter_m": d,
        "aggregate_list": list,
    })
}

fn report_text(timestep: u64, b: &SimBox, m: &FrameAggregates) -> String {
    use std::fmt::Write;
    let (s, aggs, d) = (&m.summary, &m.aggregates, m.diameter);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "timestep {timestep}: {} primaries, {} contacts, d = {d:.4e} m",
        s.primaries, m.contacts
    );
    // The members' lowest and highest centre along each axis: where an aggregate sits
    // between the walls (y), and how far it spans along the periodic x and z.
    let mut head = format!(
        "{:>5} {:>6} {:>11} {:>8} {:>8} {:<17} wraps",
        "agg", "size", "R_g (m)", "R_g*", "kappa2", "shape"
    );
    for axis in ["x", "y", "z"] {
        let _ = write!(head, "  {:<21}", format!("{axis} (m) from–to"));
    }
    let head = head.trim_end();
    let _ = writeln!(out, "{head}");
    let mut order: Vec<usize> = (0..aggs.len()).collect();
    order.sort_by(|&a, &b| aggs[b].size().cmp(&aggs[a].size()).then(a.cmp(&b)));
    for (k, &i) in order.iter().enumerate() {
        let a = &aggs[i];
        // A lone primary has no shape to measure: no κ².
        let kappa2 = if a.size() > 1 {
            format!("{:.4}", a.invariants.anisotropy)
        } else {
            "–".to_string()
        };
        let mut row = format!(
            "{:>5} {:>6} {:>11.4e} {:>8.4} {:>8} {:<17} {:<5}",
            k,
            a.size(),
            a.radius_of_gyration,
            2.0 * a.radius_of_gyration / d,
            kappa2,
            a.shape.name(),
            if a.wraps { "yes" } else { "no" }
        );
        for (lo, hi) in centre_range(b, m, a) {
            let _ = write!(row, "  {:<21}", format!("{lo:.4e}–{hi:.4e}"));
        }
        let _ = writeln!(out, "{}", row.trim_end());
    }
    let _ = writeln!(out, "n_mean = {:.4}", s.n_mean);
    let _ = writeln!(out, "n_star = {:.4e}", s.n_star);
    let _ = writeln!(out, "rg_star = {:.4}", s.rg_star);
    let _ = writeln!(out, "aggregates = {}, largest = {}", s.aggregates, s.largest);
    let regime = s.regime.map_or("none (fewer than 2 primaries)", |r| r.name());
    let _ = writeln!(out, "regime = {regime}, shape = {}", s.shape.name());
    if let Some(df) = s.fractal_dimension {
        let _ = writeln!(out, "fractal dimension = {df:.3}");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pattern_matcher_follows_the_shell() {
        let m = |p: &str, n: &str| matches(p.as_bytes(), n.as_bytes());
        assert!(m("dump.*.lammpstrj", "dump.000001000.lammpstrj"));
        assert!(!m("dump.*.lammpstrj", "dump.000001000.vtp"));
        assert!(m("*", "") && m("*", "a") && m("**", "abc"));
        assert!(m("a?c", "abc") && !m("a?c", "ac") && !m("a?c", "abcd"));
        assert!(m("*a*b", "xxaxxb") && !m("*a*b", "xxaxxbx"));
        assert!(m("?", "é"), "`?` is one character, not one byte");
        assert!(!m("", "a") && m("", ""));
    }

    #[test]
    fn many_stars_do_not_make_the_matcher_exponential() {
        // Trying every split of the name among 30 `*` against 60 characters would take about
        // C(90, 30) steps; the scan takes at most 31 × 61.
        let pattern = format!("{}b", "*a".repeat(30));
        let name = "a".repeat(60);
        assert!(!matches(pattern.as_bytes(), name.as_bytes()));
        assert!(matches(pattern.as_bytes(), format!("{name}b").as_bytes()));
    }
}
