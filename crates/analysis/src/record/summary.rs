//! summary.json: a run's outcome, cost and provenance ([`RunSummary`]).

use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::Regime;

/// Version of summary.json's layout: raised when a field is renamed or changes meaning.
pub const SCHEMA_VERSION: u32 = 1;

/// The summary's file name in a run folder.
pub const SUMMARY_FILE: &str = "summary.json";

/// The fields of the summary of a run that never started (its scene or first files could
/// not be written): who ran what, and the error.
const NOT_STARTED_FIELDS: [&str; 12] = [
    "command_line",
    "error",
    "floc_commit",
    "floc_version",
    "scene",
    "scene_file",
    "scene_file_fnv1a64",
    "schema_version",
    "seed",
    "settings",
    "status",
    "steps",
];

/// A run's summary.json, its fields in the file's (alphabetical) order.
///
/// `status`, `error`, `n_star`, `rg_star` and `shape` must be present (null where floc writes
/// null): a renamed data field makes the summary unreadable, naming it. Every other field may
/// be absent, as in the summaries of older flocs: `schema_version` then reads 0 (the layout
/// before versions, whose data fields are those of 1), the rest `None` (or empty).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Adhesion number Ad (none without primaries).
    #[serde(default)]
    pub ad: Option<f64>,
    /// Aggregates at the last sample.
    #[serde(default)]
    pub aggregates: Option<usize>,
    /// The last quarter's window of ⟨n⟩, of a run that ended before its steady state.
    #[serde(default)]
    pub average_window: Option<Window>,
    /// The `floc run` command line.
    #[serde(default)]
    pub command_line: Option<String>,
    /// Share of primary-steps that coasted since the run began.
    #[serde(default)]
    pub dem_coasted_fraction: Option<f64>,
    /// What the DEM's contact loop did per force evaluation since the run began.
    #[serde(default)]
    pub dem_per_evaluation: Option<DemPerEvaluation>,
    /// DEM sub-steps per outer step.
    #[serde(default)]
    pub dem_substeps: Option<u32>,
    /// What bounds the outer step (`viscous`, `acoustic`, ...).
    #[serde(default)]
    pub dt_binding: Option<String>,
    /// The outer step, s.
    #[serde(default)]
    pub dt_s: Option<f64>,
    /// Why the run failed (none when it did not).
    #[serde(deserialize_with = "Option::deserialize")]
    pub error: Option<String>,
    /// The git commit of the floc that ran it (`-dirty` with uncommitted changes).
    #[serde(default)]
    pub floc_commit: Option<String>,
    /// floc's version.
    #[serde(default)]
    pub floc_version: Option<String>,
    /// The fluid's extremes over the samples (none without a fluid).
    #[serde(default)]
    pub fluid_peaks: Option<FluidPeaks>,
    /// Size of the largest aggregate at the last sample.
    #[serde(default)]
    pub largest: Option<usize>,
    /// Mach number of the top wall's speed (none without a fluid).
    #[serde(default)]
    pub mach: Option<f64>,
    /// ⟨n⟩: of the steady window, else of the last quarter, else of the last sample.
    #[serde(default)]
    pub n_mean: Option<f64>,
    /// n* = ⟨n⟩/N.
    #[serde(deserialize_with = "Option::deserialize")]
    pub n_star: Option<f64>,
    /// Particle-steps per second of wall time (every particle, walls included).
    #[serde(default)]
    pub particle_steps_per_s: Option<f64>,
    /// Particle counts.
    #[serde(default)]
    pub particles: Option<Particles>,
    /// Reynolds number Re (none without a moving wall and a fluid).
    #[serde(default)]
    pub re: Option<f64>,
    /// Regime of n* (none with fewer than two primaries).
    #[serde(default)]
    pub regime: Option<Regime>,
    /// The command line of the `floc resume` that continued the run.
    #[serde(default)]
    pub resume_command_line: Option<String>,
    /// R_g* = 2⟨R_g⟩/d at the last sample.
    #[serde(deserialize_with = "Option::deserialize")]
    pub rg_star: Option<f64>,
    /// The scene's name.
    #[serde(default)]
    pub scene: Option<String>,
    /// The scene file, as given (none: the embedded reference cell).
    #[serde(default)]
    pub scene_file: Option<String>,
    /// FNV-1a 64 of the scene file's text, 16 hex digits.
    #[serde(default)]
    pub scene_file_fnv1a64: Option<String>,
    /// The layout's version ([`SCHEMA_VERSION`]; 0 before versions).
    #[serde(default)]
    pub schema_version: u32,
    /// The scene's seed.
    #[serde(default)]
    pub seed: Option<u64>,
    /// The named settings (`floc`, `reference`).
    #[serde(default)]
    pub settings: Option<String>,
    /// Shape class of the largest aggregate at the last sample.
    #[serde(deserialize_with = "Option::deserialize")]
    pub shape: Option<String>,
    /// Simulated time, s.
    #[serde(default)]
    pub sim_time_s: Option<f64>,
    /// Solid volume fraction α.
    #[serde(default)]
    pub solid_volume_fraction: Option<f64>,
    /// Builds of the SPH pair list (this run or its last resumed part).
    #[serde(default)]
    pub sph_pair_list_builds: Option<u64>,
    /// `ok`, `failed` or `interrupted`.
    pub status: String,
    /// Whether the run reached its steady state.
    #[serde(default)]
    pub steady: Option<bool>,
    /// The steady window of ⟨n⟩.
    #[serde(default)]
    pub steady_window: Option<Window>,
    /// Outer steps run.
    #[serde(default)]
    pub steps: Option<u64>,
    /// The thread pool's size (this run or its last resumed part).
    #[serde(default)]
    pub threads: Option<usize>,
    /// The vector unit of the pair loops (`avx512`, `avx2`, `scalar`).
    #[serde(default)]
    pub vector_unit: Option<String>,
    /// The primaries' RMS distance from the mid-plane over H at the end (none without walls).
    #[serde(default)]
    pub wall_normal_spread: Option<f64>,
    /// Wall time of the run, all its parts, s.
    #[serde(default)]
    pub wall_time_s: Option<f64>,
    /// The scene's warnings.
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// A window of samples of ⟨n⟩: the steady window, or the last quarter of a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Time of its last sample, s.
    pub end_time_s: f64,
    /// Mean of ⟨n⟩ over it.
    pub mean: f64,
    /// Samples in it.
    pub samples: usize,
    /// Time of its first sample, s.
    pub start_time_s: f64,
    /// Standard deviation of ⟨n⟩ over it.
    pub std: f64,
}

impl Window {
    /// Whether sample time `t` (s) is in the window, its ends included (to round-off).
    pub fn contains(&self, t: f64) -> bool {
        t >= self.start_time_s - 1e-12 && t <= self.end_time_s + 1e-12
    }
}

impl From<crate::Steady> for Window {
    fn from(s: crate::Steady) -> Self {
        Self {
            end_time_s: s.end_time,
            mean: s.mean,
            samples: s.samples,
            start_time_s: s.start_time,
            std: s.std,
        }
    }
}

impl From<crate::Average> for Window {
    fn from(a: crate::Average) -> Self {
        Self {
            end_time_s: a.end_time,
            mean: a.mean,
            samples: a.samples,
            start_time_s: a.start_time,
            std: a.std,
        }
    }
}

/// The fluid's extremes over a run's samples.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FluidPeaks {
    /// Largest |ρ/ρ0 − 1| of a fluid particle.
    pub max_density_deviation: f64,
    /// Largest Mach number of a fluid particle.
    pub max_mach: f64,
    /// Largest |mean ρ/ρ0 − 1|.
    pub max_mean_density_drift: f64,
    /// How far the mean density may sit from ρ0 without a drift of the liquid's mass (the
    /// sheared lattice's offset, twice, plus Ma²); none without a moving wall.
    #[serde(default)]
    pub mean_density_bound: Option<f64>,
}

/// Particle counts of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Particles {
    /// Fluid particles.
    pub fluid: usize,
    /// Primaries.
    pub solid: usize,
    /// All particles.
    pub total: usize,
    /// Wall particles.
    pub wall: usize,
}

/// What the DEM's contact loop did per force evaluation (one a sub-step) since a run began.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemPerEvaluation {
    /// Force evaluations.
    pub evaluations: u64,
    /// JKR Newton steps per evaluation.
    pub jkr_newton_steps: f64,
    /// Listed pairs per evaluation.
    pub listed_pairs: f64,
    /// Touching pairs per evaluation.
    pub touching_pairs: f64,
    /// Wall contacts per evaluation.
    pub wall_contacts: f64,
}

/// Why a summary.json could not be read.
#[derive(Debug)]
pub enum SummaryError {
    /// Not JSON, or a field missing or of the wrong type (the error names it).
    Unreadable(serde_json::Error),
    /// Of a newer layout than [`SCHEMA_VERSION`].
    NewerSchema(u32),
}

impl fmt::Display for SummaryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SummaryError::Unreadable(e) => write!(f, "summary.json unreadable: {e}"),
            SummaryError::NewerSchema(v) => write!(
                f,
                "summary.json has schema_version {v} (this reader reads {SCHEMA_VERSION})"
            ),
        }
    }
}

impl std::error::Error for SummaryError {}

impl RunSummary {
    /// Reads a summary.json's text, refusing a newer layout.
    pub fn parse(text: &str) -> Result<Self, SummaryError> {
        let s: Self = serde_json::from_str(text).map_err(SummaryError::Unreadable)?;
        if s.schema_version > SCHEMA_VERSION {
            return Err(SummaryError::NewerSchema(s.schema_version));
        }
        Ok(s)
    }

    /// Reads `dir/summary.json`: none if the folder has none (or it cannot be read).
    pub fn read(dir: &Path) -> Option<Result<Self, SummaryError>> {
        let text = std::fs::read_to_string(dir.join(SUMMARY_FILE)).ok()?;
        Some(Self::parse(&text))
    }

    /// Whether the run finished (`"status": "ok"`).
    pub fn is_ok(&self) -> bool {
        self.status == "ok"
    }

    /// The window n* is averaged over: the steady window, or the last quarter of the run.
    pub fn window(&self) -> Option<Window> {
        self.steady_window.or(self.average_window)
    }

    /// The file's text as floc writes it: pretty JSON, keys in order, a final newline.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.to_value()).expect("a summary is JSON") + "\n"
    }

    /// The file's text of a run that never started: one line of its identity and error. It has
    /// no data fields, so [`RunSummary::parse`] refuses it (naming `n_star`), and a sweep counts
    /// the case as failed.
    pub fn not_started_json(&self) -> String {
        let mut v = self.to_value();
        if let serde_json::Value::Object(map) = &mut v {
            map.retain(|k, _| NOT_STARTED_FIELDS.contains(&k.as_str()));
        }
        v.to_string() + "\n"
    }

    /// The summary as a JSON object, its keys sorted (as the file has always had them).
    fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a summary is JSON")
    }
}
