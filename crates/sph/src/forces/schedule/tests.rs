//! The layouts against one run over every row, and the two passes against one evaluation.

use crate::forces::boundary::extrapolate_boundary_of;
use crate::forces::fixtures::*;
use crate::forces::schedule::row_chunks;
use crate::forces::*;
use crate::kernel::Lucy;
use crate::params::{SphInput, SphParams};
use floc_core::{DVec3, ParticleKind};
use floc_neighbour::parallel::{PARALLEL_MIN, SPLIT_MIN};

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
    if !rates_in_two_passes(&k) {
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
