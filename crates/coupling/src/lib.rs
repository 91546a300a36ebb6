//! # floc-coupling
//!
//! The stepper: builds only the modules a scene needs, couples SPH and DEM (solids as moving
//! boundary particles of the liquid, spec physics.md §5), integrates in time with DEM
//! sub-cycling (§6) and guards stability.
//!
//! It owns the time loop and the composition of modules. It must not implement pair physics
//! (that is `floc-sph` and `floc-dem-contact`), nor write files or talk to a terminal (the
//! `floc` application does, through observers).
//!
//! Status: empty until the DEM, SPH and coupled issues fill it.
