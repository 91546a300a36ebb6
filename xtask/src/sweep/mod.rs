//! `cargo xtask sweep`: Re × Ad × α × adhesion-model grids of shear-cell runs, resumable, in
//! parallel, with the tables and regime maps of each α and model.
//!
//! Every case is a plain scene file `cases/<name>/scene-in.ron` run by `floc run`; a case whose
//! `summary.json` says `"status": "ok"` is never rerun, and an interrupted one continues from
//! its checkpoint (`floc resume`, every tenth of the case's time). A case runs only under an OS
//! lock on `.locks/<name>.lock`, so two sweeps into one folder share its cases. α is given in the reference study's
//! per cent (its 4.2 % holds 157 primaries in the reference cell, so N = round(157 α / 4.2)).
//!
//! The module's files: `grid` (the cases and their scene text), `state` (a case folder's
//! summary and state), `lock` (the OS locks two sweeps into one folder share it by), `run`
//! (running, SLURM, merge), `report` (the tables), `map` (the regime maps); what a published
//! map keeps of each case is `floc_analysis::record::write_records`.

mod grid;
mod lock;
mod map;
mod report;
mod run;
mod state;

// scene_hash: for bench_strains' tests.
pub use floc_analysis::record::{record_costs, write_records, RecordCost};
#[cfg(test)]
pub(crate) use grid::scene_hash;
pub(crate) use grid::scene_text;
pub use grid::{shear_rate, Case, Grid};
pub(crate) use run::copy_dir;
pub use run::{default_out, dry_run, emit_slurm, merge, run};
pub(crate) use state::{batch_means_se, case_state, CaseState};
