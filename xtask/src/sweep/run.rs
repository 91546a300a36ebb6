//! Running the grid: the queue of cases (resumed or rerun from scratch), the failure
//! summary, the SLURM script, and the merge of shard outputs.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};

use super::grid::{scene_text, Case, Grid};
use super::lock::{claim, lock_tables, Claim};
use super::report::report;
use super::state::{case_state, case_state_in, CaseState};

/// Runs the grid's cases (slice `shard` = (i, n): every case k with k mod n = i − 1). A case
/// is its whole scene text: one finished with that scene is kept, one of another scene (an
/// earlier sweep with other settings into the same folder) is cleared and rerun from
/// scratch, one with a checkpoint and no final summary continues from it. Fails, after the
/// tables are written, when any case failed.
pub fn run(floc: &Path, grid: &Grid, out: &Path, jobs: usize, shard: (usize, usize)) -> Result<()> {
    grid.validate()?;
    grid.validate_scenes()?;
    let cases: Vec<Case> = grid
        .cases()
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % shard.1 == shard.0 - 1)
        .map(|(_, c)| c)
        .collect();
    std::fs::create_dir_all(out.join("cases"))?;
    let mut todo: Vec<Case> = Vec::new();
    for c in &cases {
        let dir = out.join("cases").join(c.name());
        match case_state_in(out, &c.name(), &scene_text(c, grid)) {
            CaseState::Ok(_) => {}
            CaseState::Stale(why) => {
                eprintln!(
                    "sweep: case {}: {why}; rerunning it from scratch (its old outputs removed)",
                    c.name()
                );
                std::fs::remove_dir_all(&dir)
                    .with_context(|| format!("cannot clear stale case folder {}", dir.display()))?;
                todo.push(c.clone());
            }
            // Running in another sweep into this folder: its lock says so, and the queue
            // below leaves it alone.
            CaseState::Interrupted | CaseState::Failed(_) | CaseState::NotRun | CaseState::Running => {
                todo.push(c.clone())
            }
        }
    }
    eprintln!(
        "sweep: {} cases, {} to run, {jobs} at a time, into {}",
        cases.len(),
        todo.len(),
        out.display()
    );
    let queue = Arc::new(Mutex::new(todo.clone()));
    let done = Arc::new(Mutex::new(0usize));
    let running = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    // The cases running now, whose progress a watcher prints every minute.
    let current: Arc<Mutex<Vec<(String, PathBuf)>>> = Arc::new(Mutex::new(Vec::new()));
    let finished = Arc::new(AtomicBool::new(false));
    let watcher = {
        let (current, finished) = (current.clone(), finished.clone());
        std::thread::spawn(move || watch_running(current, finished, Duration::from_secs(60)))
    };
    let start = Instant::now();
    let total = todo.len();
    let handles: Vec<_> = (0..jobs.max(1))
        .map(|_| {
            let running = running.clone();
            let current = current.clone();
            let (queue, done, floc, out, grid) = (
                queue.clone(),
                done.clone(),
                floc.to_path_buf(),
                out.to_path_buf(),
                grid.clone(),
            );
            std::thread::spawn(move || loop {
                let Some(case) = queue.lock().unwrap().pop() else {
                    break;
                };
                let dir = out.join("cases").join(case.name());
                // Under the case's lock, the case as it is now: another sweep into this folder
                // may have started or finished it since this one listed it.
                let lock = claim(&out, &case.name());
                let now = case_state(&dir, &scene_text(&case, &grid));
                let theirs = match (&lock, &now) {
                    (Claim::Theirs, _) => Some("running in another sweep into this folder"),
                    (_, CaseState::Ok(_)) => Some("finished meanwhile by another sweep"),
                    _ => None,
                };
                if let Some(why) = theirs {
                    let mut d = done.lock().unwrap();
                    *d += 1;
                    eprintln!("sweep: {}/{total} done (left alone: {}, {why})", *d, case.name());
                    continue;
                }
                let resume = matches!(now, CaseState::Interrupted);
                running.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                current.lock().unwrap().push((case.name(), dir.clone()));
                let _ = std::fs::create_dir_all(&dir);
                let scene = dir.join("scene-in.ron");
                let mut cmd = Command::new(&floc);
                if resume {
                    // An interrupted case (of this very scene) continues from its checkpoint.
                    cmd.arg("resume").arg(&dir).args(["--threads", "1"]);
                } else {
                    let _ = std::fs::write(&scene, scene_text(&case, &grid));
                    // --force: the folder may hold the outputs of this case's failed run,
                    // which floc run would otherwise refuse to replace.
                    cmd.arg("run")
                        .arg(&scene)
                        .arg("--out")
                        .arg(&dir)
                        .args(["--threads", "1", "--force"]);
                }
                let status = cmd
                    .stderr(
                        std::fs::File::create(dir.join("stderr.txt"))
                            .map(std::process::Stdio::from)
                            .unwrap_or(std::process::Stdio::null()),
                    )
                    .stdout(std::process::Stdio::null())
                    .status();
                if let Err(e) = &status {
                    // floc did not start: say why where the case's errors go.
                    let _ = std::fs::write(
                        dir.join("stderr.txt"),
                        format!("cannot start {}: {e}\n", floc.display()),
                    );
                }
                current.lock().unwrap().retain(|(n, _)| *n != case.name());
                let mut d = done.lock().unwrap();
                *d += 1;
                let now_running = running.fetch_sub(1, std::sync::atomic::Ordering::SeqCst) - 1;
                let elapsed = start.elapsed().as_secs_f64();
                let eta = elapsed / *d as f64 * (total - *d) as f64;
                let ok = matches!(status, Ok(s) if s.success());
                eprintln!(
                    "sweep: {}/{total} done, {now_running} running, ETA {} (last: {} {})",
                    *d,
                    hms(eta),
                    case.name(),
                    if ok { "ok" } else { "FAILED, see its stderr.txt" }
                );
                drop(lock);
            })
        })
        .collect();
    for h in handles {
        let _ = h.join();
    }
    finished.store(true, Ordering::SeqCst);
    let _ = watcher.join();
    // Two sweeps into one folder write its tables one after the other, each from the cases as
    // they are when it writes: the one that writes last has them all.
    let _tables = lock_tables(out);
    let failed = report(grid, out)?;
    fail_if_any(&failed, out)
}

/// Particle-steps per second of the reference cell on two cores of an AMD EPYC (1 333
/// particles, 330 770 steps in 4.4 minutes): the rate `--dry-run`'s estimates assume. A sweep
/// runs each case on one thread, 1.2–1.6× slower (docs/running.md, Threads).
const PARTICLE_STEPS_PER_S: f64 = 1.67e6;

/// `h:mm:ss` (or `m:ss`) of `seconds`.
fn hms(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    let (h, m, s) = (s / 3600, (s / 60) % 60, s % 60);
    if h > 0 {
        format!("{h}:{m:02}:{s:02}")
    } else {
        format!("{m}:{s:02}")
    }
}

/// `--dry-run`: the cases of slice `shard` with their steps, shear strains and estimated
/// wall time, and whether `out` already holds them finished; runs, writes and builds nothing.
pub fn dry_run(grid: &Grid, out: &Path, jobs: usize, shard: (usize, usize)) -> Result<String> {
    use std::fmt::Write as _;
    grid.validate()?;
    grid.validate_scenes()?;
    let mut text = String::new();
    let mut total = 0.0;
    let mut todo = 0;
    let cases: Vec<Case> = grid
        .cases()
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % shard.1 == shard.0 - 1)
        .map(|(_, c)| c)
        .collect();
    let at_most = if grid.until_steady {
        " (at most: until steady)"
    } else {
        ""
    };
    let _ = writeln!(
        text,
        "{:<34} {:>9} {:>9} {:>10}  state\n",
        "case", "steps", "strains", "wall time"
    );
    for c in &cases {
        let scene_text = scene_text(c, grid);
        let scene = floc_core::Scene::from_ron(&scene_text)?;
        let (d, plan) = floc_coupling::validate(&scene)?;
        let t = grid.case_time(c.re);
        let steps = ((t / plan.dt) - 1e-9).ceil().max(1.0);
        let strains = t * super::grid::shear_rate(c.re);
        let wall = d.counts.total as f64 * steps / PARTICLE_STEPS_PER_S;
        let state = match case_state_in(out, &c.name(), &scene_text) {
            CaseState::Ok(_) => "done (kept)",
            CaseState::Interrupted => {
                todo += 1;
                total += wall;
                "interrupted (resumed)"
            }
            _ => {
                todo += 1;
                total += wall;
                "to run"
            }
        };
        let _ = writeln!(
            text,
            "{:<34} {:>9} {:>9.1} {:>10}  {state}",
            c.name(),
            steps as u64,
            strains,
            hms(wall)
        );
    }
    let _ = writeln!(
        text,
        "\n{} cases, {todo} to run into {}{at_most}: {} of runs, about {} with {jobs} at a time \
         (wall times at {PARTICLE_STEPS_PER_S:.2e} particle-steps/s, the reference cell on two cores \
         with its 14 DEM sub-steps a step: a case runs on one thread, 1.2–1.6× slower, and a cell of \
         slower shear takes more sub-steps a step, so read these as lower bounds; machines differ)",
        cases.len(),
        out.display(),
        hms(total),
        hms(total / jobs.max(1).min(todo.max(1)) as f64)
    );
    Ok(text)
}

/// The last progress line (`step …/… (… %), …, ETA …`) in a case's stderr.txt.
fn latest_progress(stderr: &str) -> Option<&str> {
    stderr
        .lines()
        .rev()
        .map(|l| l.rsplit('\r').next().unwrap_or(l).trim())
        .find(|l| l.starts_with("step ") && l.contains(" ETA "))
}

/// Every `every` while `done` is false, prints the progress of each case in `running` (its
/// name and folder), from the last progress line floc wrote into its stderr.txt.
fn watch_running(running: Arc<Mutex<Vec<(String, PathBuf)>>>, done: Arc<AtomicBool>, every: Duration) {
    let tick = Duration::from_millis(200);
    let mut waited = Duration::ZERO;
    while !done.load(Ordering::SeqCst) {
        std::thread::sleep(tick);
        waited += tick;
        if waited < every {
            continue;
        }
        waited = Duration::ZERO;
        let now: Vec<(String, PathBuf)> = running.lock().unwrap().clone();
        for (name, dir) in now {
            let text = std::fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default();
            match latest_progress(&text) {
                Some(line) => eprintln!("sweep: running {name}: {line}"),
                None => eprintln!("sweep: running {name}: starting"),
            }
        }
    }
}

/// An error naming every failed case (also listed in index.md), or Ok.
fn fail_if_any(failed: &[(String, String)], out: &Path) -> Result<()> {
    fail_or_missing(failed, &[], out)
}

/// [`fail_if_any`], with the cases `missing` from every shard said apart from those that failed.
fn fail_or_missing(failed: &[(String, String)], missing: &[(String, String)], out: &Path) -> Result<()> {
    if failed.is_empty() && missing.is_empty() {
        return Ok(());
    }
    if !failed.is_empty() {
        eprintln!("sweep: {} cases FAILED:", failed.len());
        for (name, e) in failed {
            eprintln!("  {name}: {e}");
        }
    }
    if !missing.is_empty() {
        eprintln!("sweep: {} cases NOT FINISHED:", missing.len());
        for (name, why) in missing {
            eprintln!("  {name}: {why}");
        }
    }
    let mut why = Vec::new();
    if !failed.is_empty() {
        why.push(format!(
            "{} cases failed (listed above and in {}; each folder's stderr.txt has the details)",
            failed.len(),
            out.join("index.md").display()
        ));
    }
    if !missing.is_empty() {
        why.push(format!(
            "{} cases are not finished in any shard folder (listed above)",
            missing.len()
        ));
    }
    bail!("{}", why.join("; "))
}

/// Quotes `s` for bash (single quotes).
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// `--emit-slurm FILE`: writes a bash script that submits the grid to SLURM as a job array of
/// `shards` tasks (task I runs `xtask sweep <grid> --shard I/shards` into `OUT/shard-I`, with
/// `cpus` cases at a time) and a merge job that runs after every task succeeded and writes the
/// tables and maps into `OUT`. `bash FILE` builds the binaries once on the submit host and
/// submits; extra sbatch options (partition, account, time) go in `FLOC_SBATCH_OPTS`.
pub fn emit_slurm(
    file: &Path,
    root: &Path,
    target: &Path,
    grid_args: &[String],
    out: &Path,
    shards: usize,
    cpus: usize,
) -> Result<()> {
    let grid: Vec<String> = grid_args.iter().map(|a| shell_quote(a)).collect();
    let script = format!(
        r#"#!/usr/bin/env bash
# floc sweep on SLURM, written by `cargo xtask sweep --emit-slurm`.
#   bash THIS_FILE             builds once, then submits {shards} array tasks and a merge job
#   FLOC_SBATCH_OPTS="--partition=p --time=2:00:00" bash THIS_FILE   adds sbatch options
# Task I runs shard I/{shards} of the grid into OUT/shard-I (resumable: resubmitting skips
# finished cases); the merge job, after every task succeeded, writes OUT/index.md, the tables
# and the maps.
set -euo pipefail
REPO={repo}
TARGET={target}
OUT={out}
SHARDS={shards}
CPUS={cpus}
GRID=({grid})
XTASK="$TARGET/release/xtask"
export FLOC_BIN="$TARGET/release/floc"
case "${{1:-submit}}" in
shard)
    exec "$XTASK" sweep "${{GRID[@]}}" --jobs "$CPUS" --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" --out "$OUT/shard-$SLURM_ARRAY_TASK_ID"
    ;;
merge)
    dirs=()
    for i in $(seq 1 "$SHARDS"); do dirs+=("$OUT/shard-$i"); done
    exec "$XTASK" sweep merge "${{GRID[@]}}" --out "$OUT" "${{dirs[@]}}"
    ;;
submit)
    (cd "$REPO" && CARGO_TARGET_DIR="$TARGET" cargo build --release -p xtask -p floc)
    mkdir -p "$OUT/slurm"
    read -r -a extra <<< "${{FLOC_SBATCH_OPTS:-}}"
    array=$(sbatch --parsable "${{extra[@]}}" --job-name=floc-sweep --array="1-$SHARDS"         --cpus-per-task="$CPUS" --output="$OUT/slurm/shard-%a.out" "$0" shard)
    array=${{array%%;*}}
    merge=$(sbatch --parsable "${{extra[@]}}" --job-name=floc-merge --dependency="afterok:$array"         --output="$OUT/slurm/merge.out" "$0" merge)
    echo "submitted job array $array ($SHARDS tasks) and merge job ${{merge%%;*}}; results in $OUT/index.md"
    ;;
*)
    echo "usage: bash $0 [submit|shard|merge]" >&2
    exit 2
    ;;
esac
"#,
        repo = shell_quote(&root.display().to_string()),
        target = shell_quote(&target.display().to_string()),
        out = shell_quote(&out.display().to_string()),
        grid = grid.join(" "),
    );
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(file, script).with_context(|| format!("writing {}", file.display()))?;
    Ok(())
}

/// `sweep merge`: gathers the case folders of several shard outputs into `out` and writes the
/// tables and maps of the grid. A case is taken from the first shard where it finished ok with
/// the grid's scene, else from the first where it failed with it (so that its error shows);
/// copies of another scene are never taken. Fails when a case failed or is missing.
pub fn merge(grid: &Grid, out: &Path, shards: &[PathBuf]) -> Result<()> {
    grid.validate()?;
    if shards.is_empty() {
        bail!("sweep merge: give the shard folders to merge");
    }
    std::fs::create_dir_all(out.join("cases"))?;
    let mut missing = Vec::new();
    for case in grid.cases() {
        let scene = scene_text(&case, grid);
        let target = out.join("cases").join(case.name());
        if matches!(case_state(&target, &scene), CaseState::Ok(_)) {
            continue;
        }
        let mut failed_copy: Option<PathBuf> = None;
        let mut ok_copy: Option<PathBuf> = None;
        let mut interrupted: Option<PathBuf> = None;
        for shard in shards {
            let source = shard.join("cases").join(case.name());
            match case_state_in(shard, &case.name(), &scene) {
                CaseState::Ok(_) => {
                    ok_copy = Some(source);
                    break;
                }
                CaseState::Failed(_) if failed_copy.is_none() => failed_copy = Some(source),
                CaseState::Stale(why) => eprintln!("sweep merge: {} not taken: {why}", source.display()),
                CaseState::Interrupted | CaseState::Running if interrupted.is_none() => {
                    interrupted = Some(shard.clone())
                }
                _ => {}
            }
        }
        match ok_copy.or(failed_copy) {
            Some(source) => {
                if target.exists() {
                    std::fs::remove_dir_all(&target)
                        .with_context(|| format!("cannot clear {}", target.display()))?;
                }
                copy_dir(&source, &target)?;
            }
            None if matches!(case_state(&target, &scene), CaseState::Failed(_)) => {}
            None => missing.push((
                case.name(),
                match interrupted {
                    // Running, or stopped with its checkpoint: its sweep, run again, continues it.
                    Some(shard) => format!("interrupted or still running in {}", shard.display()),
                    None => "in no shard folder".to_string(),
                },
            )),
        }
    }
    let failed = report(grid, out)?;
    fail_or_missing(&failed, &missing, out)
}

pub(crate) fn copy_dir(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let dest = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_dir(&entry.path(), &dest)?;
        } else {
            std::fs::copy(entry.path(), &dest)
                .with_context(|| format!("cannot copy {}", entry.path().display()))?;
        }
    }
    Ok(())
}

/// Default folder of a sweep.
pub fn default_out() -> PathBuf {
    PathBuf::from("runs/sweep")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stand-in for `floc run SCENE --out DIR --threads 1 --force` and `floc resume DIR
    /// --threads 1`: logs each call (`run` or `resume` and the case) and writes a summary
    /// whose n* grows with Ad (read back from the case name). While `dir/fail-6e-4` exists,
    /// the cases at Ad = 6e-4 fail as a guard-stopped run does (failed summary, exit 3).
    fn fake_floc(dir: &Path) -> (PathBuf, PathBuf) {
        let fake = dir.join("fake-floc.sh");
        let log = dir.join("calls.log");
        let script = r#"#!/bin/sh
if [ "$1" = resume ]; then dir="$2"; else dir="$4"; fi
echo "$1 $(basename "$dir")" >> 'LOG'
ad=$(basename "$dir" | sed 's/.*-ad\(.*\)-s[0-9]*$/\1/')
mkdir -p "$dir"
if [ -e 'MARKER' ] && [ "$ad" = 6e-4 ]; then
    echo '{"schema_version":1,"status":"failed","error":"step 12: Solid particle 3 left the channel","n_star":0.5,"rg_star":1.0,"shape":"thread","scene_file_fnv1a64":null}' > "$dir/summary.json"
    echo 'error: run failed: step 12: Solid particle 3 left the channel' >&2
    exit 3
fi
printf '{"schema_version":1,"status":"ok","error":null,"n_star":%s,"rg_star":1.0,"shape":"thread","scene_file_fnv1a64":null}' "$(awk "BEGIN{print $ad*10}")" > "$dir/summary.json"
"#;
        let script = script
            .replace("LOG", &log.display().to_string())
            .replace("MARKER", &dir.join("fail-6e-4").display().to_string());
        std::fs::write(&fake, script).unwrap();
        Command::new("chmod").arg("+x").arg(&fake).status().unwrap();
        (fake, log)
    }

    /// An empty scratch folder for test `tag` with the stand-in floc in it: (folder, stand-in,
    /// its call log).
    fn scratch_with_fake_floc(tag: &str) -> (PathBuf, PathBuf, PathBuf) {
        let dir = std::env::temp_dir().join(format!("floc-sweep-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (fake, log) = fake_floc(&dir);
        (dir, fake, log)
    }

    /// The calls logged by the stand-in, one `run CASE` or `resume CASE` each.
    fn calls(log: &Path) -> Vec<String> {
        std::fs::read_to_string(log)
            .map(|s| s.lines().map(str::to_string).collect())
            .unwrap_or_default()
    }

    fn summary_status(dir: &Path) -> String {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        s["status"].as_str().unwrap().to_string()
    }

    #[test]
    fn a_dry_run_lists_the_cases_with_their_steps_and_cost_and_runs_nothing() {
        let dir = std::env::temp_dir().join(format!("floc-sweep-dry-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let out = dir.join("sweep");
        let quick = Grid::preset("quick").unwrap();
        let text = dry_run(&quick, &out, 2, (1, 1)).unwrap();
        let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("jkr-")).collect();
        assert_eq!(rows.len(), 6, "{text}");
        // 0.2 s at the sweep cell's step at Re 15 (c0 = 10 U): 50 770 steps, 75 strains.
        let re15 = rows
            .iter()
            .find(|r| r.starts_with("jkr-a4.2-re15-ad6e-4-s1"))
            .unwrap();
        assert!(
            re15.contains(" 50770 ") && re15.contains(" 75.0 ") && re15.ends_with("to run"),
            "{re15}"
        );
        assert!(text.contains("6 cases, 6 to run into"), "{text}");
        assert!(!out.exists(), "a dry run made {}", out.display());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_progress_of_a_running_case_is_its_last_progress_line() {
        let stderr = "warning: x\nstep 100/1000 (10.0 %), t = 1e-3 s, 50 steps/s, ETA 0:18\nstep 200/1000 (20.0 %), t = 2e-3 s, 50 steps/s, ETA 0:16\n";
        assert_eq!(
            latest_progress(stderr),
            Some("step 200/1000 (20.0 %), t = 2e-3 s, 50 steps/s, ETA 0:16")
        );
        assert_eq!(latest_progress("resuming x at step 3\n"), None);
        assert_eq!(hms(3723.0), "1:02:03");
        assert_eq!(hms(65.0), "1:05");
    }

    #[test]
    fn a_grid_with_an_invalid_scene_runs_no_case() {
        let (dir, fake, log) = scratch_with_fake_floc("invalid");
        let out = dir.join("sweep");
        let mut g = Grid::preset("quick").unwrap();
        g.ad = vec![6e-4, 1e5];
        let e = run(&fake, &g, &out, 2, (1, 1)).unwrap_err().to_string();
        assert!(e.contains("`solids.surface_energy`"), "{e}");
        assert!(calls(&log).is_empty(), "{:?}", calls(&log));
        assert!(!out.exists(), "a run folder was made for an invalid grid");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn two_sweeps_into_one_folder_never_run_a_case_at_once() {
        let (dir, fake, log) = scratch_with_fake_floc("lock");
        let out = dir.join("sweep");
        let quick = Grid::preset("quick").unwrap();
        let busy = quick.cases()[0].name();
        // Another sweep holds the first case: this one runs the other five and leaves it alone.
        let other = claim(&out, &busy);
        assert!(matches!(other, Claim::Mine { _lock: Some(_) }));
        assert!(matches!(claim(&out, &busy), Claim::Theirs));
        run(&fake, &quick, &out, 2, (1, 1)).unwrap();
        let c = calls(&log);
        assert_eq!(c.len(), 5, "{c:?}");
        assert!(!c.iter().any(|l| l.ends_with(&busy)), "{c:?}");
        // Once it lets go (it stopped before writing anything), the next sweep runs it, alone.
        // A child that another test forks in the same moment may hold the lock a few
        // microseconds longer (fork copies the descriptor until exec): a retry takes it then.
        drop(other);
        for _ in 0..100 {
            run(&fake, &quick, &out, 2, (1, 1)).unwrap();
            if calls(&log).len() > 5 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert_eq!(&calls(&log)[5..], [format!("run {busy}")]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_case_another_sweep_has_just_started_is_neither_failed_nor_merged() {
        let (dir, fake, log) = scratch_with_fake_floc("started");
        let out = dir.join("sweep");
        let quick = Grid::preset("quick").unwrap();
        let busy = quick.cases()[0].clone();
        // Another sweep has just started the first case: its folder holds the scene and
        // floc's first progress line, no summary and no checkpoint yet.
        let other = claim(&out, &busy.name());
        assert!(matches!(other, Claim::Mine { _lock: Some(_) }));
        let case = out.join("cases").join(busy.name());
        std::fs::create_dir_all(&case).unwrap();
        std::fs::write(case.join("scene-in.ron"), scene_text(&busy, &quick)).unwrap();
        std::fs::write(case.join("stderr.txt"), "step 10/1000 (1.0 %), ETA 90 s\n").unwrap();
        assert!(matches!(
            case_state(&case, &scene_text(&busy, &quick)),
            CaseState::Failed(_)
        ));
        assert!(matches!(
            case_state_in(&out, &busy.name(), &scene_text(&busy, &quick)),
            CaseState::Running
        ));
        // This sweep runs the other five and does not call the running one failed.
        run(&fake, &quick, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(&log).len(), 5);
        let index = std::fs::read_to_string(out.join("index.md")).unwrap();
        assert!(!index.contains("Failed cases"), "{index}");
        // A merge of the folder says where it is running instead of taking a failed copy.
        let merged = dir.join("merged");
        let e = merge(&quick, &merged, std::slice::from_ref(&out))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("1 cases are not finished") && !e.contains("failed"),
            "{e}"
        );
        assert!(!merged.join("cases").join(busy.name()).exists());
        // Once that sweep is gone, the folder reads as the failed run it then is.
        drop(other);
        assert!(matches!(
            case_state_in(&out, &busy.name(), &scene_text(&busy, &quick)),
            CaseState::Failed(_)
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_sweep_waits_to_write_the_tables_while_another_writes_them() {
        let (dir, fake, log) = scratch_with_fake_floc("tables");
        let out = dir.join("sweep");
        let quick = Grid::preset("quick").unwrap();
        // Another sweep into the folder is writing its tables: this one runs its cases, then
        // waits for it before writing any.
        let other = lock_tables(&out).expect("file locks on the temp folder");
        let sweep = {
            let (fake, out, quick) = (fake.clone(), out.clone(), quick.clone());
            std::thread::spawn(move || run(&fake, &quick, &out, 2, (1, 1)))
        };
        while calls(&log).len() < 6 {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        std::thread::sleep(std::time::Duration::from_millis(300));
        assert!(
            !out.join("index.md").exists(),
            "tables written under another sweep's lock"
        );
        drop(other);
        sweep.join().unwrap().unwrap();
        assert!(std::fs::read_to_string(out.join("index.md"))
            .unwrap()
            .starts_with("# Sweep results"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_sweep_seeded_with_records_runs_none_of_them_and_draws_the_same_tables() {
        let (dir, fake, log) = scratch_with_fake_floc("records");
        let quick = Grid::preset("quick").unwrap();
        run(&fake, &quick, &dir.join("first"), 2, (1, 1)).unwrap();
        assert_eq!(calls(&log).len(), 6);
        let records = dir.join("records");
        assert_eq!(
            super::super::write_records(&dir.join("first"), &records).unwrap(),
            6
        );
        // A fresh folder holding only the records, as scripts/paper-maps.sh seeds it.
        let second = dir.join("second");
        copy_dir(&records, &second.join("cases")).unwrap();
        run(&fake, &quick, &second, 2, (1, 1)).unwrap();
        assert_eq!(calls(&log).len(), 6, "no case rerun: {:?}", calls(&log));
        for entry in std::fs::read_dir(dir.join("first/tables")).unwrap() {
            let file = entry.unwrap().file_name();
            if file.to_string_lossy().ends_with(".csv") {
                assert_eq!(
                    std::fs::read_to_string(dir.join("first/tables").join(&file)).unwrap(),
                    std::fs::read_to_string(second.join("tables").join(&file)).unwrap(),
                    "{file:?}"
                );
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_case_of_another_scene_is_rerun_from_scratch_and_never_resumed() {
        let (dir, fake, log) = scratch_with_fake_floc("stale");
        let out = dir.join("sweep");
        let quick = Grid::preset("quick").unwrap();
        run(&fake, &quick, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(&log).len(), 6);
        let case = out.join("cases").join(quick.cases()[0].name());
        // Leftovers of the first sweep: an old file, and a checkpoint in another case.
        std::fs::write(case.join("old-output.txt"), "from the 0.2 s sweep").unwrap();
        let other = out.join("cases").join(quick.cases()[1].name());
        std::fs::write(other.join("checkpoint.json"), "{}").unwrap();
        // The same grid again: nothing to do, and the checkpoint beside an ok summary is
        // not resumed.
        run(&fake, &quick, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(&log).len(), 6);
        // Another --time into the same folder: the case names are the same, the scenes not.
        let longer = Grid {
            time: 0.4,
            ..quick.clone()
        };
        let state = case_state(&case, &scene_text(&quick.cases()[0], &longer));
        let CaseState::Stale(why) = state else {
            panic!("not stale: {state:?}")
        };
        assert!(
            why.contains("Time(0.2)") && why.contains("Time(0.4)"),
            "the reason names the change: {why}"
        );
        run(&fake, &longer, &out, 2, (1, 1)).unwrap();
        let c = calls(&log);
        assert_eq!(c.len(), 12, "every case rerun: {c:?}");
        assert!(
            c[6..].iter().all(|l| l.starts_with("run ")),
            "none resumed: {c:?}"
        );
        assert!(!case.join("old-output.txt").exists(), "old outputs cleared");
        assert!(
            !other.join("checkpoint.json").exists(),
            "the old checkpoint cleared"
        );
        assert!(std::fs::read_to_string(case.join("scene-in.ron"))
            .unwrap()
            .contains("end: Time(0.4)"));
        // --preset paper's until-steady flag alone also makes another scene.
        let steady = Grid {
            until_steady: true,
            ..longer.clone()
        };
        assert!(matches!(
            case_state(&case, &scene_text(&steady.cases()[0], &steady)),
            CaseState::Stale(_)
        ));
        // A case interrupted with a checkpoint of its own scene continues from it.
        std::fs::remove_file(other.join("summary.json")).unwrap();
        std::fs::write(other.join("checkpoint.json"), "{}").unwrap();
        run(&fake, &longer, &out, 2, (1, 1)).unwrap();
        let c = calls(&log);
        assert_eq!(&c[12..], [format!("resume {}", quick.cases()[1].name())]);
        // A summary of another scene (its recorded hash) is stale too.
        let text = std::fs::read_to_string(case.join("summary.json"))
            .unwrap()
            .replace(
                "\"scene_file_fnv1a64\":null",
                "\"scene_file_fnv1a64\":\"0123456789abcdef\"",
            );
        std::fs::write(case.join("summary.json"), text).unwrap();
        assert!(matches!(
            case_state(&case, &scene_text(&longer.cases()[0], &longer)),
            CaseState::Stale(why) if why.contains("0123456789abcdef")
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn failed_cases_fail_the_sweep_are_listed_and_lose_to_an_ok_copy_in_a_merge() {
        let (dir, fake, _) = scratch_with_fake_floc("fail");
        let grid = Grid::preset("quick").unwrap();
        std::fs::write(dir.join("fail-6e-4"), "").unwrap();
        let bad = dir.join("bad");
        let e = run(&fake, &grid, &bad, 2, (1, 1)).unwrap_err().to_string();
        assert!(e.contains("2 cases failed"), "{e}");
        let index = std::fs::read_to_string(bad.join("index.md")).unwrap();
        assert!(index.contains("## Failed cases (2"), "{index}");
        for c in grid.cases().iter().filter(|c| c.ad == 6e-4) {
            assert!(
                index.contains(&format!(
                    "[{}](cases/{}/): step 12: Solid particle 3 left the channel",
                    c.name(),
                    c.name()
                )),
                "{index}"
            );
        }
        // The failed cases' n* (0.5) is not in the tables.
        let csv = std::fs::read_to_string(bad.join("tables/jkr-a4.2-n_star.csv")).unwrap();
        assert!(!csv.contains("5.00000e-1"), "{csv}");
        assert_eq!(csv.lines().nth(1).unwrap().split(',').nth(2), Some(""), "{csv}");
        // A case that ends without any summary (floc refused it, or crashed) fails too.
        let gone = bad.join("cases").join(grid.cases()[0].name());
        std::fs::remove_file(gone.join("summary.json")).unwrap();
        std::fs::write(
            gone.join("stderr.txt"),
            "error: bad input: solids.diameter = -1: must be > 0\n",
        )
        .unwrap();
        let e = report(&grid, &bad).unwrap();
        assert!(
            e.iter()
                .any(|(n, m)| *n == grid.cases()[0].name() && m.contains("solids.diameter = -1")),
            "{e:?}"
        );
        // Without the fault, the same cases succeed in another shard folder.
        std::fs::remove_file(dir.join("fail-6e-4")).unwrap();
        let good = dir.join("good");
        run(&fake, &grid, &good, 2, (1, 1)).unwrap();
        // The merge takes the ok copy even from a later folder, and succeeds.
        let merged = dir.join("merged");
        merge(&grid, &merged, &[bad.clone(), good.clone()]).unwrap();
        for c in grid.cases() {
            assert_eq!(
                summary_status(&merged.join("cases").join(c.name())),
                "ok",
                "{}",
                c.name()
            );
        }
        // Only failed copies: the merge fails and names them.
        let only_bad = dir.join("only-bad");
        std::fs::write(dir.join("fail-6e-4"), "").unwrap();
        let e = merge(&grid, &only_bad, std::slice::from_ref(&bad))
            .unwrap_err()
            .to_string();
        assert!(e.contains("3 cases failed"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_slurm_script_is_valid_bash_with_an_array_and_a_dependent_merge() {
        let dir = std::env::temp_dir().join(format!("floc-slurm-emit-{}", std::process::id()));
        let file = dir.join("sweep.sbatch");
        let grid = vec![
            "--preset".to_string(),
            "quick".into(),
            "--re".into(),
            "1.5,15".into(),
            "--model".into(),
            "it's".into(),
        ];
        let target = Path::new("/repo dir/target");
        emit_slurm(
            &file,
            Path::new("/repo dir"),
            target,
            &grid,
            Path::new("/out"),
            3,
            2,
        )
        .unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        let syntax = Command::new("bash").arg("-n").arg(&file).status().unwrap();
        assert!(syntax.success(), "bash -n rejects the script:\n{text}");
        for want in [
            "SHARDS=3",
            "CPUS=2",
            "REPO='/repo dir'",
            "TARGET='/repo dir/target'",
            "XTASK=\"$TARGET/release/xtask\"",
            "GRID=('--preset' 'quick' '--re' '1.5,15' '--model' 'it'\\''s')",
            "--array=\"1-$SHARDS\"",
            "--dependency=\"afterok:$array\"",
            "--shard \"$SLURM_ARRAY_TASK_ID/$SHARDS\"",
        ] {
            assert!(text.contains(want), "missing `{want}` in\n{text}");
        }
        // An unknown mode is refused.
        let st = Command::new("bash")
            .arg(&file)
            .arg("bogus")
            .stderr(std::process::Stdio::null())
            .status()
            .unwrap();
        assert_eq!(st.code(), Some(2));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn finished_cases_are_never_rerun_and_tables_are_written() {
        let (dir, fake, log) = scratch_with_fake_floc("test");
        let grid = Grid::preset("quick").unwrap();
        let out = dir.join("sweep");
        let calls = || calls(&log).len();
        run(&fake, &grid, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(), 6);
        // Interrupted and restarted: nothing finished is rerun.
        run(&fake, &grid, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(), 6);
        // A case without a good summary (killed mid-way) is rerun, alone.
        std::fs::remove_file(
            out.join("cases")
                .join(grid.cases()[0].name())
                .join("summary.json"),
        )
        .unwrap();
        run(&fake, &grid, &out, 2, (1, 1)).unwrap();
        assert_eq!(calls(), 7);
        let csv = std::fs::read_to_string(out.join("tables/jkr-a4.2-n_star.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows[0], "re,6e-5,6e-4,6e-3");
        assert!(
            rows[1].starts_with("15,") && rows[2].starts_with("1.5,"),
            "Re rows from high to low: {csv}"
        );
        // n* grows with Ad along each row (the stand-in's rule, read through the tables).
        for row in &rows[1..] {
            let v: Vec<f64> = row.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
            assert!(v.windows(2).all(|w| w[0] < w[1]), "{row}");
        }
        let png = std::fs::read(out.join("tables/jkr-a4.2-map.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        // An opaque white background, not a transparent one: the corners are white.
        let pix = resvg::tiny_skia::Pixmap::decode_png(&png).unwrap();
        for (x, y) in [(0, 0), (pix.width() - 1, pix.height() - 1)] {
            let p = pix.pixel(x, y).unwrap();
            assert_eq!(
                (p.red(), p.green(), p.blue(), p.alpha()),
                (255, 255, 255, 255),
                "pixel ({x}, {y})"
            );
        }
        // The title is drawn (in the shipped font, whatever the machine has installed): dark
        // ink in its band across the middle (y 10-28 of the SVG, at twice its size).
        let ink = (pix.width() / 4..3 * pix.width() / 4)
            .any(|x| (20..56).any(|y| pix.pixel(x, y).unwrap().red() < 100));
        assert!(ink, "the map's title has no ink: no text was drawn");
        assert!(std::fs::read_to_string(out.join("tables/jkr-a4.2-map.svg"))
            .unwrap()
            .contains("<svg"));
        assert!(out.join("index.md").exists());
        // Shards split the cases without overlap.
        let (a, b) = (dir.join("s1"), dir.join("s2"));
        run(&fake, &grid, &a, 1, (1, 2)).unwrap();
        run(&fake, &grid, &b, 1, (2, 2)).unwrap();
        let count = |d: &Path| std::fs::read_dir(d.join("cases")).unwrap().count();
        assert_eq!(count(&a) + count(&b), 6);
        // Their merge gives the unsharded sweep's tables.
        let merged = dir.join("merged");
        merge(&grid, &merged, &[a.clone(), b.clone()]).unwrap();
        for file in [
            "jkr-a4.2-n_star.csv",
            "jkr-a4.2-rg_star.csv",
            "jkr-a4.2-regime.csv",
            "jkr-a4.2.md",
        ] {
            let read = |d: &Path| std::fs::read_to_string(d.join("tables").join(file)).unwrap();
            assert_eq!(read(&merged), read(&out), "{file}");
        }
        // One shard alone: the tables of its cases are written, and the merge fails naming the
        // others as not run, not as failed.
        let half = dir.join("half");
        let e = merge(&grid, &half, std::slice::from_ref(&a))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("{} cases are not finished", count(&b))) && !e.contains("failed"),
            "{e}"
        );
        assert!(half.join("tables/jkr-a4.2-n_star.csv").exists());
        // A case stopped with its checkpoint (no summary yet) is not taken, and is not finished.
        let stopped = std::fs::read_dir(b.join("cases"))
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        std::fs::remove_file(stopped.join("summary.json")).unwrap();
        std::fs::write(stopped.join("checkpoint.json"), "{}").unwrap();
        let e = merge(&grid, &dir.join("stopped"), &[a.clone(), b.clone()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("1 cases are not finished") && !e.contains("failed"),
            "{e}"
        );
        assert!(!dir
            .join("stopped/cases")
            .join(stopped.file_name().unwrap())
            .exists());
    }
}
