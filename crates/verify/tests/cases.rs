//! Every verification case at its cheap rungs (`Mode::Quick`) must pass its documented
//! tolerance and its order and monotonicity requirements; the stability table must give the
//! expected outcome on every row.

use floc_verify::{run_group, stability::describe, stability_table, Mode};

fn check(group: &str) {
    let cases = run_group(group, Mode::Quick).unwrap_or_else(|e| panic!("case {group}: {e}"));
    assert!(!cases.is_empty());
    for c in &cases {
        let v = c.verdict();
        for r in &c.rungs {
            eprintln!(
                "case {} {}: {} error {:.3e} ({:.2} s) {}",
                c.id, c.title, r.setting, r.error, r.seconds, r.detail
            );
        }
        for (name, ok) in &c.checks {
            eprintln!("case {}: [{}] {name}", c.id, if *ok { "ok" } else { "FAILED" });
        }
        eprintln!("case {}: {}", c.id, v.line);
        assert!(v.pass, "case {} ({}): {}", c.id, c.title, v.line);
    }
}

#[test]
fn case_01_kernels() {
    check("1");
}

#[test]
fn case_02_fluid_at_rest() {
    check("2");
}

#[test]
fn case_03_couette_and_05a_viscosity() {
    check("3");
}

#[test]
fn case_04_poiseuille() {
    check("4");
}

#[test]
fn case_05b_artificial_viscosity() {
    check("5");
}

#[test]
fn case_06_hertz_impact() {
    check("6");
}

#[test]
fn case_07_jkr_curve() {
    check("7");
}

#[test]
fn case_08_damping() {
    check("8");
}

#[test]
fn case_09_tangential() {
    check("9");
}

#[test]
fn case_10_momentum() {
    check("10");
}

#[test]
fn case_11_lone_primary() {
    check("11");
}

#[test]
fn case_12_doublet() {
    check("12");
}

#[test]
fn cases_13_to_15_stability_table() {
    let rows = stability_table(true);
    let mut bad = Vec::new();
    for r in &rows {
        eprintln!(
            "{} {}: {} ({:.2} s)",
            r.case,
            r.setting,
            describe(&r.outcome),
            r.seconds
        );
        if !r.pass() {
            bad.push(format!(
                "{} {}: expected {:?}, got {}",
                r.case,
                r.setting,
                r.expect,
                describe(&r.outcome)
            ));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Where a JKR doublet holds at each Re (minutes; run by hand): measured so far, at Re = 5 from
/// Ad = 6e-2, at Re = 1.5 from 6e-3, and at Re = 50 not even at Ad = 0.6.
#[test]
#[ignore]
fn explore_sticking() {
    use floc_core::scene::{AdhesionModel, SoundSpeed};
    use floc_verify::coupled_cases::{carry, Approach};
    for (re, ad) in [(5.0, 0.6), (5.0, 6e-2), (1.5, 6e-2), (1.5, 6e-3), (50.0, 0.6)] {
        // Ten meeting times: the relative speed is γ̇ · 4 µm over a 20 µm head start.
        let gdot = re * 1e-6 / (2e-4 * 2e-4);
        let t = 10.0 * 2e-5 / (gdot * 4e-6);
        let ap = Approach {
            re,
            ad,
            c0: SoundSpeed::MachFactor(10.0),
            dy: 4e-6,
            head_start: 2e-5,
            time: t,
            hydrodynamics: floc_core::scene::Hydrodynamics::BoundaryParticles,
        };
        let r = carry(AdhesionModel::Jkr, &ap);
        eprintln!("Re {re} Ad {ad} over {t:.2e} s: {r:?}");
    }
}
