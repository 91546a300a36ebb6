//! The run record: the files `floc run` writes into its folder that every study reads back,
//! one type each: summary.json as a [`RunSummary`], timeseries.csv as [`SeriesRow`]s written
//! and a [`TimeSeries`] read.

mod series;
mod summary;

pub use series::{DemColumns, SeriesRow, TimeSeries, TIMESERIES_FILE, TIMESERIES_HEADER};

pub use summary::{
    DemPerEvaluation, FluidPeaks, Particles, RunSummary, SummaryError, Window, SCHEMA_VERSION, SUMMARY_FILE,
};
