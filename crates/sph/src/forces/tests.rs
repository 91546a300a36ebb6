//! The tests of the pair sums: the layouts against one run, the passes against one
//! evaluation, and the vector lanes against the scalar loop.

use super::boundary::extrapolate_boundary_lanes;
use super::rows::{accumulate_rows, Lanes, PairLoop};
#[cfg(target_arch = "x86_64")]
use super::rows::{
    accumulate_rows_avx2, accumulate_rows_avx512, accumulate_solid_rows_avx2, accumulate_solid_rows_avx512,
};
use super::schedule::row_chunks;
use super::*;
use crate::kernel::Lucy;
use floc_neighbour::parallel::SPLIT_MIN;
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
        eprintln!("neither AVX-512F nor AVX2 on this CPU: the lanes are not used here, nothing to compare");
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
        ..test_params()
    };
    let mut input = SphInput::plain(&b, &kind, &x, &v, &m, &rho);
    input.solid_spin = Some((&radius, &omega));
    let k = Lucy::new(2.3);
    if vector_unit(&k) == Unit::Scalar {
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
        eprintln!("neither AVX-512F nor AVX2 on this CPU: no vector loop is used here, nothing to compare");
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
    // Every term in the lanes: density diffusion and artificial viscosity each alone and
    // together, and neither.
    let variants =
        [(0.0, 0.1), (0.5, 0.0), (0.5, 0.1), (0.0, 0.0)].map(|(beta, density_diffusion)| SphParams {
            beta,
            density_diffusion,
            ..params
        });
    for unit in units {
        for params in &variants {
            check(
                sums_of(&lucy, params, &input, &pairs, Unit::Scalar),
                sums_of(&lucy, params, &input, &pairs, unit),
            );
            check(
                sums_of(&wendland, params, &input, &pairs, Unit::Scalar),
                sums_of(&wendland, params, &input, &pairs, unit),
            );
        }
    }
    // Each term is larger than the tolerance above: were one left out of the lanes, they
    // would differ from the scalar loop by more.
    let of = |params: &SphParams| sums_of(&lucy, params, &input, &pairs, Unit::Scalar);
    let (with, without) = (of(&variants[2]), [of(&variants[1]), of(&variants[0])]);
    let fmax = with.iter().map(|a| a.force.length()).fold(0.0, f64::max);
    let dmax = with.iter().map(|a| a.density_rate.abs()).fold(0.0, f64::max);
    let largest = |f: &dyn Fn(&Acc, &Acc) -> f64, other: &[Acc]| {
        with.iter().zip(other).map(|(a, b)| f(a, b)).fold(0.0, f64::max)
    };
    assert!(largest(&|a, b| (a.density_rate - b.density_rate).abs(), &without[0]) > 1e-6 * dmax);
    assert!(largest(&|a, b| (a.force - b.force).length(), &without[1]) > 1e-6 * fmax);
}

/// The fluid pass, then the solids moved (positions, velocities, densities, spins), then
/// the solid pass, give what `compute_rates` gives of the moved state, bit for bit: the
/// fluid pass reads nothing of the solids. And the walls' extrapolations, then the
/// solids', set what one extrapolation of all boundary particles sets.
#[test]
fn two_passes_around_moving_solids_equal_one_evaluation_after_them() {
    // Without and with artificial viscosity, which reads the solids' sound speeds.
    for beta in [0.0, 0.5] {
        two_passes_around_moving_solids(beta);
    }
}

/// [`two_passes_around_moving_solids_equal_one_evaluation_after_them`] with factor `beta`.
fn two_passes_around_moving_solids(beta: f64) {
    let (b, kind, x, v, rho) = lattice_with_solids();
    let pairs = lattice_pairs(&b, &kind, &x);
    let n = x.len();
    let solids: Vec<usize> = (0..n).filter(|&i| kind[i] == ParticleKind::Solid).collect();
    let m = vec![1000.0; n];
    let (radius, omega) = solid_spins(&kind, &v);
    let params = SphParams {
        beta,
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
