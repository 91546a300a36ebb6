//! The pairs that carry SPH interactions, sorted by kind once per neighbour-list build.
//!
//! A pair list over all particles also holds pairs without fluid (wall–wall, wall–solid,
//! solid–solid), and its fluid–boundary pairs come in either order. The sums of
//! [`crate::forces`] want neither branch in their loops: [`SphPairs::sort`] splits the list
//! into one row per fluid particle f with three neighbour runs,
//!
//! ```text
//! fluid:  the fluid neighbours listed in f's row (each fluid–fluid pair once)
//! walls:  every wall particle listed with f
//! solids: every solid listed with f
//! ```
//!
//! so that every loop runs over one kind of pair, with the fluid particle first. The rows
//! come in chunks along z (see [`SphPairs::chunk_start`]: what lets the sums run in
//! parallel), each chunk in the pair list's row order (cell order), and each run keeps the
//! list order, so the sums are deterministic. A pair list is sorted again only after it was
//! rebuilt.

use floc_core::{ParticleKind, SimBox};
use floc_neighbour::PairList;

/// Neighbour runs of one kind, row by row (compressed rows).
#[derive(Clone, Debug, Default)]
pub struct Runs {
    offsets: Vec<u32>,
    neighbours: Vec<u32>,
}

impl Runs {
    /// The neighbours of row `r`.
    #[inline]
    pub fn of(&self, r: usize) -> &[u32] {
        &self.neighbours[self.offsets[r] as usize..self.offsets[r + 1] as usize]
    }

    /// Neighbours in the rows before row `r` (`r` up to the row count).
    #[inline]
    fn before(&self, r: usize) -> usize {
        self.offsets.get(r).map_or(0, |&o| o as usize)
    }

    /// Fills the runs from per-row counts with the (row, j) of `items`, in their order.
    fn fill(&mut self, counts: &[u32], items: impl Iterator<Item = (usize, u32)>) {
        self.offsets.clear();
        self.offsets.push(0);
        let mut total = 0u32;
        for &c in counts {
            total += c;
            self.offsets.push(total);
        }
        self.neighbours.clear();
        self.neighbours.resize(total as usize, 0);
        let mut next: Vec<u32> = self.offsets[..counts.len()].to_vec();
        for (r, j) in items {
            self.neighbours[next[r] as usize] = j;
            next[r] += 1;
        }
    }
}

/// The SPH pairs of a pair list, one row per fluid particle (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct SphPairs {
    /// Fluid particle of each row.
    pub row_particle: Vec<u32>,
    /// Fluid neighbours j (each fluid–fluid pair once).
    pub fluid: Runs,
    /// Wall neighbours.
    pub walls: Runs,
    /// Solid neighbours.
    pub solids: Runs,
    /// Boundary particle (wall or solid) of each boundary row: the walls with a fluid
    /// neighbour in particle order, then the solids with one in the list's row order (cell
    /// by cell).
    pub boundary_particle: Vec<u32>,
    /// The fluid neighbours of each boundary row: the wall and solid runs seen from the
    /// boundary side, for the sums that gather onto boundary particles.
    pub boundary_fluid: Runs,
    /// Rows by chunk of z: chunk c holds rows `chunk_start[c]..chunk_start[c + 1]`, the fluid
    /// particles whose z at the list's build lies in the c-th of equal parts of the box
    /// length. Large systems (from [`floc_neighbour::PARALLEL_MIN`] particles) have an even
    /// number of chunks, each at least twice the list's reach long, so that chunks of the same
    /// parity lie more than 2 reach apart: no particle is within reach of two of them, and
    /// loops that write both particles of a pair can run those chunks at the same time (also
    /// across a periodic z). Others have one chunk.
    pub chunk_start: Vec<u32>,
    /// The boundary rows of solids by chunk of z, as the fluid rows (see `chunk_start`):
    /// chunk c holds `solid_rows[solid_chunk_start[c]..solid_chunk_start[c + 1]]`. A solid's
    /// fluid neighbours lie within reach of it, so a chunk's solid rows write no particle
    /// that a chunk of the same parity writes.
    pub solid_rows: Vec<u32>,
    /// Where each chunk's solid rows start in `solid_rows` (one more entry than chunks).
    pub solid_chunk_start: Vec<u32>,
    /// [`PairList::builds`] of the list these were sorted from (0 = never sorted).
    sorted_from: u64,
    /// Whether the fluid–solid pairs are left out (the solids then take no part in the sums:
    /// see [`SphPairs::without_solids`]).
    solids_left_out: bool,
    row_of: Vec<u32>,
    counts: [Vec<u32>; 3],
}

/// Chunks of list rows a large [`SphPairs::sort`] scans in parallel.
const SORT_CHUNKS: usize = 16;

/// Most row chunks (see [`SphPairs::chunk_start`]).
pub const MAX_CHUNKS: usize = 16;

/// The number of row chunks along a z length `lz` for pairs shorter than `reach` (m): even,
/// each chunk at least 2 reach long, at most [`MAX_CHUNKS`]; 1 if that allows fewer than two.
fn row_chunk_count(lz: f64, reach: f64) -> usize {
    let pairs_of_chunks = if reach > 0.0 {
        (lz / (4.0 * reach)).floor()
    } else {
        0.0
    };
    let chunks = (2 * (pairs_of_chunks.min(MAX_CHUNKS as f64) as usize)).min(MAX_CHUNKS);
    if chunks < 2 {
        1
    } else {
        chunks
    }
}

/// Sorts (chunk, item) pairs by chunk, stably (the given order stays within a chunk), into
/// the items `out` and where each of the `chunks` chunks starts in them, `start` (one more
/// entry than chunks).
fn sort_by_chunk(mut items: Vec<(u32, u32)>, chunks: usize, out: &mut Vec<u32>, start: &mut Vec<u32>) {
    items.sort_by_key(|&(c, _)| c);
    out.clear();
    out.extend(items.iter().map(|&(_, i)| i));
    start.clear();
    start.extend((0..chunks).map(|c| items.partition_point(|&(k, _)| (k as usize) < c) as u32));
    start.push(items.len() as u32);
}

/// Which run a pair (fluid f, other j) belongs to, or `None` for pairs without fluid.
#[inline]
fn class(kind: &[ParticleKind], i: usize, j: usize) -> Option<(usize, usize, usize)> {
    use ParticleKind::*;
    match (kind[i], kind[j]) {
        (Fluid, Fluid) => Some((0, i, j)),
        (Fluid, Wall) => Some((1, i, j)),
        (Wall, Fluid) => Some((1, j, i)),
        (Fluid, Solid) => Some((2, i, j)),
        (Solid, Fluid) => Some((2, j, i)),
        _ => None,
    }
}

impl SphPairs {
    /// Number of rows (fluid particles).
    pub fn rows(&self) -> usize {
        self.row_particle.len()
    }

    /// The first row of the second of two runs of rows that cost the pair sums about as much
    /// each. The cost of rows is modelled as 4 per fluid neighbour, 5 per wall or solid
    /// neighbour and 160 per row, fitted to the timed halves of the reference cell split at
    /// its middle row and at half its listed neighbours (either of which left one half
    /// dearer than the other).
    ///
    /// `with_solids`: whether the rows' solid neighbours count (not when the solid rows run
    /// from the solid side, halved between the halves).
    pub fn balanced_split(&self, with_solids: bool) -> usize {
        let solids = |r: usize| if with_solids { self.solids.before(r) } else { 0 };
        let listed = |r: usize| 4 * self.fluid.before(r) + 5 * (self.walls.before(r) + solids(r)) + 160 * r;
        let half = listed(self.rows()) / 2;
        let (mut lo, mut hi) = (0, self.rows());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if listed(mid) < half {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// Sorts `list` (a half list over particles of kinds `kind`) unless it is the list these
    /// pairs were last sorted from, unchanged since.
    pub fn sort(&mut self, list: &PairList, kind: &[ParticleKind], sim_box: &SimBox) {
        let without_solids = self.solids_left_out;
        if self.sorted_from == list.builds() && self.sorted_from != 0 && self.row_of.len() == kind.len() {
            return;
        }
        let n = kind.len();
        let parallel = n >= floc_neighbour::PARALLEL_MIN;
        // Rows by chunk of z (see `chunk_start`), each chunk in list order.
        let chunks = if parallel {
            row_chunk_count(sim_box.lengths().z, list.reach())
        } else {
            1
        };
        let (z0, lz) = (sim_box.lo.z, sim_box.lengths().z);
        let x = list.reference_positions();
        let chunk_of = |i: usize| (((x[i].z - z0) / lz * chunks as f64) as usize).min(chunks - 1);
        let fluid_rows: Vec<(u32, u32)> = (0..list.rows())
            .map(|r| list.row(r).0)
            .filter(|&i| kind[i] == ParticleKind::Fluid)
            .map(|i| (chunk_of(i) as u32, i as u32))
            .collect();
        // Stable: the list order stays within a chunk.
        sort_by_chunk(fluid_rows, chunks, &mut self.row_particle, &mut self.chunk_start);
        self.row_of.clear();
        self.row_of.resize(n, u32::MAX);
        for (r, &i) in self.row_particle.iter().enumerate() {
            self.row_of[i as usize] = r as u32;
        }
        // The fluid runs: each fluid row's fluid neighbours in its list row, in list order,
        // built by chunk (in parallel for large lists) and joined in chunk order.
        let (rows_of_chunk, row_particle) = (&self.chunk_start, &self.row_particle);
        let fluid_runs = |c: usize| {
            let (mut counts, mut js) = (Vec::new(), Vec::new());
            for &i in &row_particle[rows_of_chunk[c] as usize..rows_of_chunk[c + 1] as usize] {
                let before = js.len();
                js.extend(
                    list.neighbours(i as usize)
                        .iter()
                        .filter(|&&j| kind[j as usize] == ParticleKind::Fluid),
                );
                counts.push((js.len() - before) as u32);
            }
            (counts, js)
        };
        let pieces: Vec<(Vec<u32>, Vec<u32>)> = if parallel {
            use rayon::prelude::*;
            (0..chunks).into_par_iter().map(fluid_runs).collect()
        } else {
            vec![fluid_runs(0)]
        };
        let fluid = &mut self.fluid;
        fluid.offsets.clear();
        fluid.offsets.push(0);
        let mut end = 0;
        for (counts, _) in &pieces {
            for &c in counts {
                end += c;
                fluid.offsets.push(end);
            }
        }
        // The chunks' neighbours side by side, each copied into its place.
        fluid.neighbours.resize(end as usize, 0);
        let mut places = Vec::with_capacity(pieces.len());
        let mut rest = &mut fluid.neighbours[..];
        for (_, js) in &pieces {
            let (place, after) = rest.split_at_mut(js.len());
            places.push((place, &js[..]));
            rest = after;
        }
        if parallel {
            use rayon::prelude::*;
            places
                .into_par_iter()
                .for_each(|(place, js)| place.copy_from_slice(js));
        } else {
            places
                .into_iter()
                .for_each(|(place, js)| place.copy_from_slice(js));
        }
        // The fluid–boundary pairs as (class, fluid row, other), in list order, from chunks of
        // list rows (in parallel for large lists) joined in list order.
        let row_of = &self.row_of;
        // (fluid row, other) of the walls [0] and of the solids [1].
        let scan = |r0: usize, r1: usize| {
            let mut boundary: [Vec<(u32, u32)>; 2] = Default::default();
            for r in r0..r1 {
                let (i, js) = list.row(r);
                for &j in js {
                    if let Some((c @ 1..=2, f, other)) = class(kind, i, j as usize) {
                        if c == 2 && without_solids {
                            continue;
                        }
                        boundary[c - 1].push((row_of[f], other as u32));
                    }
                }
            }
            boundary
        };
        let rows_listed = list.rows();
        let parts: Vec<[Vec<(u32, u32)>; 2]> = if parallel {
            use rayon::prelude::*;
            (0..SORT_CHUNKS)
                .into_par_iter()
                .map(|k| scan(k * rows_listed / SORT_CHUNKS, (k + 1) * rows_listed / SORT_CHUNKS))
                .collect()
        } else {
            vec![scan(0, rows_listed)]
        };
        let rows = self.row_particle.len();
        // Each class's runs (1: walls, 2: solids) and how many fluid neighbours each of its
        // particles has, the two side by side for large lists.
        let class_runs = |c: usize, runs: &mut Runs, counts: &mut Vec<u32>, per_particle: &mut Vec<u32>| {
            counts.clear();
            counts.resize(rows, 0);
            for part in &parts {
                for &(row, _) in &part[c - 1] {
                    counts[row as usize] += 1;
                }
            }
            let items = parts.iter().flat_map(|part| part[c - 1].iter());
            runs.fill(counts, items.map(|&(row, other)| (row as usize, other)));
            per_particle.clear();
            per_particle.resize(n, 0);
            for &b in &runs.neighbours {
                per_particle[b as usize] += 1;
            }
        };
        let [_, wall_counts, solid_counts] = &mut self.counts;
        let (mut wall_count, mut solid_count) = (Vec::new(), Vec::new());
        let (walls, solids) = (&mut self.walls, &mut self.solids);
        let join = |a: &mut (dyn FnMut() + Send), b: &mut (dyn FnMut() + Send)| {
            if parallel {
                rayon::join(a, b);
            } else {
                a();
                b();
            }
        };
        join(
            &mut || class_runs(1, walls, wall_counts, &mut wall_count),
            &mut || class_runs(2, solids, solid_counts, &mut solid_count),
        );
        // The boundary side: the walls' rows in particle order (a wall is built layer by
        // layer), then the solids' in the list's row order, which walks space cell by cell:
        // consecutive solid rows then share more of their fluid neighbours, whose lines stay
        // in cache (particle order is the order of random placement); fluid neighbours in
        // fluid-row order.
        self.boundary_particle.clear();
        self.boundary_particle
            .extend((0..n as u32).filter(|&b| wall_count[b as usize] > 0));
        let wall_rows = self.boundary_particle.len();
        self.boundary_particle.extend(
            (0..list.rows())
                .map(|r| list.row(r).0 as u32)
                .filter(|&b| solid_count[b as usize] > 0),
        );
        let mut brow = vec![u32::MAX; n];
        for (r, &b) in self.boundary_particle.iter().enumerate() {
            brow[b as usize] = r as u32;
        }
        let bf = &mut self.boundary_fluid;
        bf.offsets.clear();
        bf.offsets.push(0);
        let mut total = 0u32;
        for &b in &self.boundary_particle {
            total += wall_count[b as usize] + solid_count[b as usize];
            bf.offsets.push(total);
        }
        bf.neighbours.clear();
        bf.neighbours.resize(total as usize, 0);
        let offsets = &bf.offsets;
        let (wall_side, solid_side) = bf.neighbours.split_at_mut(offsets[wall_rows] as usize);
        let fluid_of = &self.row_particle;
        // One side's rows (from `first`, their neighbours from `out`'s start) from its runs.
        let fill_side = |runs: &Runs, out: &mut [u32], first: usize| {
            let base = offsets[first];
            let mut next: Vec<u32> = offsets[first..].iter().map(|&o| o - base).collect();
            for (r, &f) in fluid_of.iter().enumerate() {
                for &b in runs.of(r) {
                    let row = brow[b as usize] as usize - first;
                    out[next[row] as usize] = f;
                    next[row] += 1;
                }
            }
        };
        let (walls, solids) = (&self.walls, &self.solids);
        join(&mut || fill_side(walls, &mut *wall_side, 0), &mut || {
            fill_side(solids, &mut *solid_side, wall_rows)
        });
        // The solids' boundary rows by chunk, each chunk in row order.
        let solid_rows: Vec<(u32, u32)> = (0..self.boundary_particle.len())
            .filter(|&r| kind[self.boundary_particle[r] as usize] == ParticleKind::Solid)
            .map(|r| (chunk_of(self.boundary_particle[r] as usize) as u32, r as u32))
            .collect();
        sort_by_chunk(
            solid_rows,
            chunks,
            &mut self.solid_rows,
            &mut self.solid_chunk_start,
        );
        self.sorted_from = list.builds();
    }

    /// The build of the pair list these pairs were last sorted from (see
    /// [`PairList::builds`]; 0 before the first sort).
    pub fn sorted_from(&self) -> u64 {
        self.sorted_from
    }

    /// Number of boundary rows (walls and solids with a fluid neighbour).
    pub fn boundary_rows(&self) -> usize {
        self.boundary_particle.len()
    }

    /// Empty pairs that leave the fluid–solid pairs out of every run when they sort a list:
    /// the solids are then no part of the SPH sums (the liquid acts on them by another
    /// model, `coupling.hydrodynamics: Stokes`), though the list holds them.
    pub fn without_solids() -> Self {
        SphPairs {
            solids_left_out: true,
            ..SphPairs::default()
        }
    }

    /// Sorts a list every time (for one-off sums on a freshly built list).
    pub fn from_list(list: &PairList, kind: &[ParticleKind], sim_box: &SimBox) -> Self {
        let mut s = SphPairs::default();
        s.sort(list, kind, sim_box);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use floc_core::{DVec3, SimBox};

    #[test]
    fn every_pair_with_fluid_appears_once_with_the_fluid_particle_first() {
        use ParticleKind::*;
        let b = SimBox::new(DVec3::ZERO, DVec3::splat(1.0), [true; 3]);
        let kinds = [Fluid, Wall, Solid, Fluid, Wall, Fluid, Solid, Solid];
        let x: Vec<DVec3> = (0..kinds.len())
            .map(|k| DVec3::new(0.05 * k as f64, 0.03 * (k % 3) as f64, 0.0))
            .collect();
        let mut list = PairList::new(0.0);
        list.build(&b, &x, 0.45, |_, _| 0.45).unwrap();
        let s = SphPairs::from_list(&list, &kinds, &b);
        let mut seen = Vec::new();
        for r in 0..s.rows() {
            let f = s.row_particle[r] as usize;
            assert_eq!(kinds[f], Fluid);
            for (runs, kind) in [(&s.fluid, Fluid), (&s.walls, Wall), (&s.solids, Solid)] {
                for &j in runs.of(r) {
                    assert_eq!(kinds[j as usize], kind);
                    seen.push((f.min(j as usize), f.max(j as usize)));
                }
            }
        }
        let mut from_boundary = Vec::new();
        for r in 0..s.boundary_rows() {
            let b = s.boundary_particle[r] as usize;
            assert_ne!(kinds[b], Fluid);
            for &f in s.boundary_fluid.of(r) {
                assert_eq!(kinds[f as usize], Fluid);
                from_boundary.push((b.min(f as usize), b.max(f as usize)));
            }
        }
        from_boundary.sort();
        let mut boundary_pairs: Vec<(usize, usize)> = seen
            .iter()
            .copied()
            .filter(|&(i, j)| kinds[i] != Fluid || kinds[j] != Fluid)
            .collect();
        boundary_pairs.sort();
        assert_eq!(from_boundary, boundary_pairs);
        seen.sort();
        let mut expected: Vec<(usize, usize)> = list
            .pairs()
            .filter(|&(i, j)| kinds[i] == Fluid || kinds[j] == Fluid)
            .collect();
        expected.sort();
        assert_eq!(seen, expected);
        assert!(!expected.is_empty());
    }
}
