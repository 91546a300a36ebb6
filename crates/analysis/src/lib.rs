//! # floc-analysis
//!
//! Aggregate analysis as pure functions over positions, radii, masses and the contact graph
//! (docs/model.md), so that the stepper, the sweep and users with a dump file can all call it:
//! - [`find_aggregates`]: connected components of the contact graph (union–find), with periodic
//!   images unwrapped; [`contacts_by_distance`] builds the graph when no contact state is known;
//! - per aggregate: size, mass, centre of mass, radius of gyration, gyration-tensor eigenvalues,
//!   asphericity, acylindricity, relative shape anisotropy and a [`Shape`] class;
//! - [`summarize`]: ⟨n⟩, n* = ⟨n⟩/N, R_g* = 2⟨R_g⟩/d, count, largest, [`Regime`], fractal dimension;
//! - [`detect_steady`]: steady state of the ⟨n⟩ time series (MSER truncation plus a drift test);
//!   [`detect_steady_watching`] also holds other series (the wall-normal spread) to the drift test;
//!   the policy around it ([`MIN_STEADY_STRAINS`], [`MIN_STEADY_WINDOW_STRAINS`], [`last_quarter`]);
//! - [`wall_normal_spread`]: how the primaries spread across a channel;
//! - [`stats`]: means, spreads and medians, summed in order;
//! - [`record`]: the run record, a run folder's summary.json and timeseries.csv, which `floc
//!   run` writes and every study reads.
//!
//! It depends on `floc-core` alone (for the box) and must not know how the particles were
//! simulated; only [`record`] reads files.
//!
//! ```
//! use floc_analysis::{find_aggregates, summarize};
//! use floc_core::{DVec3, SimBox};
//! let b = SimBox::new(DVec3::ZERO, DVec3::splat(1e-4), [true; 3]);
//! let d = 6e-6;
//! // A dimer across the periodic x face and a lone primary.
//! let x = [DVec3::new(1e-4 - 1e-6, 5e-5, 5e-5), DVec3::new(d - 1e-6, 5e-5, 5e-5), DVec3::splat(2e-5)];
//! let aggs = find_aggregates(&b, &x, &[d / 2.0; 3], &[1.0; 3], &[(0, 1)]);
//! let s = summarize(&aggs, d);
//! assert_eq!(s.aggregates, 2);
//! assert_eq!(s.largest, 2);
//! assert!((s.n_mean - 1.5).abs() < 1e-12);
//! assert!((s.rg_star - 0.5).abs() < 1e-9); // (1 + 0) / 2: a dimer has R_g* = 1, a lone primary 0
//! ```

mod clusters;
pub mod record;
mod shape;
mod spread;
pub mod stats;
mod steady;
mod summary;

pub use clusters::{contacts_by_distance, find_aggregates, Aggregate, DEFAULT_CONTACT_TOLERANCE};
pub use shape::{classify, fractal_dimension, gyration_invariants, Shape, ShapeInvariants};
pub use spread::wall_normal_spread;
pub use steady::{
    detect_steady, detect_steady_watching, last_quarter, Average, Steady, SteadyOptions,
    LAST_QUARTER_MIN_SAMPLES, MIN_STEADY_STRAINS, MIN_STEADY_WINDOW_STRAINS,
};
pub use summary::{regime, regime_of, summarize, Regime, Summary, REGIME_HIGH_ABOVE, REGIME_LOW_BELOW};
