//! The sums over SPH pairs beside the rates: summation density, the Shepard extrapolations of
//! the fluid's density and velocity to the boundary particles (walls, solids), and the Morris
//! normalisation M (see [`crate::terms::morris_viscosity`]). In a vector unit the boundary
//! rows gather and sum in its lanes (`rows::shepard_density`, `shepard_velocity`); the scalar
//! fold keeps the order of products it has always had.

use floc_core::simd::Unit;
use floc_core::{DVec3, ParticleKind};
use floc_neighbour::parallel::{PARALLEL_MIN, SPLIT_MIN};

#[cfg(target_arch = "x86_64")]
use super::avx2::Avx2;
#[cfg(target_arch = "x86_64")]
use super::avx512::Avx512;
use super::rows::UnitRows;
use super::scalar::Scalar;
use super::unit::{Isa, NearLanes};
use crate::kernel::Kernel;
use crate::pairs::SphPairs;
use crate::params::SphInput;
use crate::terms::EPSILON;

/// For every SPH pair (fluid f, other j) within the support, in row order, calls
/// g(f, j, r) — fluid–fluid pairs if `fluid`, fluid–wall if `walls`, fluid–solid if `solids`.
fn for_near_pairs(
    input: &SphInput,
    pairs: &SphPairs,
    h: f64,
    [fluid, walls, solids]: [bool; 3],
    mut g: impl FnMut(usize, usize, f64),
) {
    let h2 = h * h;
    let mut near = NearLanes::default();
    for row in 0..pairs.rows() {
        let f = pairs.row_particle[row] as usize;
        for (on, runs) in [
            (fluid, &pairs.fluid),
            (walls, &pairs.walls),
            (solids, &pairs.solids),
        ] {
            if !on {
                continue;
            }
            // SAFETY: the scalar loop runs on every CPU.
            let k =
                unsafe { Scalar::find_near(&mut near, input.sim_box, h2, input.position, f, runs.of(row)) };
            for (&j, &r2) in near.j[..k].iter().zip(&near.r2[..k]) {
                g(f, j as usize, r2.sqrt());
            }
        }
    }
}

/// Summation density ρ_i = m_i W(0) + Σ_j m_j W_ij over the pairs with at least one fluid
/// particle, for every particle.
pub fn summation_density<K: Kernel>(kernel: &K, input: &SphInput, pairs: &SphPairs, out: &mut [f64]) {
    let w0 = kernel.value(0.0);
    for (i, o) in out.iter_mut().enumerate().take(input.position.len()) {
        *o = input.mass[i] * w0;
    }
    for_near_pairs(input, pairs, kernel.support(), [true; 3], |i, j, r| {
        let w = kernel.value(r);
        out[i] += input.mass[j] * w;
        out[j] += input.mass[i] * w;
    });
}

/// For every boundary row in `rows` whose particle passes `keep`, the kernel-weighted sum
/// `term(f, W_bf)` from `zero` over its fluid neighbours f within the support, as (b, sum). A
/// gather per boundary particle: rows are independent, large systems run them on the rayon
/// pool, and the result does not depend on the thread count.
///
/// In a wide unit `I` (and with a kernel of polynomial form) the neighbours are found and
/// summed in its lanes by `lanes_sum(form, near, padded)`, the same sums to round-off; the
/// unit of width one keeps the scalar fold, in its order of products and the kernel's own W.
///
/// # Safety
/// The CPU must have `I`'s unit.
unsafe fn gather_on_boundary<K: Kernel, I: Isa, T: Send + Sync + Copy + std::ops::Add<Output = T>>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    rows: std::ops::Range<usize>,
    keep: impl Fn(ParticleKind) -> bool + Sync,
    (zero, term, lanes_sum): (
        T,
        impl Fn(usize, f64) -> T + Sync,
        impl Fn((f64, f64, f64, u32), &NearLanes, usize) -> T + Sync,
    ),
) -> Vec<(usize, T)> {
    use rayon::prelude::*;
    let h2 = kernel.support().powi(2);
    let form = kernel.value_polynomial().filter(|_| I::LANES > 1);
    let row = |near: &mut NearLanes, r: usize| -> Option<(usize, T)> {
        let b = pairs.boundary_particle[r] as usize;
        if !keep(input.kind[b]) {
            return None;
        }
        let (sb, x, js) = (input.sim_box, input.position, pairs.boundary_fluid.of(r));
        if let Some(form) = form {
            // SAFETY: the caller's contract.
            let padded = unsafe { I::find_near(near, sb, h2, x, b, js) };
            return Some((b, lanes_sum(form, near, padded)));
        }
        // SAFETY: the scalar loop runs on every CPU.
        let k = unsafe { Scalar::find_near(near, sb, h2, x, b, js) };
        let sum = (near.j[..k].iter().zip(&near.r2[..k])).fold(zero, |acc, (&j, &r2)| {
            acc + term(j as usize, kernel.value(r2.sqrt()))
        });
        Some((b, sum))
    };
    if input.position.len() < PARALLEL_MIN {
        let mut scratch = Default::default();
        rows.filter_map(|r| row(&mut scratch, r)).collect()
    } else {
        // An indexed collect: each thread writes its rows in place (a flattened collect
        // measured no faster on two threads than on one).
        let mut out = Vec::new();
        rows.into_par_iter()
            .map_init(Default::default, row)
            .collect_into_vec(&mut out);
        out.into_iter().flatten().collect()
    }
}

/// Shepard extrapolation of the fluid density to the boundary particles (walls and solids):
/// ρ_b = Σ_f m_f W_bf / Σ_f (m_f/ρ_f) W_bf, or ρ0 without fluid neighbours. Fluid densities
/// in `density` are left as they are.
///
/// `walls` says whether wall particles are set too; solids always are.
pub fn extrapolate_boundary_density<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    rest_density: f64,
    walls: bool,
    density: &mut [f64],
) {
    extrapolate_boundary(kernel, input, pairs, Some((rest_density, walls, density)), None);
}

/// Which boundary particles an extrapolation sets (see [`extrapolate_boundary_of`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// Walls and solids.
    All,
    /// Walls only.
    Walls,
    /// Solids only.
    Solids,
}

impl Boundary {
    /// Whether particles of kind `k` are among these.
    fn holds(self, k: ParticleKind) -> bool {
        match self {
            Boundary::All => k != ParticleKind::Fluid,
            Boundary::Walls => k == ParticleKind::Wall,
            Boundary::Solids => k == ParticleKind::Solid,
        }
    }
}

/// Whether a boundary particle of kind `k` has its density extrapolated (`walls`: walls too).
fn density_extrapolated(k: ParticleKind, walls: bool) -> bool {
    match k {
        ParticleKind::Fluid => false,
        ParticleKind::Wall => walls,
        ParticleKind::Solid => true,
    }
}

/// The Shepard sums (Σ m_f W_bf, Σ (m_f/ρ_f) W_bf) of [`extrapolate_boundary_density`] over
/// boundary rows `rows`, in unit `I`.
///
/// # Safety
/// The CPU must have `I`'s unit.
unsafe fn density_sums<K: Kernel, I: UnitRows>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    (walls, of): (bool, Boundary),
    rows: std::ops::Range<usize>,
) -> Vec<(usize, glam::DVec2)> {
    let (m, rho) = (input.mass, input.density);
    let set = |k| density_extrapolated(k, walls) && of.holds(k);
    // SAFETY (both): the caller's contract.
    let lanes_sum =
        |form, near: &NearLanes, padded| unsafe { I::shepard_density(form, m, rho, near, padded) };
    let term = |f: usize, w: f64| glam::DVec2::new(m[f] * w, m[f] / rho[f] * w);
    unsafe {
        gather_on_boundary::<K, I, _>(
            kernel,
            input,
            pairs,
            rows,
            set,
            (glam::DVec2::ZERO, term, lanes_sum),
        )
    }
}

/// The sums (Σ v_f W_wf, Σ W_wf) of [`extrapolate_wall_velocity`] over boundary rows `rows`,
/// in unit `I`.
///
/// # Safety
/// The CPU must have `I`'s unit.
unsafe fn wall_velocity_sums<K: Kernel, I: UnitRows>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    rows: std::ops::Range<usize>,
) -> Vec<(usize, glam::DVec4)> {
    let v = input.velocity;
    let is_wall = |k| k == ParticleKind::Wall;
    // SAFETY (both): the caller's contract.
    let lanes_sum = |form, near: &NearLanes, padded| unsafe { I::shepard_velocity(form, v, near, padded) };
    let term = |f: usize, w: f64| (v[f] * w).extend(w);
    let sum = (glam::DVec4::ZERO, term, lanes_sum);
    unsafe { gather_on_boundary::<K, I, _>(kernel, input, pairs, rows, is_wall, sum) }
}

/// The boundary extrapolations of one evaluation, either or both: `density` = (ρ0, walls
/// too, densities) as [`extrapolate_boundary_density`], `wall_velocity` as
/// [`extrapolate_wall_velocity`]; the same results as those two one after the other.
///
/// With the density, from [`SPLIT_MIN`] particles, with a worker awake (see
/// [`floc_neighbour::parallel`]), they run on two threads: one takes the density rows up to
/// where its listed fluid neighbours are half of both extrapolations', the other the rest and
/// the walls' velocity (the density rows, the solids' among them, cost more than the walls'
/// velocity).
pub fn extrapolate_boundary<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    density: Option<(f64, bool, &mut [f64])>,
    wall_velocity: Option<&mut Vec<DVec3>>,
) {
    extrapolate_boundary_of(kernel, input, pairs, density, wall_velocity, Boundary::All);
}

/// [`extrapolate_boundary`] of the boundary particles `of` alone (the wall velocity needs
/// walls among them): the others' densities and velocities are left as they are (the
/// velocity output as `input.velocity` there). Rows are independent, so
/// [`Boundary::Walls`] then [`Boundary::Solids`] sets what [`Boundary::All`] sets, the same.
pub fn extrapolate_boundary_of<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    density: Option<(f64, bool, &mut [f64])>,
    wall_velocity: Option<&mut Vec<DVec3>>,
    of: Boundary,
) {
    assert!(
        wall_velocity.is_none() || of != Boundary::Solids,
        "the wall velocity of solids alone"
    );
    extrapolate_boundary_lanes(
        kernel,
        input,
        pairs,
        density,
        wall_velocity,
        of,
        Unit::of_this_cpu(),
    );
}

/// [`extrapolate_boundary`], in the lanes of `unit` (which the CPU must have).
pub(super) fn extrapolate_boundary_lanes<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    density: Option<(f64, bool, &mut [f64])>,
    wall_velocity: Option<&mut Vec<DVec3>>,
    of: Boundary,
    unit: Unit,
) {
    let (v, of) = (wall_velocity, of);
    // SAFETY: the caller's unit is this CPU's.
    unsafe {
        match unit {
            #[cfg(target_arch = "x86_64")]
            Unit::Avx512 => extrapolate_in::<K, Avx512>(kernel, input, pairs, density, v, of),
            #[cfg(target_arch = "x86_64")]
            Unit::Avx2 => extrapolate_in::<K, Avx2>(kernel, input, pairs, density, v, of),
            _ => extrapolate_in::<K, Scalar>(kernel, input, pairs, density, v, of),
        }
    }
}

/// [`extrapolate_boundary_of`] in unit `I`.
///
/// # Safety
/// The CPU must have `I`'s unit.
unsafe fn extrapolate_in<K: Kernel, I: UnitRows>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    density: Option<(f64, bool, &mut [f64])>,
    wall_velocity: Option<&mut Vec<DVec3>>,
    of: Boundary,
) {
    let rows = pairs.boundary_rows();
    let walls = density.as_ref().is_some_and(|d| d.1);
    let (mut rho_sums, mut v_sums) = (Vec::new(), Vec::new());
    let (with_density, with_velocity) = (density.is_some(), wall_velocity.is_some());
    if with_density && input.position.len() >= SPLIT_MIN && floc_neighbour::pool_awake() {
        // Listed fluid neighbours of each row, as the cost of its gather.
        let cost = |r: usize| pairs.boundary_fluid.of(r).len();
        let kind = |r: usize| input.kind[pairs.boundary_particle[r] as usize];
        let rho_cost: Vec<usize> = (0..rows)
            .map(|r| {
                if density_extrapolated(kind(r), walls) && of.holds(kind(r)) {
                    cost(r)
                } else {
                    0
                }
            })
            .collect();
        let v_cost: usize = (0..rows)
            .filter(|&r| with_velocity && kind(r) == ParticleKind::Wall)
            .map(cost)
            .sum();
        let half = (rho_cost.iter().sum::<usize>() + v_cost) / 2;
        let mut split = 0;
        let mut first = 0;
        while split < rows && first + rho_cost[split] <= half {
            first += rho_cost[split];
            split += 1;
        }
        let mut rest = Vec::new();
        // SAFETY (each): the caller's contract.
        rayon::join(
            || rho_sums = unsafe { density_sums::<K, I>(kernel, input, pairs, (walls, of), 0..split) },
            || unsafe {
                rest = density_sums::<K, I>(kernel, input, pairs, (walls, of), split..rows);
                if with_velocity {
                    v_sums = wall_velocity_sums::<K, I>(kernel, input, pairs, 0..rows);
                }
            },
        );
        rho_sums.append(&mut rest);
    } else {
        // SAFETY (each): the caller's contract.
        if with_density {
            rho_sums = unsafe { density_sums::<K, I>(kernel, input, pairs, (walls, of), 0..rows) };
        }
        if with_velocity {
            v_sums = unsafe { wall_velocity_sums::<K, I>(kernel, input, pairs, 0..rows) };
        }
    }
    if let Some((rest_density, walls, density)) = density {
        for (i, &k) in input.kind.iter().enumerate() {
            if density_extrapolated(k, walls) && of.holds(k) {
                density[i] = rest_density;
            }
        }
        for (b, s) in rho_sums {
            if s.y > 0.0 {
                density[b] = s.x / s.y;
            }
        }
    }
    if let Some(out) = wall_velocity {
        let v = input.velocity;
        out.clear();
        out.extend_from_slice(v);
        for (b, s) in v_sums {
            if s.w > 0.0 {
                out[b] = 2.0 * v[b] - s.truncate() / s.w;
            }
        }
    }
}

/// No-slip wall velocity for the viscous term (Adami, Hu & Adams 2012): for every wall
/// particle w, 2 v_w − ṽ_w with ṽ_w = Σ_f v_f W_wf / Σ_f W_wf the Shepard average of the
/// neighbouring fluid (its own velocity when it has none); other particles keep `velocity`.
pub fn extrapolate_wall_velocity<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    out: &mut Vec<DVec3>,
) {
    extrapolate_boundary(kernel, input, pairs, None, Some(out));
}

/// Normalisation of the Morris viscous term: for every fluid particle,
///
/// ```text
/// M_i = −(1/3) Σ_j (m_j/ρ_j) (r_ij · ∇_i W_ij) r_ij² / (r_ij² + ε h²)
/// ```
///
/// over all its neighbours (fluid, wall, solid); 1 for other particles. The continuum value
/// is 1 − O(ε); on a lattice with h/Δx = 2.34 (the reference) the plain Morris sum gives only
/// 0.93 of the true Laplacian (lattice sum and ε h² regularisation), so the effective
/// viscosity would be 7 % low. Dividing each pair's viscous force by the mean M of its fluid
/// particles makes the discrete Laplacian exact for quadratic fields on any lattice and
/// keeps the pair forces equal and opposite.
pub fn viscous_moment<K: Kernel>(kernel: &K, input: &SphInput, pairs: &SphPairs, out: &mut Vec<f64>) {
    let n = input.position.len();
    out.clear();
    out.resize(n, 0.0);
    let h = kernel.support();
    let eps_h2 = EPSILON * h * h;
    for_near_pairs(input, pairs, h, [true; 3], |f, j, r| {
        let r2 = r * r;
        let t = -(r2 * kernel.derivative_over_r(r)) * r2 / (r2 + eps_h2) / 3.0;
        out[f] += input.mass[j] / input.density[j] * t;
        if input.kind[j] == ParticleKind::Fluid {
            out[j] += input.mass[f] / input.density[f] * t;
        }
    });
    for i in 0..n {
        if input.kind[i] != ParticleKind::Fluid || out[i] <= 0.0 {
            out[i] = 1.0;
        }
    }
}

#[cfg(test)]
mod tests;
