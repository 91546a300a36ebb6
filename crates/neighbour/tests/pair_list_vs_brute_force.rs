//! The pair list against an O(N²) search that tries every periodic image explicitly.

use std::collections::BTreeMap;

use floc_core::{DVec3, SimBox};
use floc_neighbour::{PairList, PlaneShear};
use proptest::prelude::*;

/// Shortest vector from xi to any image of xj (27 images, independent of `min_image`).
fn brute_vector(b: &SimBox, xi: DVec3, xj: DVec3) -> DVec3 {
    let l = b.lengths();
    let mut best = xj - xi;
    for ox in -1..=1 {
        for oy in -1..=1 {
            for oz in -1..=1 {
                let o = [ox, oy, oz];
                if (0..3).any(|a| o[a] != 0 && !b.periodic[a]) {
                    continue;
                }
                let d = xj - xi + DVec3::new(ox as f64 * l.x, oy as f64 * l.y, oz as f64 * l.z);
                if d.length_squared() < best.length_squared() {
                    best = d;
                }
            }
        }
    }
    best
}

fn brute_pairs(
    b: &SimBox,
    x: &[DVec3],
    cut: &dyn Fn(usize, usize) -> f64,
    extra: f64,
) -> BTreeMap<(usize, usize), DVec3> {
    let mut out = BTreeMap::new();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let d = brute_vector(b, x[i], x[j]);
            let rc = cut(i, j) + extra;
            if d.length_squared() < rc * rc {
                out.insert((i, j), d);
            }
        }
    }
    out
}

fn listed(list: &PairList, b: &SimBox, x: &[DVec3]) -> BTreeMap<(usize, usize), DVec3> {
    let mut out = BTreeMap::new();
    for (i, j) in list.pairs() {
        let (i, j) = (i.min(j), i.max(j));
        assert!(i != j, "a particle listed with itself");
        assert!(
            out.insert((i, j), b.separation(x[i], x[j])).is_none(),
            "pair ({i}, {j}) listed twice"
        );
    }
    out
}

#[derive(Debug, Clone)]
struct Case {
    b: SimBox,
    x: Vec<DVec3>,
    kind: Vec<u8>,
    cut: [f64; 3], // cutoff for kinds (0,0), (0,1), (1,1)
    skin: f64,
    moves: Vec<DVec3>, // unit-ish random directions
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop::array::uniform3(0.5f64..3.0),
        prop::array::uniform3(any::<bool>()),
        prop::array::uniform3(0.05f64..0.4),
        0.0f64..0.1,
        1usize..120,
    )
        .prop_flat_map(|(len, periodic, cut_frac, skin_frac, n)| {
            let minlen = len.iter().cloned().fold(f64::INFINITY, f64::min);
            // Keep cutoff + skin at most half the shortest edge.
            let scale = 0.5 * minlen / (0.4 + 0.1);
            let cut = cut_frac.map(|c| c * scale);
            let skin = skin_frac * scale;
            let b = SimBox::new(
                DVec3::new(-0.3, 0.1, 0.0),
                DVec3::new(-0.3 + len[0], 0.1 + len[1], len[2]),
                periodic,
            );
            let coord = move |a: usize| {
                let (lo, hi) = (b.lo.to_array()[a], b.hi.to_array()[a]);
                prop_oneof![
                    3 => lo..hi,
                    1 => Just(lo),
                    1 => Just(hi),
                ]
            };
            let point = (coord(0), coord(1), coord(2)).prop_map(move |(x, y, z)| b.wrap(DVec3::new(x, y, z)));
            (
                Just(b),
                prop::collection::vec(point, n),
                prop::collection::vec(0u8..2, n),
                Just(cut),
                Just(skin),
                prop::collection::vec(prop::array::uniform3(-1.0f64..1.0).prop_map(DVec3::from_array), n),
            )
        })
        .prop_map(|(b, x, kind, cut, skin, moves)| Case {
            b,
            x,
            kind,
            cut,
            skin,
            moves,
        })
}

fn cutoff_of(c: &Case) -> impl Fn(usize, usize) -> f64 + '_ {
    move |i, j| c.cut[(c.kind[i] + c.kind[j]) as usize]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn build_equals_brute_force(c in case()) {
        let cut = cutoff_of(&c);
        let maxc = c.cut.iter().cloned().fold(0.0, f64::max);
        let mut list = PairList::new(c.skin);
        list.build(&c.b, &c.x, maxc, &cut).unwrap();
        let got = listed(&list, &c.b, &c.x);
        let want = brute_pairs(&c.b, &c.x, &cut, c.skin);
        prop_assert_eq!(got.len(), list.len(), "a pair listed twice");
        prop_assert_eq!(got.keys().collect::<Vec<_>>(), want.keys().collect::<Vec<_>>());
        for (k, d) in &got {
            prop_assert!((*d - want[k]).length() <= 1e-12 * c.b.lengths().length(), "vector of {:?}: {} vs {}", k, d, want[k]);
        }
    }

    /// Displacements whose spread stays within the skin keep the list complete, and those
    /// that spread beyond it rebuild it: each particle moves by its own random step plus
    /// (half the cases) one shift common to all, up to √3 skins long, which leaves every
    /// separation as it was (short enough with the steps that each displacement is its own
    /// minimum image).
    #[test]
    fn stays_complete_below_half_skin_and_rebuilds_above(
        c in case(),
        frac in 0.0f64..1.0,
        big in any::<bool>(),
        shift in prop::option::of(prop::array::uniform3(-1.0f64..1.0)),
    ) {
        let cut = cutoff_of(&c);
        let maxc = c.cut.iter().cloned().fold(0.0, f64::max);
        let mut list = PairList::new(c.skin);
        list.build(&c.b, &c.x, maxc, &cut).unwrap();
        // Displace every particle by at most `step`: below half the skin, or well above it.
        let step = if big { c.skin * (0.6 + 2.0 * frac) + 1e-3 } else { 0.49 * c.skin * frac };
        let shift = shift.map_or(DVec3::ZERO, |s| DVec3::from_array(s) * c.skin);
        let moved: Vec<DVec3> = c.x.iter().zip(&c.moves)
            .map(|(&x, &m)| c.b.wrap(x + m.clamp_length_max(1.0) * step + shift)).collect();
        // The spread of the displacements.
        let d: Vec<DVec3> = c.x.iter().zip(&moved).map(|(&a, &b)| c.b.min_image(b - a)).collect();
        let longest = d.iter().map(|d| d.length()).fold(0.0, f64::max);
        let (lo, hi) = d.iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &d| (lo.min(d), hi.max(d)));
        let moved_far = (2.0 * longest).min((hi - lo).length()) > c.skin;
        prop_assert_eq!(list.needs_rebuild(&c.b, &moved), moved_far);
        let rebuilt = list.update(&c.b, &moved, maxc, &cut).unwrap();
        prop_assert_eq!(rebuilt, moved_far);
        let got = listed(&list, &c.b, &moved);
        if rebuilt {
            let want = brute_pairs(&c.b, &moved, &cut, c.skin);
            prop_assert_eq!(got.keys().collect::<Vec<_>>(), want.keys().collect::<Vec<_>>());
        } else {
            // Every pair within its true cutoff must still be listed.
            for (k, d) in brute_pairs(&c.b, &moved, &cut, 0.0) {
                prop_assert!(got.contains_key(&k), "pair {:?} at {} lost without rebuild", k, d.length());
            }
        }
    }
}

proptest! {
    // More cases than above: a pair the flow alone brings within its cutoff needs a narrow
    // window of positions, time and departure (256 cases missed a deliberately wrong budget).
    #![proptest_config(ProptestConfig::with_cases(4096))]

    /// The shear-aware test never lets a pair within its cutoff go unlisted: particles carried
    /// by a plane shear flow (walls across y, y not periodic) for a time `t` plus a random
    /// departure from it, with the flow's velocity, rate and time drawn so that both answers
    /// occur.
    #[test]
    fn stays_complete_in_shear_until_the_test_says_rebuild(
        c in case(),
        dir in prop::array::uniform3(-1.0f64..1.0),
        walls in (0.0f64..0.5, 0.5f64..1.0),
        shear_t in 0.0f64..1.2,
        depart in 0.0f64..0.6,
    ) {
        let mut c = c;
        c.b.periodic[1] = false;
        let cut = cutoff_of(&c);
        let maxc = c.cut.iter().cloned().fold(0.0, f64::max);
        let mut list = PairList::new(c.skin);
        list.build(&c.b, &c.x, maxc, &cut).unwrap();
        let ly = c.b.lengths().y;
        let (y0, y1) = (c.b.lo.y + walls.0 * ly, c.b.lo.y + walls.1 * ly);
        // γ̇ t = shear_t · skin / reach: the flow alone spends up to 1.2 skins.
        let dir = DVec3::from_array(dir);
        let dir = if dir.length() > 1e-3 { dir.normalize() } else { DVec3::X };
        let elapsed = 1.0;
        let rate = shear_t * c.skin / list.reach().max(1e-12);
        let shear = PlaneShear { velocity: dir * rate * (y1 - y0), y0, y1 };
        let moved: Vec<DVec3> = c.x.iter().zip(&c.moves)
            .map(|(&x, &m)| c.b.wrap(x + shear.velocity_at(x.y) * elapsed + m.clamp_length_max(1.0) * depart * c.skin))
            .collect();
        let stale = list.needs_rebuild_in_shear(&c.b, &moved, &shear, elapsed);
        // Measured over two sets apart (every third particle, the rest) and merged as
        // SphModule merges them, the departures are those of all, and the tests on them say
        // what the whole test says.
        let third = |i: usize| i.is_multiple_of(3);
        let rest = |i: usize| !i.is_multiple_of(3);
        let flow = Some((&shear, elapsed));
        let from_flow = |among: &(dyn Fn(usize) -> bool + Sync)| list.departures_from_flow_among(&c.b, &moved, (&shear, elapsed), among);
        let from_build = |among: &(dyn Fn(usize) -> bool + Sync)| list.departures_from_build_among(&c.b, &moved, among);
        let (flow_all, build_all) = (from_flow(&third).merge(from_flow(&rest)), from_build(&third).merge(from_build(&rest)));
        prop_assert_eq!(flow_all, from_flow(&|_| true));
        // The same sets as index lists.
        let thirds: Vec<usize> = (0..moved.len()).filter(|&i| third(i)).collect();
        prop_assert_eq!(list.departures_from_flow_of(&c.b, &moved, (&shear, elapsed), &thirds), from_flow(&third));
        prop_assert_eq!(list.departures_from_build_of(&c.b, &moved, &thirds), from_build(&third));
        prop_assert_eq!(build_all, from_build(&|_| true));
        prop_assert_eq!(!list.holds_in_flow(&c.b, flow, &flow_all) && !list.holds_after_build(&build_all), stale);
        prop_assert!(!list.holds_in_flow(&c.b, None, &flow_all));
        prop_assert_eq!(!list.holds_after_build(&build_all), list.needs_rebuild(&c.b, &moved));
        let rebuilt = list.update_in_shear(&c.b, &moved, maxc, &cut, &shear, elapsed).unwrap();
        prop_assert_eq!(rebuilt, stale);
        let got = listed(&list, &c.b, &moved);
        for (k, d) in brute_pairs(&c.b, &moved, &cut, 0.0) {
            prop_assert!(got.contains_key(&k), "pair {:?} at {} lost without rebuild", k, d.length());
        }
    }
}

/// In a pure shear flow the shear-aware test keeps the list where the plain one rebuilds: the
/// wall-side particles have moved by U t = 2 skins, but neighbours closed in by at most
/// (1 − σ(γ̇ t)) · reach ≈ γ̇ t · reach/2 = 0.2 skin ([`PlaneShear::min_stretch`]). It asks
/// for a rebuild once (1 − σ) · reach passes the skin, and not before.
#[test]
fn shear_aware_test_allows_for_the_flow() {
    let b = SimBox::new(DVec3::ZERO, DVec3::new(2.0, 2.0, 2.0), [true, false, true]);
    let n = 12;
    let x: Vec<DVec3> = (0..n * n * n)
        .map(|k| {
            DVec3::new((k % n) as f64, ((k / n) % n) as f64, (k / (n * n)) as f64) * (2.0 / n as f64) + 0.01
        })
        .collect();
    let (skin, cutoff) = (0.1, 0.3);
    let mut list = PairList::new(skin);
    list.build(&b, &x, cutoff, |_, _| cutoff).unwrap();
    let reach = list.reach();
    let u = 2.0 * skin; // U t after t = 1
    let shear = PlaneShear {
        velocity: DVec3::new(u, 0.0, 0.0),
        y0: 0.0,
        y1: 2.0,
    };
    let flow = |t: f64| -> Vec<DVec3> {
        x.iter()
            .map(|&p| b.wrap(p + shear.velocity_at(p.y) * t))
            .collect()
    };
    let moved = flow(1.0);
    assert!(
        shear.rate() * reach < 0.5 * skin,
        "γ̇ reach = {}",
        shear.rate() * reach
    );
    assert!(list.needs_rebuild(&b, &moved));
    assert!(!list.needs_rebuild_in_shear(&b, &moved, &shear, 1.0));
    // σ(s) = 1 − skin/reach = q solves √(1 + s²/4) − s/2 = q at s = 1/q − q.
    let q = 1.0 - skin / reach;
    let t_limit = (1.0 / q - q) / shear.rate();
    assert!(!list.needs_rebuild_in_shear(&b, &flow(0.99 * t_limit), &shear, 0.99 * t_limit));
    assert!(list.needs_rebuild_in_shear(&b, &flow(1.01 * t_limit), &shear, 1.01 * t_limit));
    // At rest it is the plain test.
    let rest = PlaneShear {
        velocity: DVec3::ZERO,
        ..shear
    };
    // Half the particles nudged by just over the skin, the others not: a rebuild. All of
    // them nudged: none.
    let nudge =
        |p: DVec3, k: usize| p + DVec3::new(if k.is_multiple_of(2) { 1.01 * skin } else { 0.0 }, 0.0, 0.0);
    let nudged: Vec<DVec3> = x.iter().enumerate().map(|(k, &p)| nudge(p, k)).collect();
    assert!(list.needs_rebuild_in_shear(&b, &nudged, &rest, 1.0));
    let all_nudged: Vec<DVec3> = x.iter().map(|&p| nudge(p, 0)).collect();
    assert!(!list.needs_rebuild_in_shear(&b, &all_nudged, &rest, 1.0));
    assert!(!list.needs_rebuild_in_shear(&b, &x, &rest, 1.0));
}

#[test]
fn refuses_cutoff_beyond_half_box() {
    let b = SimBox::new(DVec3::ZERO, DVec3::splat(1.0), [true, false, false]);
    let err = PairList::new(0.1)
        .build(&b, &[DVec3::splat(0.5)], 0.45, |_, _| 0.45)
        .unwrap_err();
    assert!(err.to_string().contains("along x"), "{err}");
}

#[test]
fn refuses_nan_position() {
    let b = SimBox::new(DVec3::ZERO, DVec3::splat(1.0), [false; 3]);
    let err = PairList::new(0.1)
        .build(&b, &[DVec3::splat(0.5), DVec3::NAN], 0.2, |_, _| 0.2)
        .unwrap_err();
    assert!(err.to_string().contains("particle 1"), "{err}");
}

/// From 4 096 particles the build scans pieces of cells on the rayon pool: the list must
/// still hold every pair within reach exactly once.
#[test]
fn a_parallel_build_equals_brute_force() {
    let b = SimBox::new(DVec3::ZERO, DVec3::new(10.0, 4.0, 10.0), [true, false, true]);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = |scale: f64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * scale
    };
    let x: Vec<DVec3> = (0..5000)
        .map(|_| DVec3::new(uniform(10.0), uniform(4.0), uniform(10.0)))
        .collect();
    let mut list = PairList::new(0.1);
    list.build(&b, &x, 0.6, |_, _| 0.6).unwrap();
    assert!(x.len() >= floc_neighbour::PARALLEL_MIN);
    let got = listed(&list, &b, &x);
    let want = brute_pairs(&b, &x, &|_, _| 0.6, 0.1);
    assert_eq!(got.len(), list.len());
    assert!(want.len() > 5 * x.len(), "{} pairs", want.len());
    assert_eq!(got.keys().collect::<Vec<_>>(), want.keys().collect::<Vec<_>>());
}
