//! # floc-neighbour
//!
//! Neighbour search for particle methods, and nothing else:
//! - [`CellList`]: particles binned into cells of at least a given size by a counting sort into
//!   contiguous arrays (`cell_start`, `sorted`), on a [`SimBox`] periodic along any subset of axes;
//! - [`PairList`]: a half Verlet list (each pair once, in the row of the particle whose cell comes first) with a skin, where the cutoff may
//!   differ per pair (SPH support, or a contact range that extends past touching for JKR),
//!   rebuilt only when some particle has moved more than half the skin since the last build,
//!   or, for particles carried by a plane shear flow ([`PlaneShear`]), only when their
//!   departures from the flow and the flow's own stretch of the reach can have used the skin.
//!
//! Pair vectors are minimum images ([`SimBox::separation`]); that is exact while every cutoff
//! plus the skin stays at most half of each periodic length, which [`PairList::build`] checks.
//! Boxes only one or two cells wide are handled (no cell is visited twice). On CPUs with
//! AVX-512F (found at run time) a build tests its candidates eight at a time; the list is the
//! same, pair for pair and in order.
//!
//! It owns no physics and must not touch particle data other than positions. It also holds
//! [`parallel`], which every crate above uses: the size thresholds of floc's parallel loops
//! and the worker kept awake for the small cells' two-way splits.
//!
//! ```
//! use floc_core::{DVec3, SimBox};
//! use floc_neighbour::PairList;
//! let b = SimBox::new(DVec3::ZERO, DVec3::splat(1.0), [true; 3]);
//! let x = vec![DVec3::new(0.05, 0.5, 0.5), DVec3::new(0.95, 0.5, 0.5), DVec3::new(0.5, 0.5, 0.5)];
//! let mut list = PairList::new(0.02);
//! list.build(&b, &x, 0.2, |_, _| 0.2).unwrap();
//! let pairs: Vec<_> = list.pairs().collect();
//! assert_eq!(pairs, vec![(0, 1)]); // across the periodic face, 0.1 apart
//! ```

mod cell_list;
mod pair_list;
pub mod parallel;

pub use cell_list::CellList;
pub use pair_list::{Departures, NeighbourError, PairCutoff, PairList, PlaneShear};
pub use parallel::{
    join_as_caller, join_if_awake, pool_awake, with_pool_awake, DEM_PARALLEL_MIN, PARALLEL_MIN, SPLIT_MIN,
};

pub use floc_core::SimBox;
