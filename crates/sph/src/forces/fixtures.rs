//! What the tests of the pair sums share: a jittered lattice of fluid between walls (with
//! solids among the fluid), its pairs, parameters, and runs on a pool of threads.

use super::per_particle::PerParticle;
use super::rows::{PairLoop, UnitRows};
use super::scalar::Scalar;
use super::sums::{Acc, Sums};
use super::unit::NearLanes;
use super::*;
use crate::kernel::{Kernel, Lucy};
use crate::pairs::SphPairs;
use crate::params::{SphInput, SphParams};
use floc_core::{DVec3, ParticleKind, SimBox};
use floc_neighbour::PairList;

/// A jittered lattice of 20 × 10 × 25 fluid particles (spacing 1) between two wall layers,
/// periodic in x and z: the z length is 9.06 reach (1.2 × 2.3), so 4 chunks of 2.26 reach,
/// the first and the last neighbours across the periodic face.
pub(in crate::forces) fn lattice() -> (SimBox, Vec<ParticleKind>, Vec<DVec3>, Vec<DVec3>, Vec<f64>) {
    lattice_of_depth(25)
}

/// [`lattice`] with every 13th fluid particle a solid.
pub(in crate::forces) fn lattice_with_solids() -> (SimBox, Vec<ParticleKind>, Vec<DVec3>, Vec<DVec3>, Vec<f64>)
{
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
pub(in crate::forces) fn solid_spins(kind: &[ParticleKind], v: &[DVec3]) -> (Vec<f64>, Vec<DVec3>) {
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
pub(in crate::forces) fn lattice_of_depth(
    nz: usize,
) -> (SimBox, Vec<ParticleKind>, Vec<DVec3>, Vec<DVec3>, Vec<f64>) {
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

/// The lattice's SPH pairs for the support 2.3 (skin 0.2 of it).
pub(in crate::forces) fn lattice_pairs(b: &SimBox, kind: &[ParticleKind], x: &[DVec3]) -> SphPairs {
    let h = 2.3;
    let mut list = PairList::new(0.2 * h);
    list.build(b, x, h, |_, _| h).unwrap();
    SphPairs::from_list(&list, kind, b)
}

/// The parameters of the chunk and split tests: artificial viscosity on, so that the
/// scalar loop runs on any CPU.
pub(in crate::forces) fn test_params() -> SphParams {
    SphParams {
        repulsion: None,
        rest_density: 1000.0,
        sound_speed: 10.0,
        viscosity: 1e-3,
        beta: 0.5,
        density_diffusion: 0.1,
    }
}

/// [`compute_rates`] with [`test_params`] on a pool of `threads`, with a worker kept
/// awake as `floc run` keeps it (so that a split cell's halves run at the same time).
pub(in crate::forces) fn rates_on_threads(
    input: &SphInput,
    pairs: &SphPairs,
    threads: usize,
) -> (Vec<DVec3>, Vec<f64>) {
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
pub(in crate::forces) fn on_awake_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| crate::with_pool_awake(f))
}

/// The sums of every row in the unit `I`, in list order: its fluid rows, then its solid rows
/// if it has them.
///
/// # Safety
/// The CPU must have `I`'s unit.
pub(in crate::forces) unsafe fn unit_sums<K: Kernel, I: UnitRows>(
    kernel: &K,
    params: &SphParams,
    input: &SphInput,
    pairs: &SphPairs,
) -> Vec<Acc> {
    let n = input.position.len();
    let mut per = PerParticle::default();
    per.compute(params, input, false);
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
    let mut near = NearLanes::default();
    // SAFETY: the caller's contract; `sums` covers every particle, on one thread.
    unsafe {
        I::fluid_rows(&lp, 0..pairs.rows(), &sums, &mut near);
        if I::SOLID_ROWS {
            I::solid_rows(&lp, 0..pairs.solid_rows.len(), &sums, &mut near, &mut Vec::new());
        }
    }
    acc
}

/// Asserts that forces `f` and density rates `d` are the sums of one run over all rows in
/// list order, to round-off, and not bit for bit (so they were summed in another order).
pub(in crate::forces) fn assert_round_off_of_one_run(
    input: &SphInput,
    pairs: &SphPairs,
    f: &[DVec3],
    d: &[f64],
) {
    let n = input.position.len();
    // SAFETY: the scalar loop runs on every CPU.
    let acc = unsafe { unit_sums::<_, Scalar>(&Lucy::new(2.3), &test_params(), input, pairs) };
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
