//! SPH pair sums (model §3): continuity density rate, pressure force with Monaghan
//! artificial viscosity, Morris laminar viscosity; summation density and Shepard-extrapolated
//! boundary density as options.
//!
//! With r_ij = x_i − x_j, v_ij = v_i − v_j and ∇_i W_ij = (dW/dr) r_ij/|r_ij|:
//!
//! ```text
//! dρ_i/dt = Σ_j m_j v_ij · ∇_i W_ij
//! F_i     = − Σ_j m_i m_j (p_i/ρ_i² + p_j/ρ_j² + Π_ij) ∇_i W_ij
//!           + Σ_j m_i m_j (μ_i + μ_j)/(ρ_i ρ_j) · (r_ij · ∇_i W_ij)/(r_ij² + ε h²) · v_ij
//! Π_ij    = − β h (c_i + c_j)/(ρ_i + ρ_j) · (v_ij · r_ij)/(r_ij² + ε h²)   if v_ij · r_ij < 0, else 0
//! D_i     = δ (h/2) c0 Σ_fluid j 2 (ρ_j − ρ_i) (−r_ij · ∇_i W_ij)/(r_ij² + ε h²) · m_j/ρ_j   (added to dρ_i/dt)
//! ```
//!
//! D is the density diffusion of δ-SPH (Molteni & Colagrossi 2009, δ = 0.1 by default, h/2 the
//! smoothing length of that paper for the support h of floc's kernels): without it the continuity
//! density of a fluid particle is tied to nothing but its own history, and in the sheared cell
//! with large aggregates single particles near a wall drift to 0.5 ρ0 (measured: the
//! reference cell stopped at t = 0.17 s, step 57 703). It conserves mass pair by pair (the
//! term for j is the negative of the term for i, weighted by the other's volume) and vanishes
//! for a uniform density, so the verification flows are untouched.
//!
//! Every pair force is added to i and subtracted from j, so momentum is conserved pair by pair.
//! Pairs interact only when at least one of them is fluid: wall–wall, wall–solid and
//! solid–solid pairs have no SPH interaction (solids meet through DEM only, model §5).

use floc_core::simd::Unit;
use floc_core::{DVec3, ParticleKind, SimBox};

// The size thresholds of the sums (see `floc_neighbour::parallel`): from PARALLEL_MIN
// particles [`compute_rates`] runs its rows in chunks on the rayon pool; below, from
// SPLIT_MIN, it splits the rows of a cell with a single z chunk (one too short, or too small,
// for [`SphPairs::chunk_start`]'s chunks) into two halves, each adding into an accumulator
// of its own, then added first half first.
use floc_neighbour::parallel::{PARALLEL_MIN, SPLIT_MIN};

use crate::eos::{tait_pressure, tait_sound_speed};
use crate::kernel::Kernel;
use crate::pairs::SphPairs;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

/// Regularisation ε of the 1/r² terms (model §3).
pub const EPSILON: f64 = 0.01;

/// Fluid properties and SPH options entering the pair sums.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphParams {
    /// Rest density ρ0, kg/m³.
    pub rest_density: f64,
    /// Reference sound speed c0, m/s.
    pub sound_speed: f64,
    /// Dynamic viscosity μ of the Morris term, Pa·s (0 = off).
    pub viscosity: f64,
    /// Artificial-viscosity factor β (0 = off).
    pub beta: f64,
    /// Density diffusion δ (Molteni & Colagrossi 2009; 0 = off), fluid–fluid pairs only.
    pub density_diffusion: f64,
    /// Short-range fluid–solid repulsion (off = `None`).
    pub repulsion: Option<SolidRepulsion>,
}

/// A short-range repulsion between a fluid particle f and a solid s: a linear spring that
/// keeps fluid particle centres out of the solid's sphere,
///
/// ```text
/// F_f = k (r0 − r) r_fs / r   for 0 < r < r0, else 0;   F_s = −F_f
/// ```
///
/// with r_fs = x_f − x_s, r0 (m) the solid's radius and k (N/m) its stiffness. Central, so it
/// exerts no torque; the pair forces are equal and opposite, so momentum stays conserved.
/// Linear on purpose: a Lennard-Jones-like law (Monaghan 1994) stiffens without bound as a
/// fluid particle closes in, and the primaries, lighter than a fluid particle, cannot
/// integrate that at the SPH step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolidRepulsion {
    /// Stiffness k, N/m.
    pub stiffness: f64,
    /// Range r0, m.
    pub range: f64,
}

impl SolidRepulsion {
    /// The force on a fluid particle at `d` = x_f − x_s (m) from a solid, `r2` = |d|² (m²), N.
    #[inline(always)]
    pub fn force(&self, d: DVec3, r2: f64) -> DVec3 {
        if r2 >= self.range * self.range || r2 <= 0.0 {
            return DVec3::ZERO;
        }
        let r = r2.sqrt();
        d * (self.stiffness * (self.range - r) / r)
    }
}

/// Read-only particle data the sums need (slices of the particle store).
#[derive(Clone, Copy)]
pub struct SphInput<'a> {
    /// Box (minimum image).
    pub sim_box: &'a SimBox,
    /// Particle kinds.
    pub kind: &'a [ParticleKind],
    /// Positions, m (wrapped).
    pub position: &'a [DVec3],
    /// Velocities entering the sums, m/s (fluid: the SPH estimate; walls: the wall velocity;
    /// solids: their DEM velocity).
    pub velocity: &'a [DVec3],
    /// Velocities in the viscous term, m/s (the same as `velocity`, except for walls with an
    /// extrapolated no-slip velocity, see [`extrapolate_wall_velocity`]).
    pub viscous_velocity: &'a [DVec3],
    /// Per-particle normalisation of the Morris term (see [`viscous_moment`]); `None` = the
    /// plain Morris form.
    pub viscous_moment: Option<&'a [f64]>,
    /// Radii and angular velocities of the particles, for the no-slip of rotating solids:
    /// in a fluid–solid pair the viscous term sees the solid's rigid-body velocity at the
    /// fluid particle, v_s + ω_s × (x_f − x_s), and the solid feels the torque R_s r̂ × F of
    /// the pair force acting on its surface. `None`: solids are non-rotating points.
    pub solid_spin: Option<(&'a [f64], &'a [DVec3])>,
    /// Masses, kg.
    pub mass: &'a [f64],
    /// Densities, kg/m³.
    pub density: &'a [f64],
}

impl<'a> SphInput<'a> {
    /// The plain input: the same velocity everywhere, no viscous normalisation, no spin.
    pub fn plain(
        sim_box: &'a SimBox,
        kind: &'a [ParticleKind],
        position: &'a [DVec3],
        velocity: &'a [DVec3],
        mass: &'a [f64],
        density: &'a [f64],
    ) -> Self {
        SphInput {
            sim_box,
            kind,
            position,
            velocity,
            viscous_velocity: velocity,
            viscous_moment: None,
            solid_spin: None,
            mass,
            density,
        }
    }
}

/// What the pair loops read of a particle, computed once per evaluation and packed in one
/// cache line: a pair then touches two lines of its neighbour (this and its position)
/// instead of one per array.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Hot {
    /// Velocity entering the sums, m/s.
    velocity: DVec3,
    /// Mass m, kg.
    mass: f64,
    /// p/ρ², Pa·m⁶/kg².
    p_over_rho2: f64,
    /// Volume m/ρ, m³.
    volume: f64,
    /// Density ρ, kg/m³.
    density: f64,
    /// Morris normalisation M (see [`viscous_moment`]); 1 without it.
    viscous_moment: f64,
}

/// Per-particle factors of the pair terms, computed once per evaluation: [`Hot`], and the
/// local sound speed (only with artificial viscosity).
#[derive(Clone, Debug, Default)]
struct PerParticle {
    hot: Vec<Hot>,
    sound: Vec<f64>,
    /// Positions padded for the vector gathers (empty without them).
    #[cfg(target_arch = "x86_64")]
    position: Vec<avx512::PaddedPosition>,
}

impl PerParticle {
    /// `vector`: whether vector lanes (AVX-512 or AVX2) will read the padded positions.
    fn compute(&mut self, params: &SphParams, input: &SphInput, parallel: bool, vector: bool) {
        use rayon::prelude::*;
        let (mass, density) = (input.mass, input.density);
        let n = mass.len();
        self.hot.resize(n, Hot::default());
        self.sound.resize(if params.beta > 0.0 { n } else { 0 }, 0.0);
        let one = |(i, h): (usize, &mut Hot)| *h = Hot::of(params, input, i);
        if parallel {
            self.hot.par_iter_mut().enumerate().for_each(one);
        } else {
            self.hot.iter_mut().enumerate().for_each(one);
        }
        for (c, &rho) in self.sound.iter_mut().zip(density) {
            *c = tait_sound_speed(rho, params.rest_density, params.sound_speed);
        }
        #[cfg(target_arch = "x86_64")]
        {
            self.position.clear();
            if vector {
                let pad = |x: &DVec3| avx512::PaddedPosition([x.x, x.y, x.z, 0.0]);
                if parallel {
                    input
                        .position
                        .par_iter()
                        .map(pad)
                        .collect_into_vec(&mut self.position);
                } else {
                    self.position.extend(input.position.iter().map(pad));
                }
            }
        }
    }

    /// Computes the factors of the particles `moved` again, from `input` (which gives them
    /// new positions, velocities or densities since [`compute`](Self::compute)); the
    /// [`Hot`] lines of solids only if `solid_lines` (a solid pass that extrapolates its
    /// solids' densities makes each solid's own line in its row, and no other row reads it).
    fn refresh(&mut self, params: &SphParams, input: &SphInput, moved: &[usize], solid_lines: bool) {
        for &i in moved {
            if solid_lines || input.kind[i] != ParticleKind::Solid {
                self.hot[i] = Hot::of(params, input, i);
            }
            if let Some(c) = self.sound.get_mut(i) {
                *c = tait_sound_speed(input.density[i], params.rest_density, params.sound_speed);
            }
            #[cfg(target_arch = "x86_64")]
            if let Some(x) = self.position.get_mut(i) {
                let p = input.position[i];
                *x = avx512::PaddedPosition([p.x, p.y, p.z, 0.0]);
            }
        }
    }
}

impl Hot {
    /// The factors of particle `i`.
    #[inline]
    fn of(params: &SphParams, input: &SphInput, i: usize) -> Hot {
        Hot::with_density(params, input, i, input.density[i])
    }

    /// The factors of particle `i` at density `rho` (kg/m³) rather than its input density.
    #[inline]
    fn with_density(params: &SphParams, input: &SphInput, i: usize, rho: f64) -> Hot {
        let p = tait_pressure(rho, params.rest_density, params.sound_speed);
        let inv = 1.0 / rho;
        Hot {
            velocity: input.velocity[i],
            mass: input.mass[i],
            p_over_rho2: p * inv * inv,
            volume: input.mass[i] * inv,
            density: rho,
            viscous_moment: input.viscous_moment.map_or(1.0, |m| m[i]),
        }
    }
}

/// What the pair loops add into a particle, in one cache line of its own: two threads then
/// never write one line (the solids' torques in arrays of their own, whose lines
/// neighbouring solids share, made two threads slower than one).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Acc {
    /// Force, N.
    force: DVec3,
    /// Density rate, kg/(m³·s).
    density_rate: f64,
    /// A fluid particle's viscous moment M; a solid's spin stiffness d|T|/d|ω| (N·m·s),
    /// since a solid has no M of its own.
    moment: f64,
    /// Torque of the fluid on a solid, N·m.
    torque: DVec3,
}

/// Where the pair loops add their sums: the output arrays, written through raw pointers so
/// that chunks of rows can add into them from several threads at once.
///
/// Safety rests on how the rows are chunked ([`SphPairs::chunk_start`]): the chunks running
/// at the same time lie more than twice the pair list's reach apart along z, and a pair
/// joins particles closer than the reach, so no particle is written by two of them. The two
/// halves of a split cell (see [`SPLIT_MIN`]) write accumulators of their own. Every
/// index is bounds-checked.
struct Sums {
    n: usize,
    acc: *mut Acc,
}

// The pointers are only written through at indices no other thread writes (see `Sums`).
unsafe impl Sync for Sums {}

impl Sums {
    #[inline(always)]
    fn add(&self, i: usize, f: DVec3, density_rate: f64, moment: f64) {
        assert!(i < self.n);
        // SAFETY: in bounds, and no other thread writes particle i (see `Sums`).
        let a = unsafe { &mut *self.acc.add(i) };
        a.force += f;
        a.density_rate += density_rate;
        a.moment += moment;
    }

    #[inline(always)]
    fn add_spin(&self, i: usize, torque: DVec3, stiffness: f64) {
        assert!(i < self.n);
        // SAFETY: as in `add`.
        let a = unsafe { &mut *self.acc.add(i) };
        a.torque += torque;
        a.moment += stiffness;
    }
}

/// The row chunks of [`compute_rates`] as (first row, end), and whether they run in
/// parallel: those of [`SphPairs::chunk_start`], the even ones at the same time, then the
/// odd ones. The chunks depend on the configuration only, never on the thread count.
fn row_chunks(pairs: &SphPairs) -> (Vec<RowChunk>, bool) {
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

/// The rows one run of [`compute_rates`]' pair sums takes: fluid rows, and (in the AVX-512
/// lanes, which take fluid–solid pairs from the solid side) solid rows of
/// [`SphPairs::solid_rows`].
#[derive(Clone, Debug)]
struct RowChunk {
    fluid: std::ops::Range<usize>,
    solids: std::ops::Range<usize>,
}

/// Scratch space of [`compute_rates`], and the viscous moment M (see [`viscous_moment`]) of
/// the configuration it last saw, accumulated in the same pair loop.
#[derive(Clone, Debug, Default)]
pub struct SphScratch {
    per: PerParticle,
    acc: Vec<Acc>,
    /// The second half's accumulator of a split cell (see [`SPLIT_MIN`]).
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

/// One row chunk's scratch of the pair loop, on cache lines of its own: the gather writes
/// its count every row, and two chunks' scratch side by side on one line would slow the two
/// halves of a split cell (see [`SPLIT_MIN`]) that run at the same time.
#[derive(Clone, Debug, Default)]
#[repr(align(128))]
struct ChunkScratch((Vec<Near>, Lanes), Vec<(u32, f64)>);

/// Sets every element of `v` to `value`, on the rayon pool when `parallel`.
fn fill<T: Copy + Send + Sync>(v: &mut [T], value: T, parallel: bool) {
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
    if rates_in_two_passes(kernel, params) {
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
    scratch.per.compute(params, input, parallel, false);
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
/// `accumulate_rows`). The fluid pass then reads nothing of the solids, so a caller may
/// move them while it runs.
pub fn rates_in_two_passes<K: Kernel>(kernel: &K, params: &SphParams) -> bool {
    vector_unit(kernel, params) != Unit::Scalar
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
    let unit = vector_unit(kernel, params);
    assert!(unit != Unit::Scalar, "two passes need lanes");
    scratch.per.compute(params, input, parallel, true);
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
/// [`extrapolate_boundary_of`]`(…, Boundary::Solids)` gives, bit for bit (the same gather,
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
    let unit = vector_unit(kernel, params);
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
enum Layout {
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
    fn of(pairs: &SphPairs, n: usize, unit: Unit) -> Layout {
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
fn run_layout<K: Kernel>(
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
            run_by_parity(chunks, near, |(rows, ChunkScratch((near, lanes), densities))| {
                run_rows(&lp, unit, rows, &sums, (near, lanes, densities), which)
            });
        }
        Layout::Halves(halves) => {
            assert_eq!(second_acc.len(), n, "the second half's sums are sized");
            let second = Sums {
                n,
                acc: second_acc.as_mut_ptr(),
            };
            let [ChunkScratch((near_0, lanes_0), dens_0), ChunkScratch((near_1, lanes_1), dens_1)] =
                &mut near[..2]
            else {
                unreachable!("two scratch slots were made above")
            };
            crate::join_if_awake(
                || run_rows(&lp, unit, &halves[0], &sums, (near_0, lanes_0, dens_0), which),
                || run_rows(&lp, unit, &halves[1], &second, (near_1, lanes_1, dens_1), which),
            );
        }
        Layout::One(rows) => {
            let ChunkScratch((near, lanes), densities) = &mut near[0];
            run_rows(&lp, unit, rows, &sums, (near, lanes, densities), which);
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

/// The rows of one chunk in `unit`: its fluid rows if `which[0]`, its solid rows (lanes
/// only, which take the fluid–solid pairs from the solid side) if `which[1]`. The scalar
/// loop takes the solids in the fluid rows.
fn run_rows<K: Kernel>(
    lp: &PairLoop<K>,
    unit: Unit,
    rows: &RowChunk,
    sums: &Sums,
    (near, lanes, densities): (&mut Vec<Near>, &mut Lanes, &mut Vec<(u32, f64)>),
    [fluid, solid]: [bool; 2],
) {
    match unit {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `vector_unit` found AVX-512F and POPCNT on this CPU.
        Unit::Avx512 => unsafe {
            if fluid {
                accumulate_rows_avx512(lp, rows.fluid.clone(), sums, near, lanes);
            }
            if solid {
                accumulate_solid_rows_avx512(lp, rows.solids.clone(), sums, lanes, densities);
            }
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `vector_unit` found AVX2, FMA and POPCNT on this CPU.
        Unit::Avx2 => unsafe {
            if fluid {
                accumulate_rows_avx2(lp, rows.fluid.clone(), sums, near, lanes);
            }
            if solid {
                accumulate_solid_rows_avx2(lp, rows.solids.clone(), sums, lanes, densities);
            }
        },
        _ => {
            if fluid {
                accumulate_rows::<K, { Unit::Scalar as u8 }>(lp, rows.fluid.clone(), sums, near, lanes)
            }
        }
    }
}

/// Sizes the accumulators and outputs of `scratch` for `n` particles, the accumulators
/// (the second half's too, in [`Layout::Halves`]) zero.
fn zero_sums(scratch: &mut SphScratch, n: usize, parallel: bool, layout: &Layout) {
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
fn unpack_sums(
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

/// A neighbour j of the row's particle i within the support: its index, r_ij = x_i − x_j (m)
/// and r_ij² (m²).
#[derive(Clone, Copy, Debug, Default)]
struct Near {
    j: usize,
    d: DVec3,
    r2: f64,
}

/// Writes the neighbours `js` of the particle at `xi` that lie within the support to the front
/// of `near` and returns how many. Half the listed pairs are beyond the support, at random:
/// the cut is made without a branch (each pair is written, the count advances only for those
/// inside), so that the pair loops after it run without an unpredictable one.
#[inline(always)]
fn gather_near(b: &SimBox, h2: f64, x: &[DVec3], xi: DVec3, js: &[u32], near: &mut Vec<Near>) -> usize {
    if near.len() < js.len() + 1 {
        near.resize(js.len() + 1, Near::default());
    }
    let fold = b.wrapped_fold();
    let mut k = 0;
    for &j in js {
        let j = j as usize;
        let d = fold.apply(xi - x[j]);
        let r2 = d.length_squared();
        near[k] = Near { j, d, r2 };
        k += (r2 < h2) as usize;
    }
    k
}

/// What the three pair loops share: the pair geometry and the terms every kind of pair has.
struct PairTerms {
    /// r_ij, m.
    d: DVec3,
    /// |r_ij|², m².
    r2: f64,
    /// ∇_i W_ij, 1/m⁴.
    grad: DVec3,
    /// r_ij · ∇_i W_ij = r dW/dr, 1/m³ (≤ 0).
    r_dw: f64,
    /// 1/(r² + ε h²), 1/m².
    inv_reg: f64,
}

/// The kernel terms of a pair within the support.
#[inline(always)]
fn pair_terms<K: Kernel>(kernel: &K, eps_h2: f64, n: &Near) -> PairTerms {
    let f = kernel.derivative_over_r(n.r2.sqrt());
    PairTerms {
        d: n.d,
        r2: n.r2,
        grad: n.d * f,
        r_dw: f * n.r2,
        inv_reg: 1.0 / (n.r2 + eps_h2),
    }
}

/// What the pair loops read: the kernel, the parameters, the particles, their pairs and
/// per-particle factors.
struct PairLoop<'a, K> {
    kernel: &'a K,
    params: &'a SphParams,
    input: &'a SphInput<'a>,
    pairs: &'a SphPairs,
    per: &'a PerParticle,
    /// The value polynomial of the kernel when the solid rows extrapolate their solids'
    /// densities (see [`rates_solid_pass`]).
    solid_density: Option<(f64, f64, f64, u32)>,
}

/// The lanes of the vector fluid–fluid loop (none on other architectures).
#[cfg(target_arch = "x86_64")]
type Lanes = avx512::NearLanes;
#[cfg(not(target_arch = "x86_64"))]
type Lanes = ();

/// Which unit [`compute_rates`] runs its pair terms in: for kernels of polynomial form and
/// without artificial viscosity, AVX-512 where [`floc_core::simd::avx512_enabled`], else
/// AVX2 where [`floc_core::simd::avx2_enabled`]; the scalar loop otherwise. The loops agree
/// to round-off (a few ulps of the largest term).
fn vector_unit<K: Kernel>(kernel: &K, params: &SphParams) -> Unit {
    if params.beta != 0.0 || kernel.derivative_over_r_polynomial().is_none() {
        Unit::Scalar
    } else {
        Unit::of_this_cpu()
    }
}

/// [`accumulate_rows`] with its fluid–fluid and fluid–wall terms in AVX2 lanes.
///
/// # Safety
/// The CPU must have AVX2, FMA and POPCNT.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,popcnt")]
unsafe fn accumulate_rows_avx2<K: Kernel>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    near: &mut Vec<Near>,
    lanes: &mut Lanes,
) {
    accumulate_rows::<K, { Unit::Avx2 as u8 }>(lp, range, sums, near, lanes)
}

/// [`accumulate_rows`] with its fluid–fluid terms in AVX-512 lanes.
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn accumulate_rows_avx512<K: Kernel>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    near: &mut Vec<Near>,
    lanes: &mut Lanes,
) {
    accumulate_rows::<K, { Unit::Avx512 as u8 }>(lp, range, sums, near, lanes)
}

/// The pair sums of rows `range` into `sums` (see the module documentation): fluid–fluid
/// pairs, then the fluid particle's walls, then its solids, in the [`Unit`] `UNIT`. In a
/// vector unit (which only [`accumulate_rows_avx512`] and [`accumulate_rows_avx2`] set) the
/// first two run in its lanes and the solids are left to [`accumulate_solid_rows_avx512`] or
/// [`accumulate_solid_rows_avx2`], which take them from the solid side.
#[inline(always)]
fn accumulate_rows<K: Kernel, const UNIT: u8>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    near: &mut Vec<Near>,
    lanes: &mut Lanes,
) {
    let PairLoop {
        kernel,
        params,
        input,
        pairs,
        per,
        ..
    } = *lp;
    let h = kernel.support();
    let h2 = h * h;
    let eps_h2 = EPSILON * h2;
    let two_mu = 2.0 * params.viscosity;
    let diffusion = diffusion_coefficient(params, h);
    let beta_h = params.beta * h;
    let (x, vv, rho) = (input.position, input.viscous_velocity, input.density);
    let (hot, cs) = (&per.hot[..x.len()], &per.sound);
    let b = input.sim_box;
    // Morris term normalisation of the fluid particle(s) (see `viscous_moment`).
    let normalised = input.viscous_moment.is_some();
    // Artificial viscosity of one pair, added to p_i/ρ_i² + p_j/ρ_j².
    let artificial = |i: usize, j: usize, t: &PairTerms, vij: DVec3| -> f64 {
        let vr = vij.dot(t.d);
        if beta_h > 0.0 && vr < 0.0 {
            -beta_h * (cs[i] + cs[j]) / (rho[i] + rho[j]) * vr * t.inv_reg
        } else {
            0.0
        }
    };
    #[cfg(target_arch = "x86_64")]
    let c = fluid_constants(kernel, params);
    #[cfg(target_arch = "x86_64")]
    assert!(UNIT == Unit::Scalar as u8 || kernel.derivative_over_r_polynomial().is_some());
    for row in range {
        let i = pairs.row_particle[row] as usize;
        let (xi, hi) = (x[i], hot[i]);
        let (vi, mi, rhoi, pri, voli) = (hi.velocity, hi.mass, rho[i], hi.p_over_rho2, hi.volume);
        let mu_i = two_mu * voli;
        let mut fi = DVec3::ZERO;
        let mut drho_i = 0.0;
        let mut moment_i = 0.0;
        // Fluid–fluid: continuity with density diffusion, pressure, Morris viscosity.
        #[cfg(target_arch = "x86_64")]
        if UNIT == Unit::Avx512 as u8 {
            // SAFETY: as below.
            let padded = unsafe { lanes.gather(b, h2, &per.position[..], i, pairs.fluid.of(row)) };
            // SAFETY: this unit is only set by `accumulate_rows_avx512`, whose caller found
            // AVX-512F; `sums` covers every particle (see `Sums`).
            (fi, drho_i, moment_i) = unsafe { avx512::fluid_fluid(&c, hot, i, lanes, padded, sums) };
        } else if UNIT == Unit::Avx2 as u8 {
            // SAFETY: this unit is only set by `accumulate_rows_avx2`, whose caller found
            // AVX2, FMA and POPCNT; `sums` covers every particle (see `Sums`).
            (fi, drho_i, moment_i) = unsafe {
                let padded = lanes.gather_avx2(b, h2, &per.position[..], i, pairs.fluid.of(row));
                avx2::fluid_fluid(&c, hot, i, lanes, padded, sums)
            };
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = &lanes;
        let k = if UNIT != Unit::Scalar as u8 {
            0
        } else {
            gather_near(b, h2, x, xi, pairs.fluid.of(row), near)
        };
        for n in &near[..k] {
            let (j, t) = (n.j, pair_terms(kernel, eps_h2, n));
            let hj = &hot[j];
            let vij = vi - hj.velocity;
            let v_dot_grad = vij.dot(t.grad);
            let psi = if diffusion > 0.0 {
                diffusion * (rho[j] - rhoi) * -t.r_dw * t.inv_reg
            } else {
                0.0
            };
            drho_i += hj.mass * v_dot_grad + psi * hj.volume;
            let pij = pri + hj.p_over_rho2 + artificial(i, j, &t, vij);
            let mt = -t.r_dw * t.r2 * t.inv_reg * (1.0 / 3.0);
            moment_i += hj.volume * mt;
            let mut f = t.grad * (-mi * hj.mass * pij);
            if two_mu > 0.0 {
                let scale = if normalised {
                    2.0 / (hi.viscous_moment + hj.viscous_moment)
                } else {
                    1.0
                };
                f += vij * (scale * mu_i * hj.volume * t.r_dw * t.inv_reg);
            }
            fi += f;
            sums.add(j, -f, mi * v_dot_grad - psi * voli, voli * mt);
        }
        // The fluid particle's boundary neighbours: its own normalisation only.
        let scale_i = if normalised && two_mu > 0.0 {
            1.0 / hi.viscous_moment
        } else {
            1.0
        };
        // Fluid–wall, then fluid–solid. Walls: the wall's (possibly extrapolated no-slip)
        // velocity in the viscous term. Solids: a rotating solid's rigid-body velocity at the
        // fluid particle, v_s + ω_s × (x_f − x_s), and the pair force acting on its surface.
        // The lanes take the walls here, the solids from their side (see
        // `accumulate_solid_rows`).
        #[cfg(target_arch = "x86_64")]
        if UNIT != Unit::Scalar as u8 {
            // Most fluid rows have no wall neighbour: skip the lanes' set-up.
            if !pairs.walls.of(row).is_empty() {
                let walls = pairs.walls.of(row);
                // SAFETY: as for the fluid–fluid lanes.
                let (f, d, m) = unsafe {
                    if UNIT == Unit::Avx512 as u8 {
                        let padded = lanes.gather(b, h2, &per.position[..], i, walls);
                        avx512::fluid_wall(&c, vv, scale_i, hot, i, lanes, padded, sums)
                    } else {
                        let padded = lanes.gather_avx2(b, h2, &per.position[..], i, walls);
                        avx2::fluid_wall(&c, vv, scale_i, hot, i, lanes, padded, sums)
                    }
                };
                fi += f;
                drho_i += d;
                moment_i += m;
            }
            sums.add(i, fi, drho_i, moment_i);
            continue;
        }
        for (solid, runs) in [(false, &pairs.walls), (true, &pairs.solids)] {
            let k = gather_near(b, h2, x, xi, runs.of(row), near);
            for n in &near[..k] {
                let (j, t) = (n.j, pair_terms(kernel, eps_h2, n));
                let hj = &hot[j];
                let vij = vi - hj.velocity;
                let v_dot_grad = vij.dot(t.grad);
                drho_i += hj.mass * v_dot_grad;
                moment_i += hj.volume * (-t.r_dw * t.r2 * t.inv_reg * (1.0 / 3.0));
                let pij = pri + hj.p_over_rho2 + artificial(i, j, &t, vij);
                let mut f = t.grad * (-mi * hj.mass * pij);
                let c = scale_i * mu_i * hj.volume * t.r_dw * t.inv_reg;
                if !solid {
                    if two_mu > 0.0 {
                        f += (vi - vv[j]) * c;
                    }
                } else {
                    let spin = match input.solid_spin {
                        Some((_, omega)) => omega[j].cross(t.d),
                        None => DVec3::ZERO,
                    };
                    if two_mu > 0.0 {
                        f += (vij - spin) * c;
                    }
                    if let Some((radius, _)) = input.solid_spin {
                        // −∂T/∂ω = |c| R r (1 − r̂r̂): its isotropic part (2/3)|c| R r.
                        let r = t.r2.sqrt();
                        sums.add_spin(
                            j,
                            (t.d * (radius[j] / r)).cross(-f),
                            c.abs() * radius[j] * r * (2.0 / 3.0),
                        );
                    }
                    // Central: added after the torque, which it does not change.
                    if let Some(rep) = &params.repulsion {
                        f += rep.force(t.d, t.r2);
                    }
                }
                fi += f;
                sums.add(j, -f, mi * v_dot_grad, 0.0);
            }
        }
        sums.add(i, fi, drho_i, moment_i);
    }
}

/// 2 δ h_s c0 of the density diffusion for the support `h` (m), with the smoothing length
/// h_s = h/2 of the Molteni–Colagrossi paper, m²/s (0 = off).
fn diffusion_coefficient(params: &SphParams, h: f64) -> f64 {
    2.0 * params.density_diffusion * 0.5 * h * params.sound_speed
}

/// The constants of the vector pair terms (the kernel's polynomial zero for others, which
/// the lanes do not run).
#[cfg(target_arch = "x86_64")]
fn fluid_constants<K: Kernel>(kernel: &K, params: &SphParams) -> avx512::FluidConstants {
    let h = kernel.support();
    avx512::FluidConstants {
        h,
        kernel: kernel.derivative_over_r_polynomial().unwrap_or_default(),
        eps_h2: EPSILON * h * h,
        two_mu: 2.0 * params.viscosity,
        diffusion: diffusion_coefficient(params, h),
    }
}

/// The fluid–solid pair sums of the solid rows `range` of [`SphPairs::solid_rows`] into `sums`,
/// in AVX-512 lanes from the solid side (see [`avx512::solid_fluid`]).
///
/// # Safety
/// The CPU must have AVX-512F and POPCNT; `sums` as for [`accumulate_rows_avx512`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn accumulate_solid_rows_avx512<K: Kernel>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    lanes: &mut Lanes,
    densities: &mut Vec<(u32, f64)>,
) {
    // SAFETY: the caller's contract.
    unsafe { accumulate_solid_rows::<K, { Unit::Avx512 as u8 }>(lp, range, sums, lanes, densities) }
}

/// [`accumulate_solid_rows_avx512`] in AVX2 lanes (see [`avx2::solid_fluid`]).
///
/// # Safety
/// The CPU must have AVX2, FMA and POPCNT; `sums` as for [`accumulate_rows_avx2`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,popcnt")]
unsafe fn accumulate_solid_rows_avx2<K: Kernel>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    lanes: &mut Lanes,
    densities: &mut Vec<(u32, f64)>,
) {
    // SAFETY: the caller's contract.
    unsafe { accumulate_solid_rows::<K, { Unit::Avx2 as u8 }>(lp, range, sums, lanes, densities) }
}

/// The solid rows of the vector unit `UNIT` (AVX-512 or AVX2).
///
/// # Safety
/// As [`accumulate_solid_rows_avx512`] or [`accumulate_solid_rows_avx2`], by `UNIT`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn accumulate_solid_rows<K: Kernel, const UNIT: u8>(
    lp: &PairLoop<K>,
    range: std::ops::Range<usize>,
    sums: &Sums,
    lanes: &mut Lanes,
    densities: &mut Vec<(u32, f64)>,
) {
    let PairLoop {
        kernel,
        params,
        input,
        pairs,
        per,
        solid_density,
    } = *lp;
    let h2 = kernel.support().powi(2);
    assert!(
        kernel.derivative_over_r_polynomial().is_some(),
        "the lanes run polynomial kernels only"
    );
    let c = fluid_constants(kernel, params);
    for &row in &pairs.solid_rows[range] {
        let row = row as usize;
        let s = pairs.boundary_particle[row] as usize;
        let solid = |own: Hot| avx512::SolidRow {
            own,
            spin: input.solid_spin.map(|(radius, omega)| (omega[s], radius[s])),
            repulsion: params.repulsion,
        };
        let (b, x, js) = (input.sim_box, &per.position[..], pairs.boundary_fluid.of(row));
        let (m, rho) = (input.mass, input.density);
        // SAFETY: the caller's CPU has the unit's features; `sums` covers every particle.
        let own = unsafe {
            if UNIT == Unit::Avx512 as u8 {
                let padded = lanes.gather(b, h2, x, s, js);
                let sum = solid_density.map(|form| avx512::shepard_density(form, m, rho, lanes, padded));
                let solid = solid(solid_factors(params, input, per, s, sum, densities));
                avx512::solid_fluid(&c, &solid, &per.hot, s, lanes, padded, sums)
            } else {
                let padded = lanes.gather_avx2(b, h2, x, s, js);
                let sum = solid_density.map(|form| avx2::shepard_density(form, m, rho, lanes, padded));
                let solid = solid(solid_factors(params, input, per, s, sum, densities));
                avx2::solid_fluid(&c, &solid, &per.hot, s, lanes, padded, sums)
            }
        };
        sums.add(s, own.force, own.density_rate, 0.0);
        if input.solid_spin.is_some() {
            sums.add_spin(s, own.torque, own.stiffness);
        }
    }
}

/// The factors of solid `s` in its row: at the density of its Shepard sums `sum` (those of
/// `density_sums`: Σ m_f W, Σ (m_f/ρ_f) W; ρ0 without a fluid neighbour within the support),
/// noted in `densities`, or without sums as they are.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn solid_factors(
    params: &SphParams,
    input: &SphInput,
    per: &PerParticle,
    s: usize,
    sum: Option<glam::DVec2>,
    densities: &mut Vec<(u32, f64)>,
) -> Hot {
    match sum {
        Some(sum) => {
            let rho = if sum.y > 0.0 {
                sum.x / sum.y
            } else {
                params.rest_density
            };
            densities.push((s as u32, rho));
            Hot::with_density(params, input, s, rho)
        }
        None => per.hot[s],
    }
}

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
    let mut near = Vec::new();
    for row in 0..pairs.rows() {
        let f = pairs.row_particle[row] as usize;
        let xf = input.position[f];
        for (on, runs) in [
            (fluid, &pairs.fluid),
            (walls, &pairs.walls),
            (solids, &pairs.solids),
        ] {
            if !on {
                continue;
            }
            let k = gather_near(input.sim_box, h2, input.position, xf, runs.of(row), &mut near);
            for n in &near[..k] {
                g(f, n.j, n.r2.sqrt());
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
/// `term(f, W_bf)` over its fluid neighbours f within the support, written as (b, sum). A
/// gather per boundary particle: rows are independent, large systems run them on the rayon
/// pool, and the result does not depend on the thread count.
///
/// In a vector unit (and with a kernel of polynomial form) the neighbours are found and
/// summed in its lanes by `lanes_sum(form, lanes, padded)`, the same sums to round-off.
#[allow(clippy::too_many_arguments)]
fn gather_on_boundary<K: Kernel, T: Send + Sync + Copy + std::ops::Add<Output = T>>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    rows: std::ops::Range<usize>,
    keep: impl Fn(ParticleKind) -> bool + Sync,
    zero: T,
    term: impl Fn(usize, f64) -> T + Sync,
    (unit, lanes_sum): (Unit, impl Fn((f64, f64, f64, u32), &Lanes, usize) -> T + Sync),
) -> Vec<(usize, T)> {
    use rayon::prelude::*;
    let h2 = kernel.support().powi(2);
    let form = kernel.value_polynomial().filter(|_| unit != Unit::Scalar);
    let _ = &lanes_sum;
    let row = |(near, lanes): &mut (Vec<Near>, Lanes), r: usize| -> Option<(usize, T)> {
        let b = pairs.boundary_particle[r] as usize;
        if !keep(input.kind[b]) {
            return None;
        }
        let (x, js) = (input.position, pairs.boundary_fluid.of(r));
        #[cfg(target_arch = "x86_64")]
        if let Some(form) = form {
            // The same neighbours as `gather_near`, found and summed in lanes.
            // SAFETY: the caller's unit says the CPU has its features.
            let padded = unsafe {
                if unit == Unit::Avx512 {
                    lanes.gather(input.sim_box, h2, x, b, js)
                } else {
                    lanes.gather_avx2(input.sim_box, h2, x, b, js)
                }
            };
            return Some((b, lanes_sum(form, lanes, padded)));
        }
        let _ = (form, &lanes);
        let k = gather_near(input.sim_box, h2, x, x[b], js, near);
        let sum = near[..k]
            .iter()
            .fold(zero, |acc, n| acc + term(n.j, kernel.value(n.r2.sqrt())));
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
/// boundary rows `rows`.
fn density_sums<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    (walls, of): (bool, Boundary),
    rows: std::ops::Range<usize>,
    unit: Unit,
) -> Vec<(usize, glam::DVec2)> {
    let (m, rho) = (input.mass, input.density);
    let set = |k| density_extrapolated(k, walls) && of.holds(k);
    let lanes_sum = |form, lanes: &Lanes, padded| {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: only called in a vector unit, which says the CPU has its features.
        return unsafe {
            if unit == Unit::Avx512 {
                avx512::shepard_density(form, m, rho, lanes, padded)
            } else {
                avx2::shepard_density(form, m, rho, lanes, padded)
            }
        };
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("no lanes on this architecture: {form:?} {lanes:?} {padded}")
    };
    gather_on_boundary(
        kernel,
        input,
        pairs,
        rows,
        set,
        glam::DVec2::ZERO,
        |f, w| glam::DVec2::new(m[f] * w, m[f] / rho[f] * w),
        (unit, lanes_sum),
    )
}

/// The sums (Σ v_f W_wf, Σ W_wf) of [`extrapolate_wall_velocity`] over boundary rows `rows`.
fn wall_velocity_sums<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    rows: std::ops::Range<usize>,
    unit: Unit,
) -> Vec<(usize, glam::DVec4)> {
    let v = input.velocity;
    let is_wall = |k| k == ParticleKind::Wall;
    let lanes_sum = |form, lanes: &Lanes, padded| {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `density_sums`.
        return unsafe {
            if unit == Unit::Avx512 {
                avx512::shepard_velocity(form, v, lanes, padded)
            } else {
                avx2::shepard_velocity(form, v, lanes, padded)
            }
        };
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("no lanes on this architecture: {form:?} {lanes:?} {padded}")
    };
    gather_on_boundary(
        kernel,
        input,
        pairs,
        rows,
        is_wall,
        glam::DVec4::ZERO,
        |f, w| (v[f] * w).extend(w),
        (unit, lanes_sum),
    )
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
fn extrapolate_boundary_lanes<K: Kernel>(
    kernel: &K,
    input: &SphInput,
    pairs: &SphPairs,
    density: Option<(f64, bool, &mut [f64])>,
    wall_velocity: Option<&mut Vec<DVec3>>,
    of: Boundary,
    unit: Unit,
) {
    let rows = pairs.boundary_rows();
    let walls = density.as_ref().is_some_and(|d| d.1);
    let (mut rho_sums, mut v_sums) = (Vec::new(), Vec::new());
    let (with_density, with_velocity) = (density.is_some(), wall_velocity.is_some());
    if with_density && input.position.len() >= SPLIT_MIN && crate::pool_awake() {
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
        rayon::join(
            || rho_sums = density_sums(kernel, input, pairs, (walls, of), 0..split, unit),
            || {
                rest = density_sums(kernel, input, pairs, (walls, of), split..rows, unit);
                if with_velocity {
                    v_sums = wall_velocity_sums(kernel, input, pairs, 0..rows, unit);
                }
            },
        );
        rho_sums.append(&mut rest);
    } else {
        if with_density {
            rho_sums = density_sums(kernel, input, pairs, (walls, of), 0..rows, unit);
        }
        if with_velocity {
            v_sums = wall_velocity_sums(kernel, input, pairs, 0..rows, unit);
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
mod tests {
    use super::*;
    use crate::kernel::Lucy;
    use floc_neighbour::PairList;

    /// A jittered lattice of 20 × 10 × 25 fluid particles (spacing 1) between two wall layers,
    /// periodic in x and z: the z length is 9.06 reach (1.2 × 2.3), so 4 chunks of 2.26 reach,
    /// the first and the last neighbours across the periodic face.
    fn lattice() -> (SimBox, Vec<ParticleKind>, Vec<DVec3>, Vec<DVec3>, Vec<f64>) {
        lattice_of_depth(25)
    }

    /// [`lattice`] with every 13th fluid particle a solid.
    fn lattice_with_solids() -> (SimBox, Vec<ParticleKind>, Vec<DVec3>, Vec<DVec3>, Vec<f64>) {
        let (b, mut kind, x, v, rho) = lattice();
        for k in kind.iter_mut().step_by(13) {
            if *k == ParticleKind::Fluid {
                *k = ParticleKind::Solid;
            }
        }
        (b, kind, x, v, rho)
    }

    /// Radii (0.3 for solids, 0 elsewhere) and angular velocities of the particles of `kind`
    /// with velocities `v`.
    fn solid_spins(kind: &[ParticleKind], v: &[DVec3]) -> (Vec<f64>, Vec<DVec3>) {
        let radius = kind
            .iter()
            .map(|&k| if k == ParticleKind::Solid { 0.3 } else { 0.0 })
            .collect();
        (
            radius,
            v.iter().map(|w| DVec3::new(w.z, -w.x, 2.0 * w.y)).collect(),
        )
    }

    /// [`lattice`] with `nz` layers along z.
    fn lattice_of_depth(nz: usize) -> (SimBox, Vec<ParticleKind>, Vec<DVec3>, Vec<DVec3>, Vec<f64>) {
        let b = SimBox::new(
            DVec3::new(0.0, -1.5, 0.0),
            DVec3::new(20.0, 11.5, nz as f64),
            [true, false, true],
        );
        let (mut kind, mut x, mut v, mut rho) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut jitter = 0.37f64;
        let mut next = || {
            jitter = (jitter * 3.91 + 0.13).fract();
            jitter - 0.5
        };
        for iy in -1..11 {
            for iz in 0..nz {
                for ix in 0..20 {
                    let wall = !(0..10).contains(&iy);
                    let j = if wall { 0.0 } else { 0.2 };
                    x.push(DVec3::new(
                        ix as f64 + 0.5 + j * next(),
                        iy as f64 + j * next(),
                        iz as f64 + 0.5 + j * next(),
                    ));
                    v.push(DVec3::new(next(), next(), next()));
                    rho.push(1000.0 + 10.0 * next());
                    kind.push(if wall {
                        ParticleKind::Wall
                    } else {
                        ParticleKind::Fluid
                    });
                }
            }
        }
        (b, kind, x, v, rho)
    }

    #[test]
    fn the_repulsion_is_a_linear_spring_inside_its_range() {
        let rep = SolidRepulsion {
            stiffness: 2.0,
            range: 3.0,
        };
        let d = DVec3::new(1.0, 2.0, 2.0); // r = 3: at the range
        assert_eq!(rep.force(d, d.length_squared()), DVec3::ZERO);
        let d = DVec3::new(0.0, 0.0, 4.0);
        assert_eq!(rep.force(d, 16.0), DVec3::ZERO);
        assert_eq!(rep.force(DVec3::ZERO, 0.0), DVec3::ZERO);
        let d = DVec3::new(0.6, 0.0, 0.8); // r = 1: k (r0 − r) = 4 N away from the solid
        let f = rep.force(d, 1.0);
        assert!((f - d * 4.0).length() < 1e-15, "{f}");
    }

    /// The lattice's SPH pairs for the support 2.3 (skin 0.2 of it).
    fn lattice_pairs(b: &SimBox, kind: &[ParticleKind], x: &[DVec3]) -> SphPairs {
        let h = 2.3;
        let mut list = PairList::new(0.2 * h);
        list.build(b, x, h, |_, _| h).unwrap();
        SphPairs::from_list(&list, kind, b)
    }

    /// Every particle a chunk's rows write (fluid rows with their fluid, wall and solid
    /// neighbours, as the scalar loop writes them; solid rows with their fluid neighbours, as
    /// the lanes do) is written by no other chunk of the same parity.
    #[test]
    fn chunks_of_one_parity_write_disjoint_particles() {
        let (b, kind, x, _, _) = lattice_with_solids();
        let pairs = lattice_pairs(&b, &kind, &x);
        let (chunks, parallel) = row_chunks(&pairs);
        assert!(parallel && chunks.len() == 4, "{} chunks", chunks.len());
        assert!(
            chunks.iter().all(|c| !c.solids.is_empty()),
            "a chunk without solid rows"
        );
        for parity in 0..2 {
            let mut writer = vec![usize::MAX; x.len()];
            let mut write = |p: usize, k: usize| {
                assert!(
                    writer[p] == usize::MAX || writer[p] == k,
                    "particle {p} written by chunks {} and {k}",
                    writer[p]
                );
                writer[p] = k;
            };
            for (k, chunk) in chunks.iter().enumerate().filter(|(k, _)| k % 2 == parity) {
                for r in chunk.fluid.clone() {
                    let i = pairs.row_particle[r] as usize;
                    let js = pairs
                        .fluid
                        .of(r)
                        .iter()
                        .chain(pairs.walls.of(r))
                        .chain(pairs.solids.of(r));
                    for p in std::iter::once(i).chain(js.map(|&j| j as usize)) {
                        write(p, k);
                    }
                }
                for &row in &pairs.solid_rows[chunk.solids.clone()] {
                    let s = pairs.boundary_particle[row as usize] as usize;
                    assert_eq!(kind[s], ParticleKind::Solid);
                    let fs = pairs.boundary_fluid.of(row as usize);
                    for p in std::iter::once(s).chain(fs.iter().map(|&f| f as usize)) {
                        write(p, k);
                    }
                }
            }
        }
    }

    /// The parameters of the chunk and split tests: artificial viscosity on, so that the
    /// scalar loop runs on any CPU.
    fn test_params() -> SphParams {
        SphParams {
            repulsion: None,
            rest_density: 1000.0,
            sound_speed: 10.0,
            viscosity: 1e-3,
            beta: 0.5,
            density_diffusion: 0.1,
        }
    }

    #[test]
    fn chunked_sums_equal_one_chunk_to_round_off() {
        let (b, kind, x, v, rho) = lattice();
        let pairs = lattice_pairs(&b, &kind, &x);
        assert!(row_chunks(&pairs).1, "the lattice must be chunked");
        let m = vec![1000.0; x.len()];
        let input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
        let (f, d) = rates_on_threads(&input, &pairs, 2);
        assert_round_off_of_one_run(&input, &pairs, &f, &d);
    }

    #[test]
    fn split_sums_equal_one_run_to_round_off_on_any_thread_count() {
        // 20 × 12 × 8 = 1 920 particles: from SPLIT_MIN, below PARALLEL_MIN, one chunk.
        let (b, kind, x, v, rho) = lattice_of_depth(8);
        assert!((SPLIT_MIN..PARALLEL_MIN).contains(&x.len()));
        let pairs = lattice_pairs(&b, &kind, &x);
        assert!(!row_chunks(&pairs).1);
        let mid = pairs.balanced_split(true);
        assert!(
            mid > pairs.rows() / 4 && mid < 3 * pairs.rows() / 4,
            "split at row {mid}"
        );
        let m = vec![1000.0; x.len()];
        let input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
        let (f, d) = rates_on_threads(&input, &pairs, 1);
        assert!(
            (f.clone(), d.clone()) == rates_on_threads(&input, &pairs, 2),
            "1 and 2 threads differ"
        );
        assert_round_off_of_one_run(&input, &pairs, &f, &d);
    }

    #[test]
    fn both_extrapolations_side_by_side_equal_each_alone() {
        // 1 920 particles (from SPLIT_MIN), every 7th fluid particle a solid, wall densities
        // extrapolated too: the density rows then cost more than the walls' velocity, and
        // the side-by-side run splits them.
        let (b, mut kind, x, v, rho) = lattice_of_depth(8);
        for (i, k) in kind.iter_mut().enumerate() {
            if *k == ParticleKind::Fluid && i % 7 == 0 {
                *k = ParticleKind::Solid;
            }
        }
        let pairs = lattice_pairs(&b, &kind, &x);
        let m = vec![1000.0; x.len()];
        let input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
        let k = Lucy::new(2.3);
        let (mut rho_alone, mut v_alone) = (rho.clone(), Vec::new());
        extrapolate_boundary_density(&k, &input, &pairs, 1000.0, true, &mut rho_alone);
        extrapolate_wall_velocity(&k, &input, &pairs, &mut v_alone);
        assert!(
            rho_alone != rho && v_alone != v,
            "the extrapolations changed nothing"
        );
        for threads in [1, 2] {
            let (mut rho_both, mut v_both) = (rho.clone(), Vec::new());
            on_awake_pool(threads, || {
                let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
                assert_eq!(crate::pool_awake(), threads > 1 && threads <= cores);
                extrapolate_boundary(
                    &k,
                    &input,
                    &pairs,
                    Some((1000.0, true, &mut rho_both[..])),
                    Some(&mut v_both),
                )
            });
            assert!(rho_both == rho_alone && v_both == v_alone, "{threads} threads");
        }
    }

    /// The boundary extrapolations in AVX-512 lanes against the scalar fold, for both
    /// kernels, with uneven masses and densities and solids among the fluid: the sums of
    /// ~30 terms in another order agree to a few ulps.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn extrapolations_in_lanes_equal_the_scalar_fold_to_round_off() {
        let units = floc_core::simd::units_of_this_cpu();
        if units.is_empty() {
            eprintln!(
                "neither AVX-512F nor AVX2 on this CPU: the lanes are not used here, nothing to compare"
            );
            return;
        }
        let (b, mut kind, x, v, rho) = lattice();
        for (i, k) in kind.iter_mut().enumerate() {
            if *k == ParticleKind::Fluid && i % 9 == 0 {
                *k = ParticleKind::Solid;
            }
        }
        let pairs = lattice_pairs(&b, &kind, &x);
        let m: Vec<f64> = (0..x.len())
            .map(|i| 1000.0 * (1.0 + 0.01 * (i % 7) as f64))
            .collect();
        let input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
        fn both<K: Kernel>(k: &K, input: &SphInput, pairs: &SphPairs, unit: Unit) -> (Vec<f64>, Vec<DVec3>) {
            let (mut rho, mut vv) = (input.density.to_vec(), Vec::new());
            extrapolate_boundary_lanes(
                k,
                input,
                pairs,
                Some((1000.0, true, &mut rho[..])),
                Some(&mut vv),
                Boundary::All,
                unit,
            );
            (rho, vv)
        }
        let check = |(rho_s, v_s): (Vec<f64>, Vec<DVec3>), (rho_v, v_v): (Vec<f64>, Vec<DVec3>)| {
            let vmax = v_s.iter().map(|w| w.length()).fold(0.0, f64::max);
            let mut differ = 0;
            for i in 0..rho_s.len() {
                assert!(
                    (rho_s[i] - rho_v[i]).abs() <= 1e-12 * rho_s[i],
                    "density {i}: {} vs {}",
                    rho_s[i],
                    rho_v[i]
                );
                assert!(
                    (v_s[i] - v_v[i]).length() <= 1e-12 * vmax,
                    "wall velocity {i}: {} vs {}",
                    v_s[i],
                    v_v[i]
                );
                differ += (rho_s[i] != rho_v[i]) as usize + (v_s[i] != v_v[i]) as usize;
            }
            // The lanes really ran (otherwise this test shows nothing).
            assert!(differ > 0);
        };
        let (lucy, wendland) = (Lucy::new(2.3), crate::kernel::WendlandC2::new(2.3));
        for unit in units {
            check(
                both(&lucy, &input, &pairs, Unit::Scalar),
                both(&lucy, &input, &pairs, unit),
            );
            check(
                both(&wendland, &input, &pairs, Unit::Scalar),
                both(&wendland, &input, &pairs, unit),
            );
        }
    }

    /// The chunked vector path of a large cell (AVX-512 or AVX2, whichever this CPU runs;
    /// solid rows by chunk, two chunks at a time on two threads) against the scalar loop over every row: rotating solids with the
    /// repulsion, every 13th fluid particle a solid. The same sums to round-off, and the
    /// solids' torques too.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn chunked_lanes_with_solids_equal_the_scalar_loop_to_round_off() {
        let (b, kind, x, v, rho) = lattice_with_solids();
        let pairs = lattice_pairs(&b, &kind, &x);
        assert!(row_chunks(&pairs).1, "the lattice must be chunked");
        let n = x.len();
        let m = vec![1000.0; n];
        let (radius, omega) = solid_spins(&kind, &v);
        let params = SphParams {
            repulsion: Some(SolidRepulsion {
                stiffness: 3.0,
                range: 1.1,
            }),
            beta: 0.0,
            ..test_params()
        };
        let mut input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
        input.solid_spin = Some((&radius, &omega));
        let k = Lucy::new(2.3);
        if vector_unit(&k, &params) == Unit::Scalar {
            eprintln!("no AVX-512F or AVX2 on this CPU: the lanes are not used here, nothing to compare");
            return;
        }
        let (mut f, mut d, mut s) = (vec![DVec3::ZERO; n], vec![0.0; n], SphScratch::default());
        on_awake_pool(2, || {
            compute_rates(&k, &params, &input, &pairs, &mut s, &mut f, &mut d)
        });
        let mut per = PerParticle::default();
        per.compute(&params, &input, false, false);
        let mut acc = vec![Acc::default(); n];
        let sums = Sums {
            n,
            acc: acc.as_mut_ptr(),
        };
        let lp = PairLoop {
            kernel: &k,
            params: &params,
            input: &input,
            pairs: &pairs,
            per: &per,
            solid_density: None,
        };
        accumulate_rows::<_, { Unit::Scalar as u8 }>(
            &lp,
            0..pairs.rows(),
            &sums,
            &mut Vec::new(),
            &mut Lanes::default(),
        );
        let largest = |g: &dyn Fn(&Acc) -> f64| acc.iter().map(g).fold(0.0, f64::max);
        let (fmax, dmax) = (largest(&|a| a.force.length()), largest(&|a| a.density_rate.abs()));
        let solid_scale = (0..n)
            .map(|i| radius[i] * acc[i].force.length())
            .fold(0.0, f64::max);
        assert!(fmax > 0.0 && dmax > 0.0 && solid_scale > 0.0);
        for i in 0..n {
            assert!(
                (f[i] - acc[i].force).length() <= 1e-12 * fmax,
                "force {i}: {} vs {}",
                f[i],
                acc[i].force
            );
            assert!(
                (d[i] - acc[i].density_rate).abs() <= 1e-12 * dmax,
                "density rate {i}"
            );
            assert!(
                (s.torque[i] - acc[i].torque).length() <= 1e-12 * solid_scale,
                "torque {i}: {} vs {}",
                s.torque[i],
                acc[i].torque
            );
        }
    }

    /// [`compute_rates`] with [`test_params`] on a pool of `threads`, with a worker kept
    /// awake as `floc run` keeps it (so that a split cell's halves run at the same time).
    fn rates_on_threads(input: &SphInput, pairs: &SphPairs, threads: usize) -> (Vec<DVec3>, Vec<f64>) {
        let n = input.position.len();
        let (mut f, mut d, mut s) = (vec![DVec3::ZERO; n], vec![0.0; n], SphScratch::default());
        on_awake_pool(threads, || {
            compute_rates(
                &Lucy::new(2.3),
                &test_params(),
                input,
                pairs,
                &mut s,
                &mut f,
                &mut d,
            )
        });
        (f, d)
    }

    /// Runs `f` on a pool of `threads` with a worker kept awake, as `floc run` does.
    fn on_awake_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| crate::with_pool_awake(f))
    }

    /// Asserts that forces `f` and density rates `d` are the sums of one run over all rows in
    /// list order, to round-off, and not bit for bit (so they were summed in another order).
    fn assert_round_off_of_one_run(input: &SphInput, pairs: &SphPairs, f: &[DVec3], d: &[f64]) {
        let (h, params, n) = (2.3, test_params(), input.position.len());
        let mut per = PerParticle::default();
        per.compute(&params, input, false, false);
        let mut acc = vec![Acc::default(); n];
        let sums = Sums {
            n,
            acc: acc.as_mut_ptr(),
        };
        let lp = PairLoop {
            kernel: &Lucy::new(h),
            params: &params,
            input,
            pairs,
            per: &per,
            solid_density: None,
        };
        accumulate_rows::<_, { Unit::Scalar as u8 }>(
            &lp,
            0..pairs.rows(),
            &sums,
            &mut Vec::new(),
            &mut Lanes::default(),
        );
        let f1: Vec<DVec3> = acc.iter().map(|a| a.force).collect();
        let d1: Vec<f64> = acc.iter().map(|a| a.density_rate).collect();
        let fmax = f1.iter().map(|f| f.length()).fold(0.0, f64::max);
        let dmax = d1.iter().map(|d| d.abs()).fold(0.0, f64::max);
        assert!(fmax > 0.0 && dmax > 0.0);
        let mut differ = 0;
        for i in 0..n {
            // Sums of ~60 terms in another order: a few ulps of the largest term.
            assert!(
                (f[i] - f1[i]).length() <= 1e-12 * fmax,
                "force {i}: {} vs {}",
                f[i],
                f1[i]
            );
            assert!((d[i] - d1[i]).abs() <= 1e-12 * dmax, "density rate {i}");
            differ += (f[i] != f1[i]) as usize;
        }
        // The chunks really ran in another order (otherwise this test shows nothing).
        assert!(differ > 0);
    }

    /// The AVX-512 and the AVX2 lanes (those this CPU has) against the scalar loop, for both
    /// kernels, with density diffusion,
    /// an uneven Morris normalisation, walls with a viscous velocity of their own and rotating
    /// solids with the repulsion: each pair's share agrees to an ulp or two (the lanes fuse
    /// some multiply-adds), so the sums agree to a few ulps of the largest term; a solid's
    /// torque to a few ulps of R |f|, the size of the products its cross product cancels.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn vector_lanes_equal_the_scalar_loop_to_round_off() {
        let units = floc_core::simd::units_of_this_cpu();
        if units.is_empty() {
            eprintln!(
                "neither AVX-512F nor AVX2 on this CPU: no vector loop is used here, nothing to compare"
            );
            return;
        }
        // Every 13th fluid particle a rotating solid of radius 0.3 with the repulsion; the
        // walls with a viscous velocity of their own.
        let (b, kind, x, v, rho) = lattice_with_solids();
        let h = 2.3;
        let pairs = lattice_pairs(&b, &kind, &x);
        let n = x.len();
        let m: Vec<f64> = (0..n).map(|i| 1000.0 * (1.0 + 0.01 * (i % 7) as f64)).collect();
        let moment: Vec<f64> = (0..n).map(|i| 0.9 + 0.02 * (i % 5) as f64).collect();
        let (radius, omega) = solid_spins(&kind, &v);
        let wall_v: Vec<DVec3> = v.iter().map(|w| 0.5 * *w + DVec3::X).collect();
        let params = SphParams {
            repulsion: Some(SolidRepulsion {
                stiffness: 3.0,
                range: 1.1,
            }),
            rest_density: 1000.0,
            sound_speed: 10.0,
            viscosity: 1e-3,
            beta: 0.0,
            density_diffusion: 0.1,
        };
        let mut input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
        input.viscous_moment = Some(&moment);
        input.solid_spin = Some((&radius, &omega));
        input.viscous_velocity = &wall_v;
        fn sums_of<K: Kernel>(
            kernel: &K,
            params: &SphParams,
            input: &SphInput,
            pairs: &SphPairs,
            unit: Unit,
        ) -> Vec<Acc> {
            let n = input.position.len();
            let mut per = PerParticle::default();
            per.compute(params, input, false, unit != Unit::Scalar);
            let mut acc = vec![Acc::default(); n];
            let sums = Sums {
                n,
                acc: acc.as_mut_ptr(),
            };
            let lp = PairLoop {
                kernel,
                params,
                input,
                pairs,
                per: &per,
                solid_density: None,
            };
            let (mut near, mut lanes) = (Vec::new(), Lanes::default());
            match unit {
                // SAFETY: AVX-512F and POPCNT were detected above.
                Unit::Avx512 => unsafe {
                    accumulate_rows_avx512(&lp, 0..pairs.rows(), &sums, &mut near, &mut lanes);
                    accumulate_solid_rows_avx512(
                        &lp,
                        0..pairs.solid_rows.len(),
                        &sums,
                        &mut lanes,
                        &mut Vec::new(),
                    );
                },
                // SAFETY: AVX2, FMA and POPCNT were detected above.
                Unit::Avx2 => unsafe {
                    accumulate_rows_avx2(&lp, 0..pairs.rows(), &sums, &mut near, &mut lanes);
                    accumulate_solid_rows_avx2(
                        &lp,
                        0..pairs.solid_rows.len(),
                        &sums,
                        &mut lanes,
                        &mut Vec::new(),
                    );
                },
                Unit::Scalar => accumulate_rows::<K, { Unit::Scalar as u8 }>(
                    &lp,
                    0..pairs.rows(),
                    &sums,
                    &mut near,
                    &mut lanes,
                ),
            }
            acc
        }
        let check = |scalar: Vec<Acc>, vector: Vec<Acc>| {
            let largest = |f: &dyn Fn(&Acc) -> f64| scalar.iter().map(f).fold(0.0, f64::max);
            let (fmax, dmax, mmax, tmax) = (
                largest(&|a| a.force.length()),
                largest(&|a| a.density_rate.abs()),
                largest(&|a| a.moment.abs()),
                largest(&|a| a.torque.length()),
            );
            assert!(fmax > 0.0 && dmax > 0.0 && mmax > 0.0 && tmax > 0.0);
            // The largest R |f| on a solid.
            let solid_scale = (0..scalar.len())
                .map(|i| radius[i] * scalar[i].force.length())
                .fold(0.0, f64::max);
            let mut differ = 0;
            for (i, (s, v)) in scalar.iter().zip(&vector).enumerate() {
                assert!(
                    (s.force - v.force).length() <= 1e-12 * fmax,
                    "force {i}: {} vs {}",
                    s.force,
                    v.force
                );
                assert!(
                    (s.density_rate - v.density_rate).abs() <= 1e-12 * dmax,
                    "density rate {i}"
                );
                assert!((s.moment - v.moment).abs() <= 1e-12 * mmax, "moment {i}");
                // A torque R r̂ × f of pair forces f much larger than it (their pressure part
                // is central): its round-off is that of R |f|, not of the torque.
                assert!(
                    (s.torque - v.torque).length() <= 1e-12 * tmax.max(solid_scale),
                    "torque {i}: {} vs {}",
                    s.torque,
                    v.torque
                );
                differ += (s.force != v.force) as usize;
            }
            // The row sums really came from the lanes (otherwise this test shows nothing).
            assert!(differ > 0);
        };
        let (lucy, wendland) = (Lucy::new(h), crate::kernel::WendlandC2::new(h));
        for unit in units {
            check(
                sums_of(&lucy, &params, &input, &pairs, Unit::Scalar),
                sums_of(&lucy, &params, &input, &pairs, unit),
            );
            check(
                sums_of(&wendland, &params, &input, &pairs, Unit::Scalar),
                sums_of(&wendland, &params, &input, &pairs, unit),
            );
        }
    }

    /// The fluid pass, then the solids moved (positions, velocities, densities, spins), then
    /// the solid pass, give what `compute_rates` gives of the moved state, bit for bit: the
    /// fluid pass reads nothing of the solids. And the walls' extrapolations, then the
    /// solids', set what one extrapolation of all boundary particles sets.
    #[test]
    fn two_passes_around_moving_solids_equal_one_evaluation_after_them() {
        let (b, kind, x, v, rho) = lattice_with_solids();
        let pairs = lattice_pairs(&b, &kind, &x);
        let n = x.len();
        let solids: Vec<usize> = (0..n).filter(|&i| kind[i] == ParticleKind::Solid).collect();
        let m = vec![1000.0; n];
        let (radius, omega) = solid_spins(&kind, &v);
        let params = SphParams {
            beta: 0.0,
            ..test_params()
        };
        let k = Lucy::new(2.3);
        if !rates_in_two_passes(&k, &params) {
            eprintln!("no AVX-512F or AVX2 on this CPU: the rates take one pass here, nothing to compare");
            return;
        }
        // The solids after their move: within half the skin, so the same pairs hold.
        let (mut x1, mut v1, mut rho1, mut omega1) = (x.clone(), v.clone(), rho.clone(), omega.clone());
        for (c, &i) in solids.iter().enumerate() {
            let s = 0.01 * (c % 7) as f64;
            x1[i] += DVec3::new(s, -s, 0.5 * s);
            v1[i] = v1[i] * 1.5 + DVec3::splat(s);
            rho1[i] += 3.0 + s;
            omega1[i] = -omega1[i];
        }
        let before = {
            let mut input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
            input.solid_spin = Some((&radius, &omega));
            input
        };
        let mut after = SphInput::plain(&b, &kind, &x1, &v1, &m, &rho1);
        after.solid_spin = Some((&radius, &omega1));
        let (mut f, mut d, mut s) = (vec![DVec3::ZERO; n], vec![0.0; n], SphScratch::default());
        let (mut f1, mut d1, mut s1) = (vec![DVec3::ZERO; n], vec![0.0; n], SphScratch::default());
        on_awake_pool(2, || {
            compute_rates(&k, &params, &after, &pairs, &mut s, &mut f, &mut d);
            rates_fluid_pass(&k, &params, &before, &pairs, &mut s1);
            rates_solid_pass(
                &k,
                &params,
                &after,
                &pairs,
                &mut s1,
                &solids,
                (&mut f1, &mut d1),
                None,
            );
        });
        assert!(solids
            .iter()
            .any(|&i| f[i] != DVec3::ZERO && s.torque[i] != DVec3::ZERO));
        assert_eq!(f, f1);
        assert_eq!(d, d1);
        assert_eq!(s.torque, s1.torque);
        assert_eq!(s.spin_stiffness, s1.spin_stiffness);
        assert_eq!(s.moment, s1.moment);
        // Without the solids' factors computed again, the solids' share is that of before.
        let (mut f2, mut d2, mut s2) = (vec![DVec3::ZERO; n], vec![0.0; n], SphScratch::default());
        rates_fluid_pass(&k, &params, &before, &pairs, &mut s2);
        rates_solid_pass(
            &k,
            &params,
            &after,
            &pairs,
            &mut s2,
            &[],
            (&mut f2, &mut d2),
            None,
        );
        assert_ne!(f, f2);

        let input = SphInput::plain(&b, &kind, &x1, &v1, &m, &rho1);
        let (mut rho_all, mut vv_all) = (rho1.clone(), Vec::new());
        extrapolate_boundary(
            &k,
            &input,
            &pairs,
            Some((1000.0, true, &mut rho_all[..])),
            Some(&mut vv_all),
        );
        let (mut rho_parts, mut vv_parts) = (rho1.clone(), Vec::new());
        extrapolate_boundary_of(
            &k,
            &input,
            &pairs,
            Some((1000.0, true, &mut rho_parts[..])),
            Some(&mut vv_parts),
            Boundary::Walls,
        );
        let walls_only = rho_parts.clone();
        extrapolate_boundary_of(
            &k,
            &input,
            &pairs,
            Some((1000.0, true, &mut rho_parts[..])),
            None,
            Boundary::Solids,
        );
        assert!((0..n).all(|i| (kind[i] == ParticleKind::Solid) == (walls_only[i] != rho_parts[i])));
        assert!((0..n).any(|i| kind[i] == ParticleKind::Wall && rho_all[i] != rho1[i]));
        assert_eq!(rho_all, rho_parts);
        assert_eq!(vv_all, vv_parts);

        // The solid pass that extrapolates the solids' densities in its rows equals that
        // extrapolation followed by the pass without it, bit for bit, and sets the same
        // densities: with every boundary density extrapolated (`rho_parts`) against the same
        // but the solids' entries spoilt, which it must not read.
        let mut spoilt = rho_parts.clone();
        for &i in &solids {
            spoilt[i] = 1.0e9;
        }
        let mut extrapolated = SphInput::plain(&b, &kind, &x1, &v1, &m, &rho_parts);
        extrapolated.solid_spin = Some((&radius, &omega1));
        let mut unread = SphInput::plain(&b, &kind, &x1, &v1, &m, &spoilt);
        unread.solid_spin = Some((&radius, &omega1));
        let (mut f3, mut d3, mut s3) = (vec![DVec3::ZERO; n], vec![0.0; n], SphScratch::default());
        let (mut f4, mut d4, mut s4) = (vec![DVec3::ZERO; n], vec![0.0; n], SphScratch::default());
        let mut rho4 = vec![0.0; n];
        on_awake_pool(2, || {
            rates_fluid_pass(&k, &params, &before, &pairs, &mut s3);
            rates_solid_pass(
                &k,
                &params,
                &extrapolated,
                &pairs,
                &mut s3,
                &solids,
                (&mut f3, &mut d3),
                None,
            );
            rates_fluid_pass(&k, &params, &before, &pairs, &mut s4);
            rates_solid_pass(
                &k,
                &params,
                &unread,
                &pairs,
                &mut s4,
                &solids,
                (&mut f4, &mut d4),
                Some(&mut rho4),
            );
        });
        assert!(solids.iter().all(|&i| rho4[i] == rho_parts[i]));
        assert!(solids.iter().any(|&i| rho_parts[i] != rho1[i]));
        assert_eq!(f3, f4);
        assert_eq!(d3, d4);
        assert_eq!(s3.torque, s4.torque);
        assert_eq!(s3.spin_stiffness, s4.spin_stiffness);
        assert_eq!(s3.moment, s4.moment);
    }
}
