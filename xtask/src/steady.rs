//! `cargo xtask steady-study RUN_DIR... --out docs/steady.md`: does a cell's detected steady
//! state hold over a long run?
//!
//! For each long run (a `floc run` folder: scene.ron, timeseries.csv), the run's ⟨n⟩ series is
//! replayed as `floc run --until-steady` would have seen it: the detector of floc-analysis is
//! asked at every sample from 50 shear strains on, and the first yes is where such a run would
//! have stopped, with its n*. That n* is set against the long run's own spread: the mean and
//! standard deviation of ⟨n⟩ over the run's second half. Also shown: what a run of fixed length
//! (100 and 300 strains) reports, the last quarter's mean, as the sweep's `--time` runs do.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use floc_analysis::record::TimeSeries;
use floc_analysis::stats::mean_sd;
use floc_analysis::{
    detect_steady, detect_steady_watching, last_quarter, SteadyOptions, MIN_STEADY_STRAINS,
    MIN_STEADY_WINDOW_STRAINS,
};

/// One long run: strain of each sample, ⟨n⟩, R_g*.
struct LongRun {
    name: String,
    primaries: f64,
    strain_rate: f64,
    strain: Vec<f64>,
    times: Vec<f64>,
    n_mean: Vec<f64>,
    rg_star: Vec<f64>,
    /// The wall-normal spread of the primaries at each sample; empty for a run made before
    /// floc recorded it.
    spread: Vec<f64>,
}

fn load(dir: &Path) -> Result<LongRun> {
    let scene_text = std::fs::read_to_string(dir.join("scene.ron"))
        .with_context(|| format!("{}: no scene.ron", dir.display()))?;
    let scene = floc_core::Scene::from_ron(&scene_text)?;
    let d = scene
        .validate()
        .with_context(|| format!("{}: scene.ron", dir.display()))?;
    let strain_rate = d.top_velocity.abs() / scene.domain.size[1];
    if strain_rate <= 0.0 {
        bail!("{}: the top wall is at rest (no shear strain)", dir.display());
    }
    let ts = TimeSeries::read(dir).with_context(|| format!("{}: no timeseries.csv", dir.display()))?;
    let col = |name: &str| {
        ts.values(name)
            .with_context(|| format!("{}: timeseries.csv has no {name}", dir.display()))
    };
    let (times, n_mean, rg_star) = (col("time_s")?, col("n_mean")?, col("rg_star")?);
    let spread = ts.values("wall_normal_spread");
    let mut run = LongRun {
        name: dir.file_name().unwrap_or_default().to_string_lossy().into(),
        primaries: d.solid_count as f64,
        strain_rate,
        strain: vec![],
        times: vec![],
        n_mean: vec![],
        rg_star: vec![],
        spread: vec![],
    };
    for k in 0..times.len() {
        if let (Some(t), Some(n), Some(rg)) = (times[k], n_mean[k], rg_star[k]) {
            run.times.push(t);
            run.strain.push(t * strain_rate);
            run.n_mean.push(n);
            run.rg_star.push(rg);
            if let Some(s) = &spread {
                run.spread.push(s[k].unwrap_or(f64::NAN));
            }
        }
    }
    if run.times.len() < 40 {
        bail!("{}: too few samples ({})", dir.display(), run.times.len());
    }
    Ok(run)
}

/// Where `floc run --until-steady` would have stopped with a shortest steady window of
/// `min_window` strains: (strains, ⟨n⟩ of the steady window, strain at which it starts). With
/// `watch_spread` and a recorded wall-normal spread, that series must be steady too, as floc
/// run requires today.
fn replay(run: &LongRun, min_window: f64, watch_spread: bool) -> Option<(f64, f64, f64)> {
    let opts = SteadyOptions {
        min_window: min_window / run.strain_rate,
        ..SteadyOptions::default()
    };
    (1..=run.times.len())
        .filter(|&k| run.strain[k - 1] >= MIN_STEADY_STRAINS)
        .find_map(|k| {
            if watch_spread && !run.spread.is_empty() {
                detect_steady_watching(&run.times[..k], &run.n_mean[..k], &[&run.spread[..k]], &opts)
            } else {
                detect_steady(&run.times[..k], &run.n_mean[..k], &opts)
            }
            .map(|s| (run.strain[k - 1], s.mean, s.start_time * run.strain_rate))
        })
}

/// The last quarter's mean of ⟨n⟩ of a run stopped at `strains`, as `floc run` reports it
/// (None past the run's end).
fn stopped_at(run: &LongRun, strains: f64) -> Option<f64> {
    if *run.strain.last()? < strains * 0.999 {
        return None;
    }
    let k = run.strain.partition_point(|&s| s <= strains);
    last_quarter(&run.times[..k], &run.n_mean[..k]).map(|q| q.mean)
}

const COLOURS: [&str; 6] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];

/// ⟨n⟩ (or R_g*) against shear strain for every run, with each run's replayed stop marked.
fn plot(runs: &[LongRun], stops: &[Option<(f64, f64, f64)>], rg: bool) -> String {
    let (w, h) = (760.0, 380.0);
    let (l, r, t, b) = (70.0, 200.0, 36.0, 50.0);
    let xmax = runs.iter().map(|r| *r.strain.last().unwrap()).fold(0.0, f64::max);
    let ys = |run: &LongRun| {
        if rg {
            run.rg_star.clone()
        } else {
            run.n_mean.clone()
        }
    };
    let ymax = runs.iter().flat_map(&ys).fold(0.0, f64::max) * 1.05;
    let px = |x: f64| l + x / xmax * (w - l - r);
    let py = |y: f64| h - b - y / ymax * (h - t - b);
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n");
    let what = if rg {
        "R_g* (mean over aggregates)"
    } else {
        "⟨n⟩"
    };
    let _ = writeln!(s, "<text x=\"{}\" y=\"22\" font-size=\"14\" text-anchor=\"middle\">{what} against shear strain; ▼ where --until-steady would stop</text>", (w - r + l) / 2.0);
    let _ = writeln!(
        s,
        "<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#333\"/>",
        w - l - r,
        h - t - b
    );
    for k in 0..=5 {
        let x = xmax * k as f64 / 5.0;
        let y = ymax * k as f64 / 5.0;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{x:.0}</text>",
            px(x),
            h - b + 16.0
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{y:.2}</text>",
            l - 6.0,
            py(y) + 4.0
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">shear strain γ̇ t</text>",
        (w - r + l) / 2.0,
        h - 12.0
    );
    for (i, run) in runs.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        let y = ys(run);
        let mut d = String::new();
        for (k, (&x, &v)) in run.strain.iter().zip(&y).enumerate() {
            let _ = write!(d, "{}{:.1} {:.1}", if k == 0 { "M" } else { " L" }, px(x), py(v));
        }
        let _ = writeln!(
            s,
            "<path d=\"{d}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1.2\"/>"
        );
        if let Some((at, _, _)) = stops[i] {
            let k = run.strain.partition_point(|&x| x < at).min(run.strain.len() - 1);
            let (x, yv) = (px(at), py(y[k]));
            let _ = writeln!(
                s,
                "<path d=\"M{} {} l10 0 l-5 9 z\" fill=\"{c}\" stroke=\"#000\" stroke-width=\"0.5\"/>",
                x - 5.0,
                yv - 14.0
            );
        }
        let ly = t + 14.0 + 18.0 * i as f64;
        let _ = writeln!(s, "<line x1=\"{}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{c}\" stroke-width=\"2\"/><text x=\"{}\" y=\"{}\">{}</text>", w - r + 10.0, w - r + 30.0, w - r + 36.0, ly + 4.0, run.name);
    }
    s.push_str("</svg>\n");
    s
}

/// The head of the generated table: where the detector stops without a shortest window, and
/// with floc's.
fn table_header() -> String {
    format!(
        "| run | strains run | ⟨n⟩ over the second half (mean ± sd, range) | n* there | stops at, no shortest window | its n* | within ± 2 sd? | stops at, window ≥ {MIN_STEADY_WINDOW_STRAINS:.0} strains (floc's rule) | its n* | within ± 2 sd? | 100 strains: n* | 300 strains: n* |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
}

/// Runs the study over `dirs` and writes `out` (markdown) with its two pictures beside it.
pub fn study(dirs: &[PathBuf], out: &Path) -> Result<()> {
    let runs: Vec<LongRun> = dirs.iter().map(|d| load(d)).collect::<Result<_>>()?;
    let stops: Vec<_> = runs
        .iter()
        .map(|r| replay(r, MIN_STEADY_WINDOW_STRAINS, true))
        .collect();
    let stops_before: Vec<_> = runs.iter().map(|r| replay(r, 0.0, false)).collect();
    let stem = out.with_extension("");
    let stem_name = stem.file_name().unwrap_or_default().to_string_lossy();
    let pics = out.parent().unwrap_or(Path::new(".")).join(stem_name.as_ref());
    std::fs::create_dir_all(&pics)?;
    for (rg, file) in [(false, "n-mean"), (true, "rg-star")] {
        let svg = plot(&runs, &stops, rg);
        std::fs::write(pics.join(format!("{file}.svg")), &svg)?;
        crate::picture::write_png(&svg, &pics.join(format!("{file}.png")))?;
    }
    let mut md = table_header();
    for ((run, stop), before) in runs.iter().zip(&stops).zip(&stops_before) {
        let end = *run.strain.last().unwrap();
        let k = run.strain.partition_point(|&s| s < end / 2.0);
        let half = &run.n_mean[k..];
        let (m, sd) = mean_sd(half);
        let (lo, hi) = half
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let ns = |n: f64| format!("{:.4}", n / run.primaries);
        let judge = |stop: &Option<(f64, f64, f64)>| match stop {
            Some((at, n, from)) => format!(
                "{at:.0} (window from {from:.0}) | {} | {}",
                ns(*n),
                if (n - m).abs() <= 2.0 * sd {
                    "yes"
                } else {
                    "**no**"
                }
            ),
            None => format!("not by {end:.0} | – | –"),
        };
        let fixed = |st: f64| stopped_at(run, st).map_or("–".into(), ns);
        let _ = writeln!(
            md,
            "| {} | {end:.0} | {m:.2} ± {sd:.2} ({lo:.2}–{hi:.2}) | {} | {} | {} | {} | {} |",
            run.name,
            ns(m),
            judge(before),
            judge(stop),
            fixed(100.0),
            fixed(300.0)
        );
    }
    let table_start = "<!-- steady-study table: generated, do not edit -->";
    let table_end = "<!-- end of steady-study table -->";
    let generated = format!("{table_start}\n{md}{table_end}");
    // The page's prose stays; only the generated table between its markers is replaced.
    let old = std::fs::read_to_string(out).unwrap_or_else(|_| {
        format!("# Steady states\n\n![⟨n⟩ against strain]({stem_name}/n-mean.png)\n\n![R_g* against strain]({stem_name}/rg-star.png)\n")
    });
    let page = crate::page::splice(&old, table_start, table_end, &generated);
    std::fs::write(out, page)?;
    eprintln!("steady-study: {} runs → {}", runs.len(), out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn synthetic(f: impl Fn(f64) -> f64) -> LongRun {
        // One sample a strain, 600 strains, γ̇ = 100/s.
        let strain: Vec<f64> = (0..=600).map(f64::from).collect();
        LongRun {
            name: "synthetic".into(),
            primaries: 100.0,
            strain_rate: 100.0,
            times: strain.iter().map(|s| s / 100.0).collect(),
            n_mean: strain.iter().map(|&s| f(s)).collect(),
            rg_star: vec![1.0; strain.len()],
            spread: vec![],
            strain,
        }
    }

    #[test]
    fn the_published_page_has_the_tables_header() {
        // docs/steady.md's table comes from runs not kept in the repository: its head, written
        // by hand where the generator's text changes, must be the generator's.
        let page = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/steady.md");
        let page = std::fs::read_to_string(page).unwrap();
        let start = "<!-- steady-study table: generated, do not edit -->\n";
        let table = &page[page.find(start).expect("the page has the table") + start.len()..];
        assert!(
            table.starts_with(&table_header()),
            "{}",
            table.chars().take(400).collect::<String>()
        );
    }

    #[test]
    fn a_ramp_is_never_steady_and_a_plateau_is_found_after_its_ramp() {
        // A steady ramp: the drift test must refuse it at every length.
        assert!(replay(&synthetic(|s| 1.0 + 0.01 * s), 0.0, false).is_none());
        // Ramp to 200 strains, then a noisy plateau at 3 (a deterministic ±0.1 wobble).
        let run = synthetic(|s| {
            if s < 200.0 {
                1.0 + 0.01 * s
            } else {
                3.0 + 0.1 * (s * 1.7).sin()
            }
        });
        let (at, n, from) = replay(&run, 0.0, false).unwrap();
        assert!(at > 200.0 && from >= 190.0, "stops at {at}, window from {from}");
        assert!((n - 3.0).abs() < 0.05, "{n}");
        // A shortest window of 200 strains: not before 200 strains of plateau.
        let (at, _, from) = replay(&run, 200.0, true).unwrap();
        assert!(
            at - from >= 200.0 && at >= 390.0,
            "stops at {at}, window from {from}"
        );
        // A run stopped at 100 strains reads the ramp: about 1.9, not the plateau's 3.
        let early = stopped_at(&run, 100.0).unwrap();
        assert!((early - 1.875).abs() < 0.02, "{early}");
        assert!(stopped_at(&run, 700.0).is_none());
    }

    #[test]
    fn a_recorded_spread_still_migrating_holds_the_stop_back_until_it_settles() {
        // ⟨n⟩ flat with a ±0.02 wobble from the start; the spread falls from 0.28 towards
        // 0.15 with a decay length of 50 strains (a deterministic ±0.002 wobble).
        let mut run = synthetic(|s| 1.2 + 0.02 * (s * 1.3).sin());
        run.spread = run
            .strain
            .iter()
            .map(|&s| 0.15 + 0.13 * (-s / 50.0).exp() + 0.002 * (s * 2.1).sin())
            .collect();
        let (alone, ..) = replay(&run, 200.0, false).unwrap();
        let (watching, n, from) = replay(&run, 200.0, true).unwrap();
        // Alone, ⟨n⟩ is steady once its window spans 200 strains; watching the spread, not
        // before the decay has fallen to the size of the wobble (0.13 e^{-s/50} ≈ 0.002 at
        // s ≈ 210), and the window then starts where the spread has settled.
        assert!(alone < 260.0, "{alone}");
        assert!(watching > alone + 100.0 && from > 200.0, "{watching} from {from}");
        assert!((n - 1.2).abs() < 0.01, "{n}");
    }
}
