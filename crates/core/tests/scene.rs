//! Scene files: round trip, bad input, placement.

use floc_core::scene::*;
use floc_core::{build_particles, ParticleKind, Scene, SceneError};

fn key_of(e: &SceneError) -> &str {
    e.key().unwrap_or_else(|| panic!("error names no key: {e}"))
}

fn dry_box(side: f64, amount: Amount) -> Scene {
    Scene {
        domain: Domain {
            size: [side; 3],
            periodic: [true; 3],
        },
        fluid: None,
        walls: None,
        solids: Some(Solids {
            amount,
            surface_energy: SurfaceEnergy::Gamma(1e-7),
            ..Solids::default()
        }),
        ..Scene::default()
    }
}

#[test]
fn default_scene_round_trips_and_equals_the_embedded_file() {
    let s = Scene::default();
    assert_eq!(Scene::from_ron(&s.to_ron()).unwrap(), s);
    assert_eq!(
        Scene::embedded_default(),
        s,
        "scenes/shear-cell.ron must state the defaults"
    );
    let dry = dry_box(3e-5, Amount::VolumeFraction(0.1));
    assert_eq!(Scene::from_ron(&dry.to_ron()).unwrap(), dry);
}

#[test]
fn reference_cell_derived_quantities() {
    let d = Scene::default().validate().unwrap();
    assert!((d.re.unwrap() - 15.0).abs() < 1e-9);
    assert!((d.ad.unwrap() - 6e-4).abs() < 1e-15);
    // γ = Ad μ²/(d ρp) = 6e-4 · 1e-6 / 6e-3 = 1e-7 J/m², the LAMMPS reference value.
    assert!((d.surface_energy - 1e-7).abs() < 1e-20);
    // U = Re μ/(ρ H) = 0.075 m/s, Ma = U/c0.
    assert!((d.top_velocity - 0.075).abs() < 1e-15 && (d.mach.unwrap() - 0.075).abs() < 1e-15);
    // The LAMMPS reference cell: 7 × 18 × 7 fluid, 3 layers per wall, 157 solids = 1333.
    assert_eq!(
        (d.counts.fluid, d.counts.wall, d.counts.solid, d.counts.total),
        (882, 294, 157, 1333)
    );
    assert_eq!(d.wall_layers, 3);
    assert!(d.warnings.is_empty());
}

#[test]
fn unknown_key_is_named() {
    let e = Scene::from_ron("(nmae: \"x\")").unwrap_err().to_string();
    assert!(e.contains("nmae"), "{e}");
    let e = Scene::from_ron("(solids: Some((diamter: 1e-6)))")
        .unwrap_err()
        .to_string();
    assert!(e.contains("diamter"), "{e}");
}

#[test]
fn impossible_values_name_key_and_bound() {
    let mut s = Scene::default();
    s.solids.as_mut().unwrap().diameter = -6e-6;
    let e = s.validate().unwrap_err();
    assert_eq!(key_of(&e), "solids.diameter");
    assert!(e.to_string().contains("> 0"), "{e}");

    let mut s = Scene::default();
    s.fluid.as_mut().unwrap().viscosity = 0.0;
    assert_eq!(key_of(&s.validate().unwrap_err()), "fluid.viscosity");

    let mut s = Scene::default();
    s.solids.as_mut().unwrap().amount = Amount::VolumeFraction(0.5);
    let e = s.validate().unwrap_err();
    assert_eq!(key_of(&e), "solids.amount");
    assert!(e.to_string().contains("0.38"), "{e}");

    let mut s = Scene::default();
    s.solids.as_mut().unwrap().poisson_ratio = 0.5;
    assert_eq!(key_of(&s.validate().unwrap_err()), "solids.poisson_ratio");

    let mut s = Scene::default();
    s.walls.as_mut().unwrap().layers = Some(2);
    let e = s.validate().unwrap_err();
    assert_eq!(key_of(&e), "walls.layers");
    assert!(e.to_string().contains("needs 3"), "{e}");

    let mut s = Scene::default();
    s.domain.periodic = [true, true, true];
    assert_eq!(key_of(&s.validate().unwrap_err()), "domain.periodic");

    let s = Scene {
        fluid: None,
        solids: None,
        ..Scene::default()
    };
    assert!(s.validate().is_err());
}

#[test]
fn lattice_that_cannot_tile_is_refused() {
    let mut s = Scene::default();
    s.fluid.as_mut().unwrap().spacing = 2.0e-4; // box is 7.5e-5 wide
    let e = s.validate().unwrap_err();
    assert_eq!(key_of(&e), "fluid.spacing");
    assert!(e.to_string().contains("tile"), "{e}");
}

#[test]
fn lattice_tiles_the_periodic_box_exactly() {
    for sc in [1.0e-5, 1.11e-5, 1.3e-5, 1.5e-5] {
        let mut s = Scene::default();
        s.fluid.as_mut().unwrap().spacing = sc;
        s.sph.support = Support::Ratio(2.34);
        let d = s.validate().unwrap();
        let lat = d.lattice.unwrap();
        for a in 0..3 {
            let n = lat.cells[a] as f64;
            assert!(
                (n * lat.spacing[a] - s.domain.size[a]).abs() < 1e-15,
                "axis {a} at sc {sc}"
            );
            // Rounding to the nearest tiling moves the spacing by at most half a cell.
            assert!((lat.spacing[a] - sc).abs() <= 0.5 * sc / n * 1.0000001 + 1e-18);
        }
        let store = build_particles(&s, &d).unwrap();
        assert_eq!(store.count(ParticleKind::Fluid), d.counts.fluid);
        assert_eq!(store.count(ParticleKind::Wall), d.counts.wall);
        // Wall thickness reaches the kernel support.
        assert!(d.wall_layers as f64 * lat.spacing[1] >= d.support.unwrap());
    }
}

#[test]
fn mach_above_a_tenth_is_warned() {
    let mut s = Scene::default();
    s.walls.as_mut().unwrap().top = TopWall::Reynolds(150.0);
    let d = s.validate().unwrap();
    assert!((d.mach.unwrap() - 0.75).abs() < 1e-12);
    assert!(d.warnings.iter().any(|w| w.contains("Mach")));
    s.sph.sound_speed = SoundSpeed::MachFactor(10.0);
    let d = s.validate().unwrap();
    assert!((d.mach.unwrap() - 0.1).abs() < 1e-12 && !d.warnings.iter().any(|w| w.contains("Mach")));
}

#[test]
fn placement_is_seeded_non_overlapping_and_inside_the_walls() {
    let s = Scene::default();
    let d = s.validate().unwrap();
    let a = build_particles(&s, &d).unwrap();
    let b = build_particles(&s, &d).unwrap();
    assert_eq!(a, b, "same seed, same particles");
    let other = Scene {
        seed: s.seed + 1,
        ..s.clone()
    };
    assert_ne!(build_particles(&other, &d).unwrap().position, a.position);

    let solids = a.indices_of(ParticleKind::Solid);
    assert_eq!(solids.len(), 157);
    let dia = s.solids.as_ref().unwrap().diameter;
    for (k, &i) in solids.iter().enumerate() {
        let y = a.position[i].y;
        assert!(y >= dia && y <= s.domain.size[1] - dia, "solid {i} at y = {y}");
        for &j in &solids[k + 1..] {
            let r = d.sim_box.separation(a.position[i], a.position[j]).length();
            assert!(r >= dia, "solids {i} and {j} overlap: {r}");
        }
    }
}

#[test]
fn volume_fraction_gives_a_count_and_a_jam_is_an_error() {
    let s = dry_box(3e-5, Amount::VolumeFraction(0.2));
    let d = s.validate().unwrap();
    let vp = std::f64::consts::PI * 6e-6f64.powi(3) / 6.0;
    assert_eq!(d.solid_count, (0.2 * 2.7e-14 / vp).round() as usize);
    assert!((d.solid_volume_fraction - 0.2).abs() < 0.5 * vp / 2.7e-14);
    let store = build_particles(&s, &d).unwrap();
    assert_eq!(store.len(), d.solid_count);

    let s = dry_box(3e-5, Amount::VolumeFraction(0.37));
    let d = s.validate().unwrap();
    let e = build_particles(&s, &d).unwrap_err();
    assert_eq!(key_of(&e), "solids.amount");
    assert!(e.to_string().contains("jammed"), "{e}");
}

/// Every leaf key of the scene model, as a dotted path (enum values are leaves).
fn leaf_keys(v: &serde_json::Value, prefix: &str, out: &mut Vec<String>) {
    if let serde_json::Value::Object(m) = v {
        let is_variant = m.len() == 1 && m.keys().next().unwrap().starts_with(char::is_uppercase);
        if !is_variant {
            for (k, v) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaf_keys(v, &p, out);
            }
            return;
        }
    }
    out.push(prefix.to_string());
}

#[test]
fn every_scene_key_is_documented() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/scenes.md")).unwrap();
    let mut keys = Vec::new();
    leaf_keys(&serde_json::to_value(Scene::default()).unwrap(), "", &mut keys);
    assert!(keys.len() > 40, "{keys:?}");
    let missing: Vec<_> = keys.iter().filter(|k| !doc.contains(&format!("`{k}`"))).collect();
    assert!(missing.is_empty(), "docs/scenes.md lacks {missing:?}");
}
