//! Half Verlet pair list with skin.

use floc_core::simd::Unit;
use floc_core::{DVec3, SimBox};
use thiserror::Error;

use crate::cell_list::CellList;
use crate::parallel::{PARALLEL_MIN, SPLIT_MIN};

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
#[cfg(target_arch = "x86_64")]
use avx512::SortedLanes;
/// The sorted positions in lanes (none on other architectures).
#[cfg(not(target_arch = "x86_64"))]
type SortedLanes = ();

/// Why a pair list cannot be built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum NeighbourError {
    /// A cutoff plus the skin reaches half a periodic length: the minimum image is no longer unique.
    #[error(
        "cutoff {cutoff:e} m + skin {skin:e} m exceeds half the periodic length along {axis} ({half:e} m)"
    )]
    CutoffTooLarge {
        /// Axis name.
        axis: char,
        /// Largest cutoff, m.
        cutoff: f64,
        /// Skin, m.
        skin: f64,
        /// Half the periodic length, m.
        half: f64,
    },
    /// A position is NaN or infinite.
    #[error("particle {index} has a non-finite position {position:?}")]
    NonFinite {
        /// Particle index.
        index: usize,
        /// Its position.
        position: DVec3,
    },
    /// A cutoff or the skin is negative or not finite.
    #[error("cutoff {cutoff:e} m or skin {skin:e} m is negative or not finite")]
    BadCutoff {
        /// Largest cutoff, m.
        cutoff: f64,
        /// Skin, m.
        skin: f64,
    },
}

/// Cells of the full reach and a 3 × 3 × 3 stencil. (Half-reach cells with a 5 × 5 × 5
/// stencil scan less space, but in more and emptier cells: slower at SPH densities.)
const STENCIL: usize = 1;

/// Most pieces of a parallel build (each a run of x-rows of cells).
const PIECES: usize = 64;

/// Rows of one slab of cells: their particles, the end of each row in `neighbours`.
struct Slab {
    row_particle: Vec<u32>,
    row_end: Vec<u32>,
    neighbours: Vec<u32>,
}

/// What a scan reads: the cells, the sorted positions (also in lanes), the box and the reach.
/// The cutoff of each pair of a [`PairList`] build (m): any `Fn(i, j) -> f64`, or a type that
/// also says which particles have the largest cutoff with every neighbour, whose candidates
/// within the reach the vector scans then keep without testing each pair's own cutoff (the
/// same list: the lanes test the reach in the scalar test's operations).
pub trait PairCutoff: Sync {
    /// The cutoff of the pair (i, j), m; at most the build's `max_cutoff`.
    fn cutoff(&self, i: usize, j: usize) -> f64;

    /// Whether every pair of particle `i` has the cutoff `max_cutoff` of the build (false
    /// unless known).
    #[inline]
    fn whole_row(&self, i: usize) -> bool {
        let _ = i;
        false
    }
}

impl<F: Fn(usize, usize) -> f64 + Sync> PairCutoff for F {
    #[inline]
    fn cutoff(&self, i: usize, j: usize) -> f64 {
        self(i, j)
    }
}

struct ScanInput<'a, C> {
    cells: &'a CellList,
    sorted_positions: &'a [DVec3],
    lanes: &'a SortedLanes,
    sim_box: &'a SimBox,
    narrow: bool,
    skin: f64,
    reach: f64,
    cutoff: &'a C,
}

/// [`scan_slab`] with its candidate test in AVX-512 lanes.
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn scan_slab_avx512<C: PairCutoff>(input: &ScanInput<C>, rows: std::ops::Range<usize>) -> Slab {
    scan_slab::<C, { Unit::Avx512 as u8 }>(input, rows)
}

/// [`scan_slab`] with its candidate test in AVX2 lanes.
///
/// # Safety
/// The CPU must have AVX2 and POPCNT.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
unsafe fn scan_slab_avx2<C: PairCutoff>(input: &ScanInput<C>, rows: std::ops::Range<usize>) -> Slab {
    scan_slab::<C, { Unit::Avx2 as u8 }>(input, rows)
}

/// Scans the x-rows of cells `rows` (x-row `cy + dims[1] cz` holds the cells with those y
/// and z indices; see [`PairList::build`]); in a vector unit `UNIT` (set only by
/// [`scan_slab_avx512`] and [`scan_slab_avx2`]) the candidates are first tested against the
/// reach in its lanes.
#[inline(always)]
fn scan_slab<C: PairCutoff, const UNIT: u8>(input: &ScanInput<C>, rows: std::ops::Range<usize>) -> Slab {
    let &ScanInput {
        cells,
        sorted_positions,
        lanes,
        sim_box,
        narrow,
        skin,
        reach,
        cutoff,
    } = input;
    let _ = (lanes, reach);
    #[cfg(target_arch = "x86_64")]
    let mut within = Vec::new();
    let dims = cells.dims;
    let mut out = Slab {
        row_particle: Vec::new(),
        row_end: Vec::new(),
        neighbours: Vec::new(),
    };
    let mut around = Vec::new();
    let mut len = 0;
    let fold = sim_box.wrapped_fold();
    for yz in rows {
        let (cy, cz) = (yz % dims[1], yz / dims[1]);
        for cx in 0..dims[0] {
            let c = cx + dims[0] * (cy + dims[1] * cz);
            let (start, end) = (cells.cell_start[c] as usize, cells.cell_start[c + 1] as usize);
            if start == end {
                // Sparse systems (DEM primaries) leave most cells empty.
                continue;
            }
            cells.stencil_with_shifts([cx, cy, cz], sim_box, STENCIL, &mut around);
            // Each pair once: a pair of distinct cells is scanned from the lower one (the
            // stencil is symmetric), a cell with itself from the particle sorted first.
            let candidates: usize = around
                .iter()
                .filter(|&&(c2, _)| c2 >= c)
                .map(|&(c2, _)| (cells.cell_start[c2 + 1] - cells.cell_start[c2]) as usize)
                .sum();
            for k in start..end {
                let i = cells.sorted[k] as usize;
                let xi = sorted_positions[k];
                // The lanes test against the reach exactly as `accept` against cutoff + skin.
                #[cfg(target_arch = "x86_64")]
                let whole_row = UNIT != Unit::Scalar as u8 && cutoff.whole_row(i);
                // Lists the candidate in sorted slot k2 (its cell's image at `shift`) and
                // keeps it when within its pair's cutoff plus the skin, without a branch.
                let accept = |neighbours: &mut Vec<u32>, len: &mut usize, k2: usize, shift: DVec3| {
                    let j = cells.sorted[k2] as usize;
                    let mut d = sorted_positions[k2] + shift - xi;
                    if narrow {
                        d = fold.apply(d);
                    }
                    let rc = cutoff.cutoff(i, j) + skin;
                    neighbours[*len] = j as u32;
                    *len += (d.length_squared() < rc * rc) as usize;
                };
                // Every candidate is written and the end advances only for accepted ones:
                // about one candidate in five is kept, at random, and a mispredicted
                // branch per candidate would cost more than the write.
                // `out.neighbours` only grows (no zero-fill per row); cut at the end.
                if out.neighbours.len() < len + candidates {
                    out.neighbours.resize(len + candidates, 0);
                }
                for &(c2, shift) in &around {
                    if c2 < c {
                        continue;
                    }
                    let s2 = if c2 == c {
                        k + 1
                    } else {
                        cells.cell_start[c2] as usize
                    };
                    let e2 = cells.cell_start[c2 + 1] as usize;
                    #[cfg(target_arch = "x86_64")]
                    if UNIT != Unit::Scalar as u8 {
                        if within.len() < e2 - s2 + 16 {
                            within.resize(e2 - s2 + 16, 0);
                        }
                        let within_reach = if UNIT == Unit::Avx512 as u8 {
                            avx512::within_reach
                        } else {
                            avx2::within_reach
                        };
                        // SAFETY: the vector units are only set by `scan_slab_avx512` and
                        // `scan_slab_avx2`, whose callers found the CPU able.
                        let found = unsafe {
                            within_reach(
                                lanes,
                                s2..e2,
                                shift,
                                xi,
                                sim_box,
                                narrow,
                                reach * reach,
                                &mut within,
                                0,
                            )
                        };
                        if whole_row {
                            // Every pair of i has the reach: all of them are in.
                            for (slot, &k2) in
                                out.neighbours[len..len + found].iter_mut().zip(&within[..found])
                            {
                                *slot = cells.sorted[k2 as usize];
                            }
                            len += found;
                        } else {
                            // Each pair's own cutoff, on the candidates within the reach only.
                            for &k2 in &within[..found] {
                                accept(&mut out.neighbours, &mut len, k2 as usize, shift);
                            }
                        }
                        continue;
                    }
                    for k2 in s2..e2 {
                        accept(&mut out.neighbours, &mut len, k2, shift);
                    }
                }
                out.row_particle.push(i as u32);
                out.row_end.push(len as u32);
            }
        }
    }
    out.neighbours.truncate(len);
    out
}

/// The displacement of the flow `shear` over `elapsed` seconds at y, u(y) t (m), as
/// [`PlaneShear::velocity_at`] with the division by the gap taken once.
fn drift_of(shear: &PlaneShear, elapsed: f64) -> impl Fn(f64) -> DVec3 + Sync {
    let (u, y0, inv_gap) = (shear.velocity * elapsed, shear.y0, 1.0 / (shear.y1 - shear.y0));
    move |y| u * ((y - y0) * inv_gap).clamp(0.0, 1.0)
}

/// How far a set of particles has moved from a reference motion since a pair list was built
/// (their departures e, m): what the rebuild tests measure, joined over sets by
/// [`merge`](Self::merge) exactly as if measured at once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Departures {
    /// The largest |e|², m².
    longest_squared: f64,
    /// The least and the greatest e along each axis, m.
    lo: DVec3,
    hi: DVec3,
    /// Some e was NaN, or the departures are unknown.
    nan: bool,
}

impl Departures {
    /// Of no particle.
    pub const NONE: Self = Self {
        longest_squared: 0.0,
        lo: DVec3::INFINITY,
        hi: DVec3::NEG_INFINITY,
        nan: false,
    };

    /// Unknown: fails every test.
    pub const UNKNOWN: Self = Self {
        nan: true,
        ..Self::NONE
    };

    /// These and the departure `e`.
    #[inline(always)]
    pub fn with(self, e: DVec3) -> Self {
        Self {
            longest_squared: self.longest_squared.max(e.length_squared()),
            lo: self.lo.min(e),
            hi: self.hi.max(e),
            nan: self.nan || e.is_nan(),
        }
    }

    /// The departures of both sets.
    pub fn merge(self, other: Self) -> Self {
        Self {
            longest_squared: self.longest_squared.max(other.longest_squared),
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
            nan: self.nan || other.nan,
        }
    }

    /// A bound on |e_i − e_j| over every two particles of the set, m: the smaller of
    /// 2 max |e| and the diagonal of the box that holds every e. The box is the tighter when
    /// the set departed to one side (a start-up profile lagging the flow, or a whole wall
    /// moving), the sphere when it departed evenly. NaN when some e was NaN or they are
    /// unknown; 0 for no particle.
    pub fn spread(&self) -> f64 {
        if self.nan {
            return f64::NAN;
        }
        if self.lo.x > self.hi.x {
            return 0.0;
        }
        (2.0 * self.longest_squared.sqrt()).min((self.hi - self.lo).length())
    }
}

/// A plane shear flow that particles follow on average (plane Couette flow between a wall at
/// rest at y = `y0` and one moving at `velocity` at y = `y1`): u(y) = U s(y) with s(y) =
/// clamp((y − y0)/(y1 − y0), 0, 1), constant beyond the walls, so that wall particles
/// translating with their wall follow it exactly. See [`PairList::needs_rebuild_in_shear`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneShear {
    /// Velocity of the moving wall, m/s (in the x–z plane).
    pub velocity: DVec3,
    /// y of the wall at rest, m.
    pub y0: f64,
    /// y of the moving wall, m (> `y0`).
    pub y1: f64,
}

impl PlaneShear {
    /// The plane Couette flow of a channel `height` m high (y1 − y0, from the wall at rest at
    /// y = 0) whose top wall moves at `top_velocity` m/s along x: u(y) = U y/H. `None` with
    /// the top wall at rest (no flow to allow for) or across a periodic y (`periodic_y`),
    /// where u(y) jumps from U back to 0 and is not Lipschitz.
    pub fn channel(top_velocity: f64, height: f64, periodic_y: bool) -> Option<Self> {
        (top_velocity != 0.0 && !periodic_y).then(|| PlaneShear {
            velocity: DVec3::new(top_velocity, 0.0, 0.0),
            y0: 0.0,
            y1: height,
        })
    }

    /// The shear rate |U|/(y1 − y0), 1/s: the Lipschitz constant of u(y).
    pub fn rate(&self) -> f64 {
        self.velocity.length() / (self.y1 - self.y0)
    }

    /// The smallest factor by which the flow's displacement over `elapsed` = t seconds,
    /// x ↦ x + u(y) t, shortens the separation of two particles: the least singular value
    /// σ(γ̇ t) = √(1 + (γ̇t)²/4) − γ̇t/2 of the simple shear F = I + γ̇t û ŷᵀ (û ⊥ ŷ the
    /// flow direction), about 1 − γ̇t/2. Between particles at y and y', u(y) t − u(y') t =
    /// s' (y − y') û with |s'| ≤ γ̇ t (u is γ̇-Lipschitz, clamped beyond the walls), so the
    /// displacement of their separation r is I + s' û ŷᵀ applied to it, which leaves it at
    /// least σ(|s'|) |r| ≥ σ(γ̇ t) |r| long: a pair sliding past the other along the flow
    /// (r along ŷ) only moves apart, and the one that closes most lies at about 45°. A flow
    /// with a component along y (not a plane Couette flow) gets the triangle bound 1 − γ̇ t.
    /// NaN stays NaN.
    pub fn min_stretch(&self, elapsed: f64) -> f64 {
        let s = self.rate() * elapsed;
        if self.velocity.y == 0.0 {
            // The same value as √(1 + s²/4) − s/2, without the cancellation.
            1.0 / ((1.0 + 0.25 * s * s).sqrt() + 0.5 * s)
        } else {
            1.0 - s
        }
    }

    /// u(y), m/s.
    #[inline]
    pub fn velocity_at(&self, y: f64) -> DVec3 {
        self.velocity * ((y - self.y0) / (self.y1 - self.y0)).clamp(0.0, 1.0)
    }
}

/// Half pair list: each pair (i, j) once, in the row of i, with
/// |x_j − x_i|_min-image < cutoff(i, j) + skin at the last build.
///
/// Between builds it stays complete for the true cutoffs as long as no particle has moved
/// more than half the skin: [`needs_rebuild`](Self::needs_rebuild) tests exactly that, and
/// [`update`](Self::update) rebuilds when needed. Stored as compressed rows, one row per
/// particle, the rows in cell order (so that a loop over rows walks space coherently) and each
/// row in the deterministic order of the cell scan.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    skin: f64,
    max_cutoff: f64,
    /// Row r holds the neighbours of particle `row_particle[r]`: `neighbours[offsets[r]..offsets[r+1]]`.
    offsets: Vec<u32>,
    row_particle: Vec<u32>,
    row_of: Vec<u32>,
    neighbours: Vec<u32>,
    reference: Vec<DVec3>,
    cells: CellList,
    sorted_positions: Vec<DVec3>,
    sorted_lanes: SortedLanes,
    builds: u64,
}

impl PairList {
    /// An empty list with skin `skin` (m).
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            ..Default::default()
        }
    }

    /// The skin, m.
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// How many times the list has been built.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.neighbours.len()
    }

    /// True when the list holds no pair.
    pub fn is_empty(&self) -> bool {
        self.neighbours.is_empty()
    }

    /// Positions at the last build (a checkpoint stores them, so that a resumed run rebuilds
    /// the very same list).
    pub fn reference_positions(&self) -> &[DVec3] {
        &self.reference
    }

    /// The cell list of the last build.
    pub fn cells(&self) -> &CellList {
        &self.cells
    }

    /// The neighbours listed in the row of particle `i` (each pair is in one of its two rows).
    #[inline]
    pub fn neighbours(&self, i: usize) -> &[u32] {
        self.row(self.row_of[i] as usize).1
    }

    /// Number of rows (one per particle).
    pub fn rows(&self) -> usize {
        self.row_particle.len()
    }

    /// Row `r`: its particle `i` and the neighbours listed with it.
    #[inline]
    pub fn row(&self, r: usize) -> (usize, &[u32]) {
        (
            self.row_particle[r] as usize,
            &self.neighbours[self.offsets[r] as usize..self.offsets[r + 1] as usize],
        )
    }

    /// Index of the first pair of row `r` in list order (`r` = [`rows`](Self::rows) gives
    /// [`len`](Self::len)).
    #[inline]
    pub fn row_start(&self, r: usize) -> usize {
        self.offsets[r] as usize
    }

    /// The reach of the last build, m: its largest cutoff plus the skin. Every listed pair was
    /// closer than this (minimum image) at the [`reference_positions`](Self::reference_positions).
    pub fn reach(&self) -> f64 {
        self.max_cutoff + self.skin
    }

    /// All pairs `(i, j)`, each once (i the row's particle), row by row.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.rows()).flat_map(move |r| {
            let (i, js) = self.row(r);
            js.iter().map(move |&j| (i, j as usize))
        })
    }

    /// Builds the list. `positions` must be wrapped along periodic axes; `cutoff(i, j)` gives
    /// each pair's cutoff (m) and must never exceed `max_cutoff`.
    pub fn build(
        &mut self,
        sim_box: &SimBox,
        positions: &[DVec3],
        max_cutoff: f64,
        cutoff: impl PairCutoff,
    ) -> Result<(), NeighbourError> {
        self.build_scanning(sim_box, positions, max_cutoff, cutoff, Unit::of_this_cpu())
    }

    /// [`build`](Self::build), the candidates tested in the lanes of `unit` (which the CPU
    /// must then have).
    fn build_scanning(
        &mut self,
        sim_box: &SimBox,
        positions: &[DVec3],
        max_cutoff: f64,
        cutoff: impl PairCutoff,
        unit: Unit,
    ) -> Result<(), NeighbourError> {
        let skin = self.skin;
        if !(max_cutoff.is_finite() && max_cutoff >= 0.0 && skin.is_finite() && skin >= 0.0) {
            return Err(NeighbourError::BadCutoff {
                cutoff: max_cutoff,
                skin,
            });
        }
        let len = sim_box.lengths().to_array();
        for a in 0..3 {
            if sim_box.periodic[a] && max_cutoff + skin > 0.5 * len[a] {
                return Err(NeighbourError::CutoffTooLarge {
                    axis: ['x', 'y', 'z'][a],
                    cutoff: max_cutoff,
                    skin,
                    half: 0.5 * len[a],
                });
            }
        }
        if let Some(index) = positions.iter().position(|p| !p.is_finite()) {
            return Err(NeighbourError::NonFinite {
                index,
                position: positions[index],
            });
        }
        let reach = max_cutoff + skin;
        // Zero reach (no interaction) would make infinitely many cells: use the box instead.
        let min_cell = if reach > 0.0 {
            reach / STENCIL as f64
        } else {
            f64::INFINITY
        };
        self.cells.rebuild(sim_box, positions, min_cell);
        self.sorted_positions.clear();
        self.sorted_positions
            .extend(self.cells.sorted.iter().map(|&i| positions[i as usize]));
        #[cfg(target_arch = "x86_64")]
        if unit != Unit::Scalar {
            self.sorted_lanes.fill(&self.sorted_positions);
        }
        let cutoff = &cutoff;
        // Along an axis at least 3 cells wide, the image of a neighbour cell is fixed by the
        // wrap of its index, so the pair vector is x_j + shift − x_i with no minimum-image
        // arithmetic. Narrower periodic axes fold several offsets onto one cell; there the
        // minimum image is taken per pair.
        let narrow = (0..3).any(|a| sim_box.periodic[a] && self.cells.dims[a] < 2 * STENCIL + 1);

        let n = positions.len();
        let dims = self.cells.dims;
        // Cells are scanned in pieces of x-rows of cells; each piece's rows and neighbours
        // are appended in piece order, so the list is the same for any number of pieces or
        // threads.
        let x_rows = dims[1] * dims[2];
        // Small lists from SPLIT_MIN particles scan in two pieces at the same time when a
        // worker is awake (see `crate::parallel`); the same list either way.
        let split = n >= SPLIT_MIN && x_rows >= 2 && crate::pool_awake();
        let slabs = if n >= PARALLEL_MIN {
            x_rows.min(PIECES)
        } else if split {
            2
        } else {
            1
        };
        let input = ScanInput {
            cells: &self.cells,
            sorted_positions: &self.sorted_positions,
            lanes: &self.sorted_lanes,
            sim_box,
            narrow,
            skin,
            reach,
            cutoff,
        };
        let scan = |k: usize| {
            let rows = (k * x_rows / slabs)..((k + 1) * x_rows / slabs);
            match unit {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: `Unit::of_this_cpu` found AVX-512F.
                Unit::Avx512 => unsafe { scan_slab_avx512(&input, rows) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: `Unit::of_this_cpu` found AVX2 and POPCNT.
                Unit::Avx2 => unsafe { scan_slab_avx2(&input, rows) },
                _ => scan_slab::<_, { Unit::Scalar as u8 }>(&input, rows),
            }
        };
        let parts: Vec<Slab> = if slabs == 1 {
            vec![scan(0)]
        } else if n < PARALLEL_MIN {
            let (mut first, mut second) = (None, None);
            crate::join_if_awake(|| first = Some(scan(0)), || second = Some(scan(1)));
            first.into_iter().chain(second).collect()
        } else {
            use rayon::prelude::*;
            (0..slabs).into_par_iter().map(scan).collect()
        };
        self.offsets.clear();
        self.offsets.reserve(n + 1);
        self.offsets.push(0);
        self.row_particle.clear();
        self.row_particle.reserve(n);
        self.row_of.clear();
        self.row_of.resize(n, 0);
        self.neighbours.clear();
        for part in &parts {
            let base = self.neighbours.len() as u32;
            for (&i, &end) in part.row_particle.iter().zip(&part.row_end) {
                self.row_of[i as usize] = self.row_particle.len() as u32;
                self.row_particle.push(i);
                self.offsets.push(base + end);
            }
            self.neighbours.extend_from_slice(&part.neighbours);
        }
        self.reference.clear();
        self.reference.extend_from_slice(positions);
        self.max_cutoff = max_cutoff;
        self.builds += 1;
        Ok(())
    }

    /// True when the list may have become incomplete: the particle count changed, or two
    /// particles have moved, relative to each other, by more than the skin (minimum image)
    /// since the last build: the spread of their displacements
    /// ([`Departures::spread`]) passed the skin.
    pub fn needs_rebuild(&self, sim_box: &SimBox, positions: &[DVec3]) -> bool {
        !self.holds_after_build(&self.departures_from_build_among(sim_box, positions, |_| true))
    }

    /// The particles `among`'s displacements since the build (minimum image): the measure of
    /// the plain rebuild test, for callers that move some particles after the others
    /// ([`Departures::merge`] joins those of two sets). Unknown (NaN) when the particle
    /// count changed or the list was never built.
    pub fn departures_from_build_among(
        &self,
        sim_box: &SimBox,
        positions: &[DVec3],
        among: impl Fn(usize) -> bool + Sync,
    ) -> Departures {
        self.departures_of(sim_box, positions, |_| DVec3::ZERO, among)
    }

    /// The particles `among`'s departures from their build positions carried by the flow
    /// `shear` over `elapsed` seconds, e = x − x⁰ − u(y⁰) t (minimum image): the measure of
    /// the flow's rebuild test (see [`needs_rebuild_in_shear`](Self::needs_rebuild_in_shear)).
    /// Unknown (NaN) when the particle count changed or the list was never built.
    pub fn departures_from_flow_among(
        &self,
        sim_box: &SimBox,
        positions: &[DVec3],
        (shear, elapsed): (&PlaneShear, f64),
        among: impl Fn(usize) -> bool + Sync,
    ) -> Departures {
        self.departures_of(sim_box, positions, drift_of(shear, elapsed), among)
    }

    /// [`departures_from_flow_among`](Self::departures_from_flow_among) of the particles
    /// `indices` (each below `positions.len()`), visiting those alone: for a set much smaller
    /// than all.
    pub fn departures_from_flow_of(
        &self,
        sim_box: &SimBox,
        positions: &[DVec3],
        (shear, elapsed): (&PlaneShear, f64),
        indices: &[usize],
    ) -> Departures {
        self.departures_of_indices(sim_box, positions, drift_of(shear, elapsed), indices)
    }

    /// [`departures_from_build_among`](Self::departures_from_build_among) of the particles
    /// `indices` (each below `positions.len()`), visiting those alone.
    pub fn departures_from_build_of(
        &self,
        sim_box: &SimBox,
        positions: &[DVec3],
        indices: &[usize],
    ) -> Departures {
        self.departures_of_indices(sim_box, positions, |_| DVec3::ZERO, indices)
    }

    /// Whether the list is still complete for particles whose displacements since the build
    /// are `d` (of every particle): no two moved by more than the skin relative to each other.
    pub fn holds_after_build(&self, d: &Departures) -> bool {
        d.spread() <= self.skin
    }

    /// Whether the list is still complete for particles whose departures from the flow
    /// `shear` (`Some((flow, elapsed))`) are `d` (of every particle): d.spread() + (1 − σ) ·
    /// reach ≤ skin, σ = [`PlaneShear::min_stretch`] (see
    /// [`needs_rebuild_in_shear`](Self::needs_rebuild_in_shear)). False without a flow, or
    /// in a box periodic along y, across which u(y) is not Lipschitz.
    pub fn holds_in_flow(&self, sim_box: &SimBox, shear: Option<(&PlaneShear, f64)>, d: &Departures) -> bool {
        match shear {
            Some((shear, elapsed)) if !sim_box.periodic[1] => {
                d.spread() + (1.0 - shear.min_stretch(elapsed)) * self.reach() <= self.skin
            }
            _ => false,
        }
    }

    /// The departures e = x − x⁰ − drift(y⁰) of the particles `among` (m, minimum image).
    fn departures_of(
        &self,
        sim_box: &SimBox,
        positions: &[DVec3],
        drift: impl Fn(f64) -> DVec3 + Sync,
        among: impl Fn(usize) -> bool + Sync,
    ) -> Departures {
        if positions.len() != self.reference.len() || self.builds == 0 {
            return Departures::UNKNOWN;
        }
        let add = |d: Departures, (i, &x): (usize, &DVec3)| {
            if among(i) {
                d.with(self.departure(sim_box, &drift, i, x))
            } else {
                d
            }
        };
        if positions.len() >= PARALLEL_MIN {
            use rayon::prelude::*;
            positions
                .par_iter()
                .enumerate()
                .fold(|| Departures::NONE, add)
                .reduce(|| Departures::NONE, Departures::merge)
        } else {
            // A loop rather than a fold, whose closure the compiler did not inline (the
            // accumulator then went through memory at every particle).
            let mut d = Departures::NONE;
            for (i, &x) in positions.iter().enumerate() {
                if among(i) {
                    d = d.with(self.departure(sim_box, &drift, i, x));
                }
            }
            d
        }
    }

    /// The departures e = x − x⁰ − drift(y⁰) of the particles `indices` (m, minimum image).
    fn departures_of_indices(
        &self,
        sim_box: &SimBox,
        positions: &[DVec3],
        drift: impl Fn(f64) -> DVec3 + Sync,
        indices: &[usize],
    ) -> Departures {
        if positions.len() != self.reference.len() || self.builds == 0 {
            return Departures::UNKNOWN;
        }
        let add = |d: Departures, &i: &usize| d.with(self.departure(sim_box, &drift, i, positions[i]));
        if indices.len() >= PARALLEL_MIN {
            use rayon::prelude::*;
            indices
                .par_iter()
                .fold(|| Departures::NONE, add)
                .reduce(|| Departures::NONE, Departures::merge)
        } else {
            let mut d = Departures::NONE;
            for &i in indices {
                d = d.with(self.departure(sim_box, &drift, i, positions[i]));
            }
            d
        }
    }

    /// The departure from its build position carried by `drift` of particle i, now at x (m).
    #[inline(always)]
    fn departure(&self, sim_box: &SimBox, drift: &impl Fn(f64) -> DVec3, i: usize, x: DVec3) -> DVec3 {
        let x0 = self.reference[i];
        let e = x - x0 - drift(x0.y);
        // Any image of a departure serves (see `needs_rebuild_in_shear`); the raw difference
        // is folded only when it is long, which a particle that crossed a periodic face is.
        if e.length_squared() <= self.skin * self.skin {
            e
        } else {
            sim_box.min_image(e)
        }
    }

    /// True when the list may have become incomplete for particles that move, on average,
    /// with the plane shear flow `shear`, `elapsed` seconds after the last build (or when the
    /// particle count changed). A tighter test than [`needs_rebuild`](Self::needs_rebuild)
    /// when the relative motion of neighbours is smaller than their motion.
    ///
    /// With u(y) the shear velocity at a particle's build position and e_i = x_i − x_i⁰ −
    /// u(y_i⁰) t its departure from the flow, a pair (i, j) unlisted at the build (distance
    /// r⁰ ≥ cutoff(i, j) + skin, in every periodic image: y is not periodic, so an image
    /// changes neither y_i⁰ − y_j⁰ nor what the flow does to it) is now at least
    /// σ r⁰ − |e_i − e_j| apart, with σ = [`PlaneShear::min_stretch`] (about 1 − γ̇ t/2,
    /// γ̇ = [`PlaneShear::rate`]): the flow's displacement shortens no separation by more
    /// than that factor. The list therefore stays complete while max |e_i − e_j| + (1 − σ) ·
    /// reach ≤ skin, which this tests with the bound [`Departures::spread`] of max |e_i − e_j|
    /// (minimum image; NaN counts as moved). Either this or the plain test of
    /// [`needs_rebuild`](Self::needs_rebuild) suffices, so only when both fail is it true:
    /// the plain one is the tighter while the particles are still far from the flow (the
    /// start-up of Couette flow from rest). With U = 0, or a box periodic along y, it is the
    /// plain test.
    pub fn needs_rebuild_in_shear(
        &self,
        sim_box: &SimBox,
        positions: &[DVec3],
        shear: &PlaneShear,
        elapsed: f64,
    ) -> bool {
        // The flow's test first: the plain one only where it fails.
        let flow = Some((shear, elapsed));
        let from_flow = self.departures_from_flow_among(sim_box, positions, (shear, elapsed), |_| true);
        !self.holds_in_flow(sim_box, flow, &from_flow) && self.needs_rebuild(sim_box, positions)
    }

    /// The departure from the flow `shear` that the flow's half of
    /// [`needs_rebuild_in_shear`](Self::needs_rebuild_in_shear) allows `elapsed` seconds after
    /// the build: (skin − (1 − σ) · reach)/2, m, σ = [`PlaneShear::min_stretch`]; it falls
    /// as `elapsed` grows. Not positive (or NaN) once that half cannot hold. It only holds in
    /// a box not periodic along y.
    pub fn flow_budget(&self, shear: &PlaneShear, elapsed: f64) -> f64 {
        0.5 * (self.skin - (1.0 - shear.min_stretch(elapsed)) * self.reach())
    }

    /// |e_i|² = |x − x_i⁰ − u(y_i⁰) t|² (minimum image, m²): how far particle `i`, at `x`
    /// `elapsed` = t seconds after the build, has departed from its build position carried by
    /// the flow `shear` (see [`needs_rebuild_in_shear`](Self::needs_rebuild_in_shear)), for
    /// callers that track only some of the particles; squared, to compare with the square of
    /// [`flow_budget`](Self::flow_budget) without a root. NaN stays NaN.
    #[inline(always)]
    pub fn departure_from_flow_squared(
        &self,
        sim_box: &SimBox,
        i: usize,
        x: DVec3,
        shear: &PlaneShear,
        elapsed: f64,
    ) -> f64 {
        let x0 = self.reference[i];
        sim_box
            .min_image(x - x0 - shear.velocity_at(x0.y) * elapsed)
            .length_squared()
    }

    /// Whether particle `i`, now at `x`, has moved more than half the skin (minimum image)
    /// from where the list was last built: the test [`needs_rebuild`](Self::needs_rebuild)
    /// applies to every particle, for callers that track only some of them. NaN counts as
    /// moved.
    #[inline(always)]
    pub fn moved_beyond_half_skin(&self, sim_box: &SimBox, i: usize, x: DVec3) -> bool {
        let limit = 0.25 * self.skin * self.skin;
        let x0 = self.reference[i];
        let raw = (x - x0).length_squared();
        // The minimum image is never longer than the raw difference: only a particle that
        // seems to have moved far (or crossed a periodic face) needs the folding.
        if raw <= limit {
            return false;
        }
        let moved = sim_box.min_image(x - x0).length_squared();
        // A NaN displacement also forces a rebuild, whose checks then report it.
        moved > limit || moved.is_nan()
    }

    /// Rebuilds if [`needs_rebuild_in_shear`](Self::needs_rebuild_in_shear) (or if
    /// `max_cutoff` grew); returns whether it did.
    pub fn update_in_shear(
        &mut self,
        sim_box: &SimBox,
        positions: &[DVec3],
        max_cutoff: f64,
        cutoff: impl PairCutoff,
        shear: &PlaneShear,
        elapsed: f64,
    ) -> Result<bool, NeighbourError> {
        if max_cutoff > self.max_cutoff || self.needs_rebuild_in_shear(sim_box, positions, shear, elapsed) {
            self.build(sim_box, positions, max_cutoff, cutoff)?;
            Ok(true)
        } else {
            Ok(false)
        }
    }

    /// Rebuilds if [`needs_rebuild`](Self::needs_rebuild); returns whether it did.
    pub fn update(
        &mut self,
        sim_box: &SimBox,
        positions: &[DVec3],
        max_cutoff: f64,
        cutoff: impl PairCutoff,
    ) -> Result<bool, NeighbourError> {
        if max_cutoff > self.max_cutoff || self.needs_rebuild(sim_box, positions) {
            self.build(sim_box, positions, max_cutoff, cutoff)?;
            Ok(true)
        } else {
            Ok(false)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform numbers in [0, scale) from a xorshift generator seeded with `seed`.
    fn uniform_from(mut seed: u64) -> impl FnMut(f64) -> f64 {
        move |scale| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * scale
        }
    }

    /// `PlaneShear::min_stretch` is the least factor by which the flow's displacement
    /// shortens a separation: over separations in every direction, for a flow along x and
    /// one along a diagonal of the x–z plane, at several γ̇ t, and across the clamped ends
    /// of the profile, no separation ends shorter than σ |r|, and the shortest ends within
    /// 1e-6 of it (directions 1e-4 rad apart in the flow–y plane, where the shortest lies).
    #[test]
    fn min_stretch_is_the_least_shortening_of_a_separation() {
        let mut uniform = uniform_from(0x2545_f491_4f6c_dd1d);
        for flow_dir in [DVec3::X, DVec3::new(1.0, 0.0, 1.0).normalize()] {
            for s in [1e-3, 0.05, 0.3, 1.0, 3.0] {
                let shear = PlaneShear {
                    velocity: flow_dir * s,
                    y0: 0.0,
                    y1: 1.0,
                };
                let sigma = shear.min_stretch(1.0);
                let stretch = |a: DVec3, r: DVec3| {
                    let b = a + r;
                    (b + shear.velocity_at(b.y) - a - shear.velocity_at(a.y)).length() / r.length()
                };
                // Random separations, some reaching past the walls (the clamped profile).
                for _ in 0..20_000 {
                    let a = DVec3::new(0.0, uniform(1.6) - 0.3, 0.0);
                    let r = DVec3::new(uniform(2.0) - 1.0, uniform(2.0) - 1.0, uniform(2.0) - 1.0) * 0.4;
                    if r.length() > 1e-6 {
                        assert!(
                            stretch(a, r) >= sigma * (1.0 - 1e-12),
                            "s {s}: {} < σ {sigma}",
                            stretch(a, r)
                        );
                    }
                }
                let shortest = (0..31_416)
                    .map(|k| {
                        let th = k as f64 * 1e-4;
                        let r = (flow_dir * th.cos() + DVec3::Y * th.sin()) * 0.01;
                        stretch(DVec3::new(0.0, 0.4, 0.0), r)
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    shortest >= sigma * (1.0 - 1e-12) && shortest <= sigma + 1e-6,
                    "s {s}: {shortest} against σ {sigma}"
                );
            }
        }
        // With a component along y only the triangle bound.
        let tilted = PlaneShear {
            velocity: DVec3::new(1.0, 0.5, 0.0),
            y0: 0.0,
            y1: 2.0,
        };
        assert_eq!(tilted.min_stretch(0.1), 1.0 - tilted.rate() * 0.1);
    }

    /// The AVX-512 and AVX2 candidate tests (those this CPU has) list the very same pairs in the same order as the scalar
    /// scan: random points with per-pair cutoffs (some zero), in a box periodic along x and z,
    /// once with ≥ 3 cells per axis and once narrow (2 cells along z: minimum image per pair).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_vector_scan_lists_what_the_scalar_scan_lists() {
        let units = floc_core::simd::units_of_this_cpu();
        if units.is_empty() {
            eprintln!(
                "neither AVX-512F nor AVX2 on this CPU: the vector scan is not used here, nothing to compare"
            );
            return;
        }
        let mut uniform = uniform_from(0x9e37_79b9_7f4a_7c15);
        for lz in [10.0, 1.8] {
            let b = SimBox::new(DVec3::ZERO, DVec3::new(10.0, 4.0, lz), [true, false, true]);
            let x: Vec<DVec3> = (0..3000)
                .map(|_| DVec3::new(uniform(10.0), uniform(4.0), uniform(lz)))
                .collect();
            let cutoff = |i: usize, j: usize| if (i + j).is_multiple_of(3) { 0.0 } else { 0.6 };
            let mut scalar = PairList::new(0.1);
            scalar.build_scanning(&b, &x, 0.6, cutoff, Unit::Scalar).unwrap();
            assert!(scalar.len() > 3 * x.len(), "{} pairs", scalar.len());
            // Row by row and pair for pair.
            let same = |scalar: &PairList, vector: &PairList, label: &str| {
                assert_eq!(scalar.offsets, vector.offsets, "{label}");
                assert_eq!(scalar.row_particle, vector.row_particle, "{label}");
                assert_eq!(scalar.neighbours, vector.neighbours, "{label}");
            };
            for &unit in &units {
                let mut vector = PairList::new(0.1);
                vector.build_scanning(&b, &x, 0.6, cutoff, unit).unwrap();
                same(&scalar, &vector, &format!("{unit:?}"));
            }
            // Every fourth particle has the largest cutoff with all (the SPH list's fluid):
            // said or not, the same list.
            struct Rows;
            impl PairCutoff for Rows {
                fn cutoff(&self, i: usize, j: usize) -> f64 {
                    if i.is_multiple_of(4) || j.is_multiple_of(4) {
                        0.6
                    } else {
                        0.25
                    }
                }
                fn whole_row(&self, i: usize) -> bool {
                    i.is_multiple_of(4)
                }
            }
            let mut scalar = PairList::new(0.1);
            scalar
                .build_scanning(&b, &x, 0.6, |i, j| Rows.cutoff(i, j), Unit::Scalar)
                .unwrap();
            assert!(scalar.len() > 2 * x.len(), "{} pairs", scalar.len());
            for &unit in &units {
                let mut vector = PairList::new(0.1);
                vector.build_scanning(&b, &x, 0.6, Rows, unit).unwrap();
                same(&scalar, &vector, &format!("{unit:?}, whole rows"));
            }
        }
    }

    /// A small list (from SPLIT_MIN, below PARALLEL_MIN particles) built in two pieces at the
    /// same time with a worker awake is the list built in one piece, pair for pair and in
    /// order, on any pool.
    #[test]
    fn a_split_build_lists_what_one_piece_lists() {
        let mut uniform = uniform_from(0x2545_f491_4f6c_dd1d);
        let b = SimBox::new(DVec3::ZERO, DVec3::new(4.0, 6.0, 4.0), [true, false, true]);
        let x: Vec<DVec3> = (0..1500)
            .map(|_| DVec3::new(uniform(4.0), uniform(6.0), uniform(4.0)))
            .collect();
        assert!((SPLIT_MIN..PARALLEL_MIN).contains(&x.len()));
        let mut one = PairList::new(0.1);
        one.build(&b, &x, 0.6, |_, _| 0.6).unwrap();
        assert!(one.len() > 3 * x.len(), "{} pairs", one.len());
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (split, awake) = pool.install(|| {
                crate::with_pool_awake(|| {
                    let mut list = PairList::new(0.1);
                    list.build(&b, &x, 0.6, |_, _| 0.6).unwrap();
                    (list, crate::pool_awake())
                })
            });
            assert_eq!(awake, threads > 1 && threads <= cores, "{threads} threads");
            assert_eq!(one.offsets, split.offsets, "{threads} threads");
            assert_eq!(one.row_particle, split.row_particle, "{threads} threads");
            assert_eq!(one.neighbours, split.neighbours, "{threads} threads");
        }
    }
}
