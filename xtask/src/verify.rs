//! `cargo xtask verify [--quick] [--case N,M,..] [--out DIR]`: runs the verification cases of
//! `floc-verify` (crates/verify) and writes the error-against-run-time report —
//! `verification.md`, one SVG + PNG picture per case, the stability table — then exits
//! non-zero if any case missed its tolerance or any stability row its expected outcome.
//!
//! The full report goes to `docs/` (committed); `--quick` runs the cheapest rungs and writes
//! to `target/verify-quick/` unless `--out` says otherwise.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use floc_verify::stability::describe;
use floc_verify::{run_group, stability_table, Case, Mode, StabilityRow};

use crate::picture::{loglog_svg, write_png, Series};

/// Runs the cases (`quick`: the cheapest rungs; `only`: these groups) into `out`.
pub fn verify_cmd(root: &Path, quick: bool, only: Option<Vec<String>>, out: Option<PathBuf>) -> Result<()> {
    let mode = if quick { Mode::Quick } else { Mode::Full };
    let out = out.unwrap_or_else(|| match mode {
        Mode::Full if only.is_none() => root.join("docs"),
        _ => root.join("target/verify-quick"),
    });
    let groups: Vec<String> = match &only {
        Some(list) => list.clone(),
        None => floc_verify::groups()
            .iter()
            .map(|g| g.0.to_string())
            .chain(["13-15".to_string()])
            .collect(),
    };
    let t0 = Instant::now();
    let mut cases: Vec<Case> = Vec::new();
    let mut table: Option<Vec<StabilityRow>> = None;
    for g in &groups {
        let tg = Instant::now();
        if matches!(g.as_str(), "13" | "14" | "15" | "13-15") {
            if table.is_none() {
                table = Some(stability_table(mode == Mode::Quick));
            }
        } else {
            match run_group(g, mode) {
                Ok(c) => cases.extend(c),
                Err(e) => bail!("case {g}: {e}"),
            }
        }
        eprintln!("verify: case {g} done in {:.1} s", tg.elapsed().as_secs_f64());
    }
    let total = t0.elapsed().as_secs_f64();
    let failed = write_report(&out, mode, &cases, table.as_deref(), total)?;
    println!("{}", out.join("verification.md").display());
    if failed.is_empty() {
        println!(
            "verify: all {} cases and {} stability rows pass ({total:.0} s)",
            cases.len(),
            table.map_or(0, |t| t.len())
        );
        Ok(())
    } else {
        bail!("verify: {} failed: {}", failed.len(), failed.join("; "))
    }
}

/// The machine line of the reports (verification and bench): CPU model and core count.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!(
        "{cpu}, {} cores",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    )
}

/// UTC date and time now, `YYYY-MM-DD HH:MM` (civil-from-days, Hinnant's algorithm).
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60
    )
}

pub fn git_commit(root: &Path) -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(root)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

fn sci(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v:.3e}")
    }
}

/// Writes the report and pictures; returns the names of what failed.
fn write_report(
    out: &Path,
    mode: Mode,
    cases: &[Case],
    table: Option<&[StabilityRow]>,
    total: f64,
) -> Result<Vec<String>> {
    let pics = out.join("verification");
    std::fs::create_dir_all(&pics).with_context(|| format!("creating {}", pics.display()))?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap_or(Path::new("."));
    let mut failed = Vec::new();
    let mut doc = String::new();
    let _ = write!(
        doc,
        "# floc verification report\n\n\
         Generated by `cargo xtask verify{}` — not written by hand. Run on {}, {} (commit {}), in {:.0} s.\n\
         Every verification case (`crates/verify`) runs through the real stepper over a ladder of settings; \
         each table gives the error against the exact or reference solution, the wall time of the rung, \
         and the observed order p (least-squares slope of ln error against ln of the refinement parameter; \
         q the same against ln run time). A verdict passes when the finest rung is within the tolerance, the \
         order lies in its expected range where one is stated, the error falls at every refinement where the \
         case says it must, and every named check holds. `cargo xtask verify` exits non-zero otherwise.\n\n",
        if mode == Mode::Quick { " --quick" } else { "" },
        machine(),
        utc_now(),
        git_commit(root),
        total
    );
    doc.push_str("| case | title | verdict |\n|---|---|---|\n");
    for c in cases {
        let v = c.verdict();
        if !v.pass {
            failed.push(format!("case {} ({})", c.id, v.line));
        }
        let _ = writeln!(doc, "| [{}](#case-{}) | {} | {} |", c.id, c.id, c.title, v.line);
    }
    if let Some(t) = table {
        let bad = t.iter().filter(|r| !r.pass()).count();
        if bad > 0 {
            failed.push(format!("{bad} stability rows"));
        }
        let _ = writeln!(
            doc,
            "| [13–15](#stability) | Stability: stiff, extreme and degenerate settings | {} of {} rows as expected |",
            t.len() - bad,
            t.len()
        );
    }
    for c in cases {
        let v = c.verdict();
        let _ = write!(
            doc,
            "\n<a id=\"case-{}\"></a>\n## {} — {}\n\nError: {}. Tolerance {:.1e}{}.\n\n",
            c.id,
            c.id,
            c.title,
            c.metric,
            c.tolerance,
            c.expected_order.map_or(String::new(), |(lo, hi)| format!(
                ", expected order in [{lo}, {hi}]"
            ))
        );
        if !c.rungs.is_empty() {
            let _ = writeln!(
                doc,
                "| setting ({}) | error | run time (s) | figures |\n|---|---|---|---|",
                c.param
            );
            for r in &c.rungs {
                let _ = writeln!(
                    doc,
                    "| {} | {} | {:.3e} | {} |",
                    r.setting,
                    sci(r.error),
                    r.seconds,
                    r.detail
                );
            }
            doc.push('\n');
        }
        let what = if c.reports_order() {
            "Observed order p"
        } else {
            "Slope (not a convergence study, see below) p"
        };
        match (c.order(), c.cost_order()) {
            (Some(p), Some(q)) => {
                let _ = writeln!(
                    doc,
                    "{what} = {p:.2} in {}; error ∝ (run time)^{q:.2}.\n",
                    c.param
                );
            }
            (Some(p), None) => {
                let _ = writeln!(doc, "{what} = {p:.2} in {}.\n", c.param);
            }
            _ => {}
        }
        for (name, ok) in &c.checks {
            let _ = writeln!(doc, "- [{}] {name}", if *ok { "x" } else { " " });
        }
        if !c.checks.is_empty() {
            doc.push('\n');
        }
        if !c.note.is_empty() {
            let _ = writeln!(doc, "{}\n", c.note);
        }
        let _ = writeln!(doc, "**{}**\n", v.line);
        if !c.rungs.is_empty() {
            let svg = loglog_svg(
                &format!("case {}: {}", c.id, c.title),
                "run time (s)",
                "error",
                &[Series {
                    name: String::new(),
                    colour: if v.pass { "#1f77b4" } else { "#d62728" },
                    points: c.rungs.iter().map(|r| (r.seconds, r.error)).collect(),
                    joined: true,
                }],
                (c.tolerance > 0.0).then_some((c.tolerance, "tolerance")),
            );
            let stem = format!("case-{}", c.id);
            std::fs::write(pics.join(format!("{stem}.svg")), &svg)?;
            write_png(&svg, &pics.join(format!("{stem}.png")))?;
            let _ = writeln!(doc, "![error against run time, case {}](verification/{stem}.png) ([SVG](verification/{stem}.svg))\n", c.id);
        }
    }
    if let Some(t) = table {
        doc.push_str(
            "\n<a id=\"stability\"></a>\n## 13–15 — Stability: stiff, extreme and degenerate settings\n\n\
             Each row runs its scene (or asks for it to be validated) and must give the expected outcome: a \
             bounded run (every speed finite and below the bound; walls included, so the top wall's U is the \
             floor) with the step and DEM sub-steps floc chose, or a refusal whose message names the key, the \
             value and the bound. A panic is caught and fails its row.\n\n\
             | case | setting | expected | outcome | run time (s) | as expected |\n|---|---|---|---|---|---|\n",
        );
        for r in t {
            let expect = match &r.expect {
                floc_verify::Expect::Bounded { max_speed, warning } => format!(
                    "bounded, speed ≤ {max_speed:.2e} m/s{}",
                    warning.map_or(String::new(), |w| format!(", warns about {w}"))
                ),
                floc_verify::Expect::Refused(s) => format!("refused, naming `{s}`"),
                floc_verify::Expect::WarnedThenBoundedOrStopped { max_speed, warning } => {
                    format!("warns about {warning}, then bounded (speed ≤ {max_speed:.2e} m/s) or stopped by a guard")
                }
            };
            let _ = writeln!(
                doc,
                "| {} | {} | {} | {} | {:.2} | {} |",
                r.case,
                r.setting,
                expect,
                describe(&r.outcome).replace('|', "/"),
                r.seconds,
                if r.pass() { "yes" } else { "**NO**" }
            );
        }
    }
    std::fs::write(out.join("verification.md"), doc)
        .with_context(|| format!("writing {}", out.join("verification.md").display()))?;
    Ok(failed)
}
