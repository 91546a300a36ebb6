//! Aggregates as connected components of the contact graph, with periodic images unwrapped.

use floc_core::{DVec3, SimBox};
use serde::Serialize;

use crate::shape::{classify, gyration_invariants, Shape, ShapeInvariants};

/// Default relative tolerance of [`contacts_by_distance`]: two spheres touch when their centre
/// distance is at most (R_i + R_j)(1 + tolerance). 2 % covers the JKR tensile range
/// |δ_c| of the reference cell (a few tenths of a per cent of R) with a margin, and is far
/// below the gap of primaries that merely pass close.
pub const DEFAULT_CONTACT_TOLERANCE: f64 = 0.02;

/// One aggregate (a lone primary is an aggregate of size 1).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Aggregate {
    /// Indices of the member primaries (into the input arrays), ascending.
    pub members: Vec<usize>,
    /// Total mass, in the units of the input masses.
    pub mass: f64,
    /// Centre of mass, m, wrapped into the box.
    pub centre: DVec3,
    /// Radius of gyration √((1/M) Σ m_i |r_i − r_cm|²), m, periodic images unwrapped.
    pub radius_of_gyration: f64,
    /// Gyration-tensor invariants.
    pub invariants: ShapeInvariants,
    /// Shape class.
    pub shape: Shape,
    /// True when the aggregate connects to its own periodic image (it spans the box), so
    /// its unwrapped extent, R_g and shape are not well defined.
    pub wraps: bool,
}

impl Aggregate {
    /// Number of primaries.
    pub fn size(&self) -> usize {
        self.members.len()
    }
}

/// Contacts from distances, for data without a contact state: pairs whose minimum-image
/// centre distance is at most (R_i + R_j)(1 + `tolerance`). O(N) with a cell grid.
pub fn contacts_by_distance(
    sim_box: &SimBox,
    positions: &[DVec3],
    radii: &[f64],
    tolerance: f64,
) -> Vec<(usize, usize)> {
    let n = positions.len();
    if n < 2 {
        return Vec::new();
    }
    let rmax = radii.iter().cloned().fold(0.0, f64::max);
    let reach = 2.0 * rmax * (1.0 + tolerance);
    let len = sim_box.lengths().to_array();
    let lo = sim_box.lo.to_array();
    let dims = cell_grid(len, reach, n);
    let cell_of = |p: DVec3| -> [usize; 3] {
        let p = p.to_array();
        std::array::from_fn(|a| {
            let c = ((p[a] - lo[a]) / (len[a] / dims[a] as f64)).floor();
            (c.max(0.0) as usize).min(dims[a] - 1)
        })
    };
    let index = |c: [usize; 3]| c[0] + dims[0] * (c[1] + dims[1] * c[2]);
    let ncell = dims.iter().product::<usize>();
    let mut start = vec![0usize; ncell + 1];
    let cells: Vec<usize> = positions.iter().map(|&p| index(cell_of(p))).collect();
    for &c in &cells {
        start[c + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut sorted = vec![0usize; n];
    for (i, &c) in cells.iter().enumerate() {
        sorted[fill[c]] = i;
        fill[c] += 1;
    }
    let mut out = Vec::new();
    let mut seen = Vec::with_capacity(27);
    for i in 0..n {
        let c = cell_of(positions[i]);
        seen.clear();
        for o in 0..27 {
            let off = [o % 3, (o / 3) % 3, o / 9];
            let mut nb = [0usize; 3];
            let mut valid = true;
            for a in 0..3 {
                let v = c[a] as isize + off[a] as isize - 1;
                let m = dims[a] as isize;
                nb[a] = if sim_box.periodic[a] {
                    v.rem_euclid(m) as usize
                } else if v < 0 || v >= m {
                    valid = false;
                    0
                } else {
                    v as usize
                };
            }
            let k = index(nb);
            if !valid || seen.contains(&k) {
                continue;
            }
            seen.push(k);
            for &j in &sorted[start[k]..start[k + 1]] {
                if j <= i {
                    continue;
                }
                let touch = (radii[i] + radii[j]) * (1.0 + tolerance);
                if sim_box.separation(positions[i], positions[j]).length_squared() <= touch * touch {
                    out.push((i, j));
                }
            }
        }
    }
    out.sort_unstable();
    out
}

/// The cells along each axis of [`contacts_by_distance`]'s grid over a box of edges `len`
/// for `n` spheres whose contacts reach `reach`: each cell at least `reach` wide, and at most
/// about two cells per sphere in all (a dilute frame in a large box — a dump of anyone's —
/// would otherwise ask for up to 1024³ cells, 8 GiB of them empty); larger cells only make the
/// search less selective, never wrong.
pub(crate) fn cell_grid(len: [f64; 3], reach: f64, n: usize) -> [usize; 3] {
    let mut dims: [usize; 3] = std::array::from_fn(|a| {
        let k = (len[a] / reach).floor();
        if k.is_finite() && k >= 1.0 {
            (k as usize).min(1 << 10)
        } else if k >= 1.0 {
            1 << 10
        } else {
            1
        }
    });
    let limit = n.saturating_mul(2).max(64);
    while dims.iter().product::<usize>() > limit {
        let widest = (0..3).max_by_key(|&a| dims[a]).unwrap_or(0);
        dims[widest] = (dims[widest] / 2).max(1);
    }
    dims
}

/// Union–find with path halving and union by size.
struct DisjointSets {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl DisjointSets {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let p = self.parent[x as usize];
            self.parent[x as usize] = self.parent[p as usize];
            x = self.parent[x as usize];
        }
        x
    }

    fn union(&mut self, a: u32, b: u32) {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        if self.size[a as usize] < self.size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
    }
}

/// Aggregates of the primaries at `positions` with `radii` (m) and `masses`, given the
/// contact pairs (index pairs into those arrays).
///
/// Each aggregate is unwrapped by a breadth-first walk of its contacts, placing every primary
/// at its neighbour's unwrapped position plus the minimum-image contact vector, so an
/// aggregate spanning a periodic face is measured as one piece. Aggregates are ordered by
/// their smallest member index, which makes the result independent of the contact order.
pub fn find_aggregates(
    sim_box: &SimBox,
    positions: &[DVec3],
    radii: &[f64],
    masses: &[f64],
    contacts: &[(usize, usize)],
) -> Vec<Aggregate> {
    let n = positions.len();
    let mut sets = DisjointSets::new(n);
    for &(i, j) in contacts {
        sets.union(i as u32, j as u32);
    }
    // Adjacency in compressed rows.
    let mut deg = vec![0u32; n + 1];
    for &(i, j) in contacts {
        deg[i + 1] += 1;
        deg[j + 1] += 1;
    }
    for k in 0..n {
        deg[k + 1] += deg[k];
    }
    let mut fill = deg.clone();
    let mut adj = vec![0u32; 2 * contacts.len()];
    for &(i, j) in contacts {
        adj[fill[i] as usize] = j as u32;
        fill[i] += 1;
        adj[fill[j] as usize] = i as u32;
        fill[j] += 1;
    }
    // Group members by root, in order of the smallest member.
    let mut group_of_root = vec![u32::MAX; n];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in 0..n {
        let r = sets.find(i as u32) as usize;
        if group_of_root[r] == u32::MAX {
            group_of_root[r] = groups.len() as u32;
            groups.push(Vec::new());
        }
        groups[group_of_root[r] as usize].push(i);
    }
    let mut unwrapped = vec![DVec3::ZERO; n];
    let mut placed = vec![false; n];
    let mut queue = std::collections::VecDeque::new();
    let wrap_tol = 1e-6 * sim_box.lengths().length();
    groups
        .into_iter()
        .map(|members| {
            let root = members[0];
            unwrapped[root] = positions[root];
            placed[root] = true;
            queue.push_back(root);
            let mut wraps = false;
            while let Some(i) = queue.pop_front() {
                for &j in &adj[deg[i] as usize..deg[i + 1] as usize] {
                    let j = j as usize;
                    let at = unwrapped[i] + sim_box.separation(positions[i], positions[j]);
                    if placed[j] {
                        wraps |= (unwrapped[j] - at).length() > wrap_tol;
                    } else {
                        unwrapped[j] = at;
                        placed[j] = true;
                        queue.push_back(j);
                    }
                }
            }
            let pts: Vec<DVec3> = members.iter().map(|&i| unwrapped[i]).collect();
            let ms: Vec<f64> = members.iter().map(|&i| masses[i]).collect();
            let mass: f64 = ms.iter().sum();
            // A lone primary's centre is its own, exactly: Σ m p / Σ m may differ from p by
            // round-off, which gave it an R_g of 1e-20 m and a shape from noise.
            let centre = match pts[..] {
                [p] => p,
                _ => pts.iter().zip(&ms).map(|(&p, &m)| p * m).sum::<DVec3>() / mass,
            };
            let invariants = gyration_invariants(&pts, &ms, centre);
            let diameter = 2.0 * members.iter().map(|&i| radii[i]).sum::<f64>() / members.len() as f64;
            Aggregate {
                shape: classify(members.len(), &invariants, diameter),
                members,
                mass,
                centre: sim_box.wrap(centre),
                radius_of_gyration: invariants.radius_of_gyration(),
                invariants,
                wraps,
            }
        })
        .collect()
}
