//! Cell list by counting sort.

use floc_core::{DVec3, SimBox};

/// Particles binned into a regular grid of cells at least `min_cell` wide on every axis.
///
/// `sorted[cell_start[c]..cell_start[c + 1]]` are the indices of the particles in cell `c`
/// (in increasing index order, since the counting sort is stable). Cells are numbered
/// `c = ix + nx (iy + ny iz)`. Along bounded axes positions outside the box are clamped
/// into the first or last cell, which keeps the search correct (just less selective).
#[derive(Clone, Debug, Default)]
pub struct CellList {
    /// Cells along x, y, z (each ≥ 1).
    pub dims: [usize; 3],
    /// Cell edge lengths, m (each ≥ `min_cell`, except on an axis shorter than `min_cell`).
    pub cell_size: [f64; 3],
    /// Start of each cell in `sorted`, plus one final entry equal to the particle count.
    pub cell_start: Vec<u32>,
    /// Particle indices ordered by cell.
    pub sorted: Vec<u32>,
    /// Cell of each particle.
    pub cell_of: Vec<u32>,
    lo: [f64; 3],
}

impl CellList {
    /// Bins `positions` (which must already be wrapped along periodic axes) into cells of at
    /// least `min_cell` on `sim_box`.
    pub fn build(sim_box: &SimBox, positions: &[DVec3], min_cell: f64) -> Self {
        let mut list = CellList::default();
        list.rebuild(sim_box, positions, min_cell);
        list
    }

    /// Rebuilds in place, reusing the allocations.
    pub fn rebuild(&mut self, sim_box: &SimBox, positions: &[DVec3], min_cell: f64) {
        let len = sim_box.lengths().to_array();
        self.lo = sim_box.lo.to_array();
        for a in 0..3 {
            let mut n = ((len[a] / min_cell).floor() as usize).clamp(1, 1 << 20);
            // Round-off can make L/n a hair below min_cell when L/min_cell is an integer:
            // then a pair within the reach could lie one cell further than the stencil.
            while n > 1 && len[a] / (n as f64) < min_cell {
                n -= 1;
            }
            self.dims[a] = n;
            self.cell_size[a] = len[a] / n as f64;
        }
        let ncells = self.dims.iter().product::<usize>();
        self.cell_start.clear();
        self.cell_start.resize(ncells + 1, 0);
        self.cell_of.clear();
        self.cell_of.reserve(positions.len());
        for p in positions {
            let c = self.cell_index(*p) as u32;
            self.cell_of.push(c);
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(positions.len(), 0);
        let mut fill: Vec<u32> = self.cell_start[..ncells].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut fill[c as usize];
            self.sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    /// Integer cell coordinates of a position (clamped into the grid).
    #[inline]
    pub fn cell_coords(&self, p: DVec3) -> [usize; 3] {
        let p = p.to_array();
        std::array::from_fn(|a| {
            let c = ((p[a] - self.lo[a]) / self.cell_size[a]).floor();
            if c <= 0.0 {
                0
            } else {
                (c as usize).min(self.dims[a] - 1)
            }
        })
    }

    /// Linear cell index of a position.
    #[inline]
    pub fn cell_index(&self, p: DVec3) -> usize {
        let [x, y, z] = self.cell_coords(p);
        x + self.dims[0] * (y + self.dims[1] * z)
    }

    /// Particles in cell `c`.
    #[inline]
    pub fn cell(&self, c: usize) -> &[u32] {
        &self.sorted[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// True when there are no cells (never after a build).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Like [`neighbour_cells`](Self::neighbour_cells), with the image shift of each cell:
    /// a particle at x in that cell is seen at x + shift from the cell at `coords`. The shift
    /// is exact along axes at least 3 cells wide; along narrower periodic axes it is zero and
    /// the caller must take the minimum image.
    pub fn neighbour_cells_with_shifts(
        &self,
        coords: [usize; 3],
        sim_box: &SimBox,
        out: &mut Vec<(usize, DVec3)>,
    ) {
        self.stencil_with_shifts(coords, sim_box, 1, out);
    }

    /// The cells within `reach` cells of `coords` along each axis (wrapped, clipped, no cell
    /// twice) with their image shifts; exact shifts along axes at least 2·reach + 1 cells wide.
    pub fn stencil_with_shifts(
        &self,
        coords: [usize; 3],
        sim_box: &SimBox,
        reach: usize,
        out: &mut Vec<(usize, DVec3)>,
    ) {
        out.clear();
        let len = sim_box.lengths().to_array();
        let width = 2 * reach + 1;
        let mut axis: [[(usize, f64); 5]; 3] = [[(0, 0.0); 5]; 3];
        let mut count = [0usize; 3];
        let r = reach.min(2) as isize;
        for a in 0..3 {
            let n = self.dims[a] as isize;
            for o in -r..=r {
                let v = coords[a] as isize + o;
                let (v, shift) = if sim_box.periodic[a] {
                    let w = v.rem_euclid(n);
                    let shift = if (n as usize) < width {
                        0.0
                    } else {
                        ((v - w) / n) as f64 * len[a]
                    };
                    (w as usize, shift)
                } else if v < 0 || v >= n {
                    continue;
                } else {
                    (v as usize, 0.0)
                };
                if !axis[a][..count[a]].iter().any(|&(c, _)| c == v) {
                    axis[a][count[a]] = (v, shift);
                    count[a] += 1;
                }
            }
        }
        for &(z, sz) in &axis[2][..count[2]] {
            for &(y, sy) in &axis[1][..count[1]] {
                for &(x, sx) in &axis[0][..count[0]] {
                    out.push((x + self.dims[0] * (y + self.dims[1] * z), DVec3::new(sx, sy, sz)));
                }
            }
        }
    }

    /// Distinct neighbour cells (including `c` itself) of the cell at `coords`: the 3×3×3 block,
    /// wrapped along periodic axes, clipped along bounded ones, with no cell listed twice
    /// (an axis only one or two cells wide would otherwise repeat cells).
    pub fn neighbour_cells(&self, coords: [usize; 3], periodic: [bool; 3], out: &mut Vec<usize>) {
        out.clear();
        let mut axis: [[usize; 3]; 3] = [[0; 3]; 3];
        let mut count = [0usize; 3];
        for a in 0..3 {
            let n = self.dims[a] as isize;
            for o in -1isize..=1 {
                let mut v = coords[a] as isize + o;
                if periodic[a] {
                    v = v.rem_euclid(n);
                } else if v < 0 || v >= n {
                    continue;
                }
                let v = v as usize;
                if !axis[a][..count[a]].contains(&v) {
                    axis[a][count[a]] = v;
                    count[a] += 1;
                }
            }
        }
        for &z in &axis[2][..count[2]] {
            for &y in &axis[1][..count[1]] {
                for &x in &axis[0][..count[0]] {
                    out.push(x + self.dims[0] * (y + self.dims[1] * z));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counting_sort_puts_every_particle_in_its_cell_once() {
        let b = SimBox::new(DVec3::ZERO, DVec3::new(1.0, 2.0, 0.5), [true, false, true]);
        let x: Vec<DVec3> = (0..200)
            .map(|i| {
                let t = i as f64;
                DVec3::new((t * 0.37) % 1.0, (t * 0.71) % 2.0, (t * 0.13) % 0.5)
            })
            .collect();
        let cl = CellList::build(&b, &x, 0.3);
        assert_eq!(cl.dims, [3, 6, 1]);
        let mut seen = vec![0; x.len()];
        for c in 0..cl.len() {
            for &i in cl.cell(c) {
                assert_eq!(cl.cell_index(x[i as usize]), c);
                seen[i as usize] += 1;
            }
            assert!(
                cl.cell(c).windows(2).all(|w| w[0] < w[1]),
                "stable order within a cell"
            );
        }
        assert!(seen.iter().all(|&s| s == 1));
    }

    #[test]
    fn narrow_axes_list_each_neighbour_cell_once() {
        let b = SimBox::new(DVec3::ZERO, DVec3::new(1.0, 1.0, 1.0), [true, true, false]);
        let cl = CellList::build(&b, &[DVec3::splat(0.5)], 0.45);
        assert_eq!(cl.dims, [2, 2, 2]);
        let mut out = Vec::new();
        cl.neighbour_cells([0, 1, 0], [true, true, false], &mut out);
        let mut sorted = out.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), out.len());
        assert_eq!(out.len(), 8);
    }
}
