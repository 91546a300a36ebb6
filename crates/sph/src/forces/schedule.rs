//! How the rows of the pair sums run, and where they add their sums.
//!
//! The invariants everything here rests on:
//!
//! 1. **The sums depend on the configuration only, never on the thread count.** The layout of
//!    the rows ([`Layout`]) is a function of the pair list and the particle count; each row adds
//!    into the accumulator in one fixed order; the two halves of a split cell add into
//!    accumulators of their own, the second added into the first at the end, first half first.
//! 2. **No particle is written by two threads at once.** Chunks of rows
//!    ([`SphPairs::chunk_start`]) running at the same time lie more than twice the pair list's
//!    reach apart along z, and a pair joins particles closer than the reach: the even chunks
//!    run together, then the odd ones. This is what makes the raw-pointer writes of [`Sums`]
//!    sound; every index they write is bounds-checked.
//! 3. **One cache line per particle.** What a row reads of a particle (`Hot`) and what it adds
//!    to one ([`Acc`]) are one aligned 64-byte line each, so that two threads never write one
//!    line and the lanes load and store whole lines.
//! 4. **Two passes in a vector unit.** Its fluid rows take fluid–fluid and fluid–wall pairs;
//!    the solid rows (fluid–solid pairs, from the solid's side) run in a second pass over the
//!    same layout, so that the fluid pass reads nothing of the solids and a caller may move
//!    them in between ([`rates_fluid_pass`], [`rates_solid_pass`]). The scalar loop takes every
//!    pair in the fluid rows, in one pass.
//!
//! The size thresholds (see `floc_neighbour::parallel`): from PARALLEL_MIN particles the rows
//! run in chunks on the rayon pool; below, from SPLIT_MIN, the rows of a cell with a single z
//! chunk (one too short, or too small, for [`SphPairs::chunk_start`]'s chunks) run in two
//! halves at the same time (with a worker awake, see `floc_neighbour::join_if_awake`).

use floc_core::simd::Unit;
use floc_core::{DVec3, ParticleKind};
use floc_neighbour::parallel::{PARALLEL_MIN, SPLIT_MIN};

#[cfg(target_arch = "x86_64")]
use super::avx2::Avx2;
#[cfg(target_arch = "x86_64")]
use super::avx512::Avx512;
use super::per_particle::PerParticle;
use super::rows::{PairLoop, UnitRows};
use super::scalar::Scalar;
use super::sums::{Acc, Sums};
use super::unit::NearLanes;
use crate::kernel::Kernel;
use crate::pairs::SphPairs;
use crate::params::{SphInput, SphParams};

/// Scratch space of [`compute_rates`], and the viscous moment M (see
/// [`crate::viscous_moment`]) of the configuration it last saw, accumulated in the same pair
/// loop.
#[derive(Clone, Debug, Default)]
pub struct SphScratch {
    per: PerParticle,
    acc: Vec<Acc>,
    /// The second half's accumulator of a split cell (see [`Layout::Halves`]).
    second_acc: Vec<Acc>,
    near: Vec<ChunkScratch>,
    /// M of every particle at the positions of the last [`compute_rates`] call.
    pub moment: Vec<f64>,
    /// Torque of the fluid on every solid of the last call (zero elsewhere, and without
    /// [`SphInput::solid_spin`]), N·m.
    pub torque: Vec<DVec3>,
    /// d|T|/d|ω| of that torque, N·m·s (isotropic part of −∂T/∂ω): the fluid relaxes a
    /// solid's spin with the time I/K, far below the step for micron spheres, so the
    /// integrator must treat it implicitly.
    pub spin_stiffness: Vec<f64>,
}

/// Which unit [`compute_rates`] runs its pair terms in: for kernels of polynomial form,
/// AVX-512 where [`floc_core::simd::avx512_enabled`], else AVX2 where
/// [`floc_core::simd::avx2_enabled`]; the scalar loop otherwise. Every term runs in every
/// unit, and the units agree to round-off (a few ulps of the largest term).
pub(super) fn vector_unit<K: Kernel>(kernel: &K) -> Unit {
    if kernel.derivative_over_r_polynomial().is_none() {
        Unit::Scalar
    } else {
        Unit::of_this_cpu()
    }
}

/// The row chunks of [`compute_rates`] as (first row, end), and whether they run in
/// parallel: those of [`SphPairs::chunk_start`], the even ones at the same time, then the
/// odd ones. The chunks depend on the configuration only, never on the thread count.
pub(super) fn row_chunks(pairs: &SphPairs) -> (Vec<RowChunk>, bool) {
    let bounds: Vec<RowChunk> = pairs
        .chunk_start
        .windows(2)
        .zip(pairs.solid_chunk_start.windows(2))
        .map(|(w, s)| RowChunk {
            fluid: w[0] as usize..w[1] as usize,
            solids: s[0] as usize..s[1] as usize,
        })
        .collect();
    if bounds.len() < 2 {
        let solids = 0..pairs.solid_rows.len();
        return (
            vec![RowChunk {
                fluid: 0..pairs.rows(),
                solids,
            }],
            false,
        );
    }
    (bounds, true)
}

/// The rows one run of [`compute_rates`]' pair sums takes: fluid rows, and (in a vector
/// unit, which takes fluid–solid pairs from the solid side) solid rows of
/// [`SphPairs::solid_rows`].
#[derive(Clone, Debug)]
pub(super) struct RowChunk {
    pub(super) fluid: std::ops::Range<usize>,
    pub(super) solids: std::ops::Range<usize>,
}

/// One row chunk's scratch of the pair loop, on cache lines of its own: the gather writes
/// its count every row, and two chunks' scratch side by side on one line would slow the two
/// halves of a split cell (see [`SPLIT_MIN`]) that run at the same time.
#[derive(Clone, Debug, Default)]
#[repr(align(128))]
pub(super) struct ChunkScratch(pub(super) NearLanes, pub(super) Vec<(u32, f64)>);

/// Sets every element of `v` to `value`, on the rayon pool when `parallel`.
pub(super) fn fill<T: Copy + Send + Sync>(v: &mut [T], value: T, parallel: bool) {
    use rayon::prelude::*;
    if parallel {
        v.par_iter_mut().for_each(|x| *x = value);
    } else {
        v.fill(value);
    }
}

/// Forces (N) and density rates (kg/(m³·s)) of every particle from the SPH pairs `pairs`
/// (sorted from a half list over the same particles, cutoff ≥ the kernel support).
/// Overwrites `force` and `density_rate`. The rows run in the layout of the pairs (chunks
/// along z, two halves, or one run: `Layout`); the sums then depend on the configuration
/// only, never on the thread count.
///
/// In a vector unit ([`rates_in_two_passes`]), the same as [`rates_fluid_pass`] then
/// [`rates_solid_pass`] with nothing moved in between.
pub fn compute_rates<K: Kernel>(
    kernel: &K,
    params: &SphParams,
    input: &SphInput,
    pairs: &SphPairs,
    scratch: &mut SphScratch,
    force: &mut [DVec3],
    density_rate: &mut [f64],
) {
    if rates_in_two_passes(kernel) {
        rates_fluid_pass(kernel, params, input, pairs, scratch);
        rates_solid_pass(
            kernel,
            params,
            input,
            pairs,
            scratch,
            &[],
            (force, density_rate),
            None,
        );
        return;
    }
    let n = input.position.len();
    let parallel = n >= PARALLEL_MIN;
    scratch.per.compute(params, input, parallel);
    let layout = Layout::of(pairs, n, Unit::Scalar);
    zero_sums(scratch, n, parallel, &layout);
    run_layout(
        kernel,
        params,
        input,
        pairs,
        scratch,
        Unit::Scalar,
        &layout,
        ([true, true], false),
    );
    unpack_sums(input.kind, scratch, &layout, force, density_rate, parallel);
}

/// Whether [`compute_rates`] takes its rows in two passes, [`rates_fluid_pass`] then
/// [`rates_solid_pass`]: in a vector unit, whose fluid rows take no solid (see
/// `Isa::SOLID_ROWS`). The fluid pass then reads nothing of the solids, so a caller may
/// move them while it runs.
pub fn rates_in_two_passes<K: Kernel>(kernel: &K) -> bool {
    vector_unit(kernel) != Unit::Scalar
}

/// The first of [`compute_rates`]' two passes (see [`rates_in_two_passes`], which must
/// hold): the per-particle factors of every particle, and the sums of every fluid row
/// (fluid–fluid and fluid–wall pairs) in the layout of the pairs. Reads of the solids
/// nothing but their indices: their position, velocity and density may change before
/// [`rates_solid_pass`].
pub fn rates_fluid_pass<K: Kernel>(
    kernel: &K,
    params: &SphParams,
    input: &SphInput,
    pairs: &SphPairs,
    scratch: &mut SphScratch,
) {
    let n = input.position.len();
    let parallel = n >= PARALLEL_MIN;
    let unit = vector_unit(kernel);
    assert!(unit != Unit::Scalar, "two passes need lanes");
    scratch.per.compute(params, input, parallel);
    let layout = Layout::of(pairs, n, unit);
    zero_sums(scratch, n, parallel, &layout);
    run_layout(
        kernel,
        params,
        input,
        pairs,
        scratch,
        unit,
        &layout,
        ([true, false], false),
    );
}

/// The second of [`compute_rates`]' two passes, after [`rates_fluid_pass`] over the same
/// pairs: the factors of the particles `moved` again (those whose position, velocity or
/// density changed since), the sums of every solid row (fluid–solid pairs, from the solid
/// side) in the same layout, and the outputs. With `input` the particles as they are now,
/// the result equals [`compute_rates`] of them.
///
/// With `solid_density` = Some(out), each solid row also takes its solid's density: the
/// Shepard extrapolation from its fluid neighbours that
/// [`extrapolate_boundary_of`](crate::extrapolate_boundary_of)`(…, Boundary::Solids)` gives, bit for bit (the same gather,
/// the same lane sums), computed from the neighbours the row has gathered anyway rather than
/// in a gather of its own, and written into `out` (by particle; ρ0 for a solid without fluid
/// neighbours). The solids' densities in `input` are then not read. The result equals
/// that extrapolation followed by this pass without it.
#[allow(clippy::too_many_arguments)]
pub fn rates_solid_pass<K: Kernel>(
    kernel: &K,
    params: &SphParams,
    input: &SphInput,
    pairs: &SphPairs,
    scratch: &mut SphScratch,
    moved: &[usize],
    (force, density_rate): (&mut [DVec3], &mut [f64]),
    solid_density: Option<&mut [f64]>,
) {
    let n = input.position.len();
    let unit = vector_unit(kernel);
    assert!(
        scratch.acc.len() == n && scratch.per.hot.len() == n,
        "the fluid pass first"
    );
    assert!(
        solid_density.as_ref().is_none_or(|out| out.len() == n),
        "the solids' densities sized"
    );
    scratch.per.refresh(params, input, moved, solid_density.is_none());
    // Every slot's densities are read below, whichever slots this layout uses.
    for ChunkScratch(_, densities) in &mut scratch.near {
        densities.clear();
    }
    let layout = Layout::of(pairs, n, unit);
    run_layout(
        kernel,
        params,
        input,
        pairs,
        scratch,
        unit,
        &layout,
        ([false, true], solid_density.is_some()),
    );
    if let Some(out) = solid_density {
        for (i, &k) in input.kind.iter().enumerate() {
            if k == ParticleKind::Solid {
                out[i] = params.rest_density;
            }
        }
        for ChunkScratch(_, densities) in &scratch.near {
            for &(s, rho) in densities {
                out[s as usize] = rho;
            }
        }
    }
    unpack_sums(
        input.kind,
        scratch,
        &layout,
        force,
        density_rate,
        n >= PARALLEL_MIN,
    );
}

/// How the rows of [`compute_rates`] run, from the configuration alone.
pub(super) enum Layout {
    /// The chunks of [`SphPairs::chunk_start`], the even ones at the same time, then the
    /// odd ones (see `row_chunks`).
    Chunks(Vec<RowChunk>),
    /// A cell of one chunk from [`SPLIT_MIN`] particles: two halves that run at the same time
    /// (with a worker awake), each adding into an accumulator of its own; the second is
    /// added into the first at the end.
    Halves([RowChunk; 2]),
    /// Every row in one run.
    One(RowChunk),
}

impl Layout {
    pub(super) fn of(pairs: &SphPairs, n: usize, unit: Unit) -> Layout {
        let (mut chunks, in_parallel) = row_chunks(pairs);
        if in_parallel {
            Layout::Chunks(chunks)
        } else if n >= SPLIT_MIN && pairs.rows() >= 2 {
            // The lanes take the solids from their side, half the solid rows in each half.
            let mid = pairs.balanced_split(unit == Unit::Scalar);
            let solid_mid = pairs.solid_rows.len() / 2;
            Layout::Halves([
                RowChunk {
                    fluid: 0..mid,
                    solids: 0..solid_mid,
                },
                RowChunk {
                    fluid: mid..pairs.rows(),
                    solids: solid_mid..pairs.solid_rows.len(),
                },
            ])
        } else {
            Layout::One(chunks.remove(0))
        }
    }
}

/// The fluid rows and/or the solid rows (`which`, see `run_rows`) of the layout.
#[allow(clippy::too_many_arguments)]
pub(super) fn run_layout<K: Kernel>(
    kernel: &K,
    params: &SphParams,
    input: &SphInput,
    pairs: &SphPairs,
    scratch: &mut SphScratch,
    unit: Unit,
    layout: &Layout,
    (which, solid_density): ([bool; 2], bool),
) {
    let n = input.position.len();
    let SphScratch {
        per,
        acc,
        second_acc,
        near,
        ..
    } = scratch;
    let lp = PairLoop {
        kernel,
        params,
        input,
        pairs,
        per,
        solid_density: solid_density.then(|| {
            kernel
                .value_polynomial()
                .expect("the lanes run polynomial kernels only")
        }),
    };
    let sums = Sums {
        n,
        acc: acc.as_mut_ptr(),
    };
    near.resize_with(near.len().max(2), Default::default);
    match layout {
        Layout::Chunks(chunks) => {
            near.resize_with(near.len().max(chunks.len()), Default::default);
            run_by_parity(chunks, near, |(rows, ChunkScratch(near, densities))| {
                run_rows(&lp, unit, rows, &sums, (near, densities), which)
            });
        }
        Layout::Halves(halves) => {
            assert_eq!(second_acc.len(), n, "the second half's sums are sized");
            let second = Sums {
                n,
                acc: second_acc.as_mut_ptr(),
            };
            let [ChunkScratch(near_0, dens_0), ChunkScratch(near_1, dens_1)] = &mut near[..2] else {
                unreachable!("two scratch slots were made above")
            };
            floc_neighbour::join_if_awake(
                || run_rows(&lp, unit, &halves[0], &sums, (near_0, dens_0), which),
                || run_rows(&lp, unit, &halves[1], &second, (near_1, dens_1), which),
            );
        }
        Layout::One(rows) => {
            let ChunkScratch(near, densities) = &mut near[0];
            run_rows(&lp, unit, rows, &sums, (near, densities), which);
        }
    }
}

/// The rows of one chunk in `unit`: its fluid rows if `which[0]`, its solid rows (a unit
/// with `Isa::SOLID_ROWS`, whose fluid rows leave the fluid–solid pairs to them) if
/// `which[1]`.
fn run_rows<K: Kernel>(
    lp: &PairLoop<K>,
    unit: Unit,
    rows: &RowChunk,
    sums: &Sums,
    scratch: (&mut NearLanes, &mut Vec<(u32, f64)>),
    which: [bool; 2],
) {
    /// The rows in the unit `I`.
    ///
    /// # Safety
    /// The CPU must have `I`'s unit; `sums` as for [`Sums`].
    unsafe fn run<K: Kernel, I: UnitRows>(
        lp: &PairLoop<K>,
        rows: &RowChunk,
        sums: &Sums,
        (near, densities): (&mut NearLanes, &mut Vec<(u32, f64)>),
        [fluid, solid]: [bool; 2],
    ) {
        // SAFETY: the caller's contract; the layout's chunks running at the same time write
        // no particle in common (see `Sums`).
        unsafe {
            if fluid {
                I::fluid_rows(lp, rows.fluid.clone(), sums, near);
            }
            if solid && I::SOLID_ROWS {
                I::solid_rows(lp, rows.solids.clone(), sums, near, densities);
            }
        }
    }
    // SAFETY: `vector_unit` found the unit on this CPU.
    unsafe {
        match unit {
            #[cfg(target_arch = "x86_64")]
            Unit::Avx512 => run::<K, Avx512>(lp, rows, sums, scratch, which),
            #[cfg(target_arch = "x86_64")]
            Unit::Avx2 => run::<K, Avx2>(lp, rows, sums, scratch, which),
            _ => run::<K, Scalar>(lp, rows, sums, scratch, which),
        }
    }
}

/// Runs `run` on every chunk with its scratch: the even chunks at the same time, then the
/// odd ones (see `row_chunks`).
fn run_by_parity(
    chunks: &[RowChunk],
    near: &mut [ChunkScratch],
    run: impl Fn((&RowChunk, &mut ChunkScratch)) + Sync,
) {
    use rayon::prelude::*;
    for parity in 0..2 {
        chunks
            .par_iter()
            .zip(near.par_iter_mut())
            .enumerate()
            .filter(|(k, _)| k % 2 == parity)
            .for_each(|(_, c)| run(c));
    }
}

/// Sizes the accumulators and outputs of `scratch` for `n` particles, the accumulators
/// (the second half's too, in [`Layout::Halves`]) zero.
pub(super) fn zero_sums(scratch: &mut SphScratch, n: usize, parallel: bool, layout: &Layout) {
    scratch.acc.resize(n, Acc::default());
    scratch.moment.resize(n, 0.0);
    scratch.torque.resize(n, DVec3::ZERO);
    scratch.spin_stiffness.resize(n, 0.0);
    fill(&mut scratch.acc, Acc::default(), parallel);
    if let Layout::Halves(_) = layout {
        scratch.second_acc.clear();
        scratch.second_acc.resize(n, Acc::default());
    }
}

/// Out of the packed sums (the second half's added first, in [`Layout::Halves`]).
/// Particles without a moment of their own (boundary particles, isolated fluid) get 1;
/// solids have their spin stiffness in its place.
pub(super) fn unpack_sums(
    kind: &[ParticleKind],
    scratch: &mut SphScratch,
    layout: &Layout,
    force: &mut [DVec3],
    density_rate: &mut [f64],
    parallel: bool,
) {
    use rayon::prelude::*;
    if let Layout::Halves(_) = layout {
        for (a, b) in scratch.acc.iter_mut().zip(scratch.second_acc.iter()) {
            a.force += b.force;
            a.density_rate += b.density_rate;
            a.moment += b.moment;
            a.torque += b.torque;
        }
    }
    let n = scratch.acc.len();
    let (force, density_rate) = (&mut force[..n], &mut density_rate[..n]);
    let (acc, moment, torque, stiffness) = (
        &scratch.acc,
        &mut scratch.moment,
        &mut scratch.torque,
        &mut scratch.spin_stiffness,
    );
    let unpack = |(a, k, f, d, m, t, st): (
        &Acc,
        &ParticleKind,
        &mut DVec3,
        &mut f64,
        &mut f64,
        &mut DVec3,
        &mut f64,
    )| {
        *f = a.force;
        *d = a.density_rate;
        *m = if *k != ParticleKind::Fluid || a.moment <= 0.0 {
            1.0
        } else {
            a.moment
        };
        *t = a.torque;
        *st = if *k == ParticleKind::Solid { a.moment } else { 0.0 };
    };
    if parallel {
        (
            acc.par_iter(),
            kind.par_iter(),
            force.par_iter_mut(),
            density_rate.par_iter_mut(),
            moment.par_iter_mut(),
            torque.par_iter_mut(),
            stiffness.par_iter_mut(),
        )
            .into_par_iter()
            .for_each(unpack);
    } else {
        for i in 0..n {
            unpack((
                &acc[i],
                &kind[i],
                &mut force[i],
                &mut density_rate[i],
                &mut moment[i],
                &mut torque[i],
                &mut stiffness[i],
            ));
        }
    }
}

#[cfg(test)]
mod tests;
