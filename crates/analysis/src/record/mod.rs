//! The run record: the files `floc run` writes into its folder that every study reads back,
//! one type each: summary.json as a [`RunSummary`].

mod summary;

pub use summary::{
    DemPerEvaluation, FluidPeaks, Particles, RunSummary, SummaryError, Window, SCHEMA_VERSION, SUMMARY_FILE,
};
