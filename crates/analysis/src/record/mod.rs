//! The run record: the files `floc run` writes into its folder that every study reads back,
//! one type each: summary.json as a [`RunSummary`], timeseries.csv as [`SeriesRow`]s written
//! and a [`TimeSeries`] read; and a case's record, what a published map keeps of a run
//! ([`write_records`]).

mod case;
mod series;
mod summary;

pub use case::{record_costs, record_series, write_records, RecordCost, CASE_SCENE_FILE, KEPT_COLUMNS};
pub use series::{DemColumns, SeriesRow, TimeSeries, TIMESERIES_FILE, TIMESERIES_HEADER};

pub use summary::{
    DemPerEvaluation, FluidPeaks, Particles, RunSummary, SummaryError, Window, SCHEMA_VERSION, SUMMARY_FILE,
};
