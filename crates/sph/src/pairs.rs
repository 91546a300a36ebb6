//! The pairs that carry SPH interactions, sorted by kind once per neighbour-list build.
//!
//! A pair list over all particles also holds pairs without fluid (wall–wall, wall–solid,
//! solid–solid), and its fluid–boundary pairs come in either order. The sums of
//! [`crate::forces`] want neither branch in their loops: [`SphPairs::sort`] splits the list
//! into one row per fluid particle f with three neighbour runs,
//!
//! ```text
//! fluid:  fluid j > f (each fluid–fluid pair once)
//! walls:  every wall particle listed with f
//! solids: every solid listed with f
//! ```
//!
//! so that every loop runs over one kind of pair, with the fluid particle first. The rows keep
//! the pair list's row order (cell order) and each run keeps the list order, so the sums are
//! deterministic. A pair list is sorted again only after it was rebuilt.

use floc_core::ParticleKind;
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

    /// Fills the runs from per-row counts with `emit(push)` calling push(row, j) in list order.
    fn fill(&mut self, counts: &[u32], emit: impl FnOnce(&mut dyn FnMut(usize, u32))) {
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
        emit(&mut |r, j| {
            self.neighbours[next[r] as usize] = j;
            next[r] += 1;
        });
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
    /// Boundary particle (wall or solid) of each boundary row.
    pub boundary_particle: Vec<u32>,
    /// The fluid neighbours of each boundary row: the wall and solid runs seen from the
    /// boundary side, for the sums that gather onto boundary particles.
    pub boundary_fluid: Runs,
    /// Rows by z layer of cells: layer l holds rows `layer_start[l]..layer_start[l + 1]`
    /// (see [`PairList::layer_start`]: a pair joins the same or neighbouring layers).
    pub layer_start: Vec<u32>,
    /// [`PairList::builds`] of the list these were sorted from (0 = never sorted).
    sorted_from: u64,
    row_of: Vec<u32>,
    counts: [Vec<u32>; 3],
}

/// Chunks of list rows a large [`SphPairs::sort`] scans in parallel.
const SORT_CHUNKS: usize = 16;

/// What one chunk of list rows gives [`SphPairs::sort`]: the fluid neighbours of its fluid
/// rows and their counts, and its fluid–boundary pairs as (class, fluid row, other).
#[derive(Default)]
struct SortPart {
    fluid_counts: Vec<u32>,
    fluid: Vec<u32>,
    boundary: Vec<(u8, u32, u32)>,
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

    /// Sorts `list` (a half list over particles of kinds `kind`) unless it is the list these
    /// pairs were last sorted from, unchanged since.
    pub fn sort(&mut self, list: &PairList, kind: &[ParticleKind]) {
        if self.sorted_from == list.builds() && self.sorted_from != 0 && self.row_of.len() == kind.len() {
            return;
        }
        let n = kind.len();
        self.row_particle.clear();
        self.row_of.clear();
        self.row_of.resize(n, u32::MAX);
        self.layer_start.clear();
        for layer in list.layer_start().windows(2) {
            self.layer_start.push(self.row_particle.len() as u32);
            for r in layer[0] as usize..layer[1] as usize {
                let (i, _) = list.row(r);
                if kind[i] == ParticleKind::Fluid {
                    self.row_of[i] = self.row_particle.len() as u32;
                    self.row_particle.push(i as u32);
                }
            }
        }
        self.layer_start.push(self.row_particle.len() as u32);
        // One pass over the list in chunks of rows (in parallel for large lists): each chunk
        // keeps its fluid rows' fluid neighbours as they are, and lists its fluid–boundary
        // pairs as (class, fluid row, other). The chunks are joined in list order, so the
        // runs are the same for any chunking.
        let row_of = &self.row_of;
        let scan = |r0: usize, r1: usize| {
            let mut part = SortPart::default();
            for r in r0..r1 {
                let (i, js) = list.row(r);
                let fluid_row = kind[i] == ParticleKind::Fluid;
                let before = part.fluid.len();
                for &j in js {
                    match class(kind, i, j as usize) {
                        Some((0, _, _)) => part.fluid.push(j),
                        Some((c, f, other)) => part.boundary.push((c as u8, row_of[f], other as u32)),
                        None => {}
                    }
                }
                if fluid_row {
                    part.fluid_counts.push((part.fluid.len() - before) as u32);
                }
            }
            part
        };
        let rows_listed = list.rows();
        let parts: Vec<SortPart> = if kind.len() >= crate::forces::PARALLEL_MIN {
            use rayon::prelude::*;
            (0..SORT_CHUNKS)
                .into_par_iter()
                .map(|k| scan(k * rows_listed / SORT_CHUNKS, (k + 1) * rows_listed / SORT_CHUNKS))
                .collect()
        } else {
            vec![scan(0, rows_listed)]
        };
        let fluid = &mut self.fluid;
        fluid.offsets.clear();
        fluid.offsets.push(0);
        fluid.neighbours.clear();
        for part in &parts {
            for &c in &part.fluid_counts {
                let end = fluid.offsets.last().copied().unwrap_or(0) + c;
                fluid.offsets.push(end);
            }
            fluid.neighbours.extend_from_slice(&part.fluid);
        }
        let rows = self.row_particle.len();
        for c in &mut self.counts[1..] {
            c.clear();
            c.resize(rows, 0);
        }
        for part in &parts {
            for &(c, row, _) in &part.boundary {
                self.counts[c as usize][row as usize] += 1;
            }
        }
        for (c, runs) in [(1u8, &mut self.walls), (2, &mut self.solids)] {
            runs.fill(&self.counts[c as usize], |push| {
                for part in &parts {
                    for &(k, row, other) in &part.boundary {
                        if k == c {
                            push(row as usize, other);
                        }
                    }
                }
            });
        }
        // The boundary side: rows in particle order, fluid neighbours in fluid-row order.
        let mut count = vec![0u32; n];
        for runs in [&self.walls, &self.solids] {
            for &b in &runs.neighbours {
                count[b as usize] += 1;
            }
        }
        self.boundary_particle.clear();
        self.boundary_particle
            .extend((0..n as u32).filter(|&b| count[b as usize] > 0));
        let mut brow = vec![u32::MAX; n];
        for (r, &b) in self.boundary_particle.iter().enumerate() {
            brow[b as usize] = r as u32;
        }
        let counts: Vec<u32> = self
            .boundary_particle
            .iter()
            .map(|&b| count[b as usize])
            .collect();
        let (walls, solids, fluid_of) = (&self.walls, &self.solids, &self.row_particle);
        self.boundary_fluid.fill(&counts, |push| {
            for (r, &f) in fluid_of.iter().enumerate() {
                for &b in walls.of(r).iter().chain(solids.of(r)) {
                    push(brow[b as usize] as usize, f);
                }
            }
        });
        self.sorted_from = list.builds();
    }

    /// Number of boundary rows (walls and solids with a fluid neighbour).
    pub fn boundary_rows(&self) -> usize {
        self.boundary_particle.len()
    }

    /// Sorts a list every time (for one-off sums on a freshly built list).
    pub fn from_list(list: &PairList, kind: &[ParticleKind]) -> Self {
        let mut s = SphPairs::default();
        s.sort(list, kind);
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
        let s = SphPairs::from_list(&list, &kinds);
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
