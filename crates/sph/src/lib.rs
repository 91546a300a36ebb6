//! # floc-sph
//!
//! Weakly compressible SPH for the liquid (spec physics.md §3): kernels behind a small trait
//! (Lucy, Wendland C2), the Tait equation of state, the continuity density rate, pressure
//! forces with Monaghan artificial viscosity, Morris laminar viscosity, and frozen-particle walls.
//!
//! It owns SPH pair physics only. It must not integrate in time, own particle storage, do
//! neighbour search or know about DEM contacts: it reads `floc-core` particle data and a
//! `floc-neighbour` pair list and writes rates and forces.
//!
//! Status: empty until the SPH issue fills it.
