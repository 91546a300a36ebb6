//! # floc-dem-contact
//!
//! DEM contact mechanics between solid spheres (spec physics.md §4): Hertz, DMT and JKR normal
//! laws (one file each), viscoelastic damping, Mindlin tangential friction with history, the
//! contact history owned per pair, and solid–wall contact against the wall planes.
//!
//! It owns contact laws and contact history. It must not integrate in time, own particle
//! storage, or know about SPH: a researcher may depend on this crate alone.
//!
//! Status: empty until the DEM issue fills it.
