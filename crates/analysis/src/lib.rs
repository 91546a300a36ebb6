//! # floc-analysis
//!
//! Aggregate analysis as pure functions over positions, radii, masses and the contact graph
//! (spec physics.md §7): clusters, radius of gyration, gyration-tensor shape, steady state,
//! regimes and agglomeration maps.
//!
//! It depends on `floc-core` alone and must not know how the particles were simulated.
//!
//! Status: empty until the analysis issue fills it.
