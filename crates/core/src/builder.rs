//! Scene builder: turns a validated scene into particles.
//!
//! - Fluid: a lattice of `cells` with particles at cell centres, (i + ½)·spacing, so it tiles
//!   the periodic axes exactly and the outermost fluid layers sit half a spacing from y = 0, H.
//! - Walls: `layers` rigid layers continuing the lattice below y = 0 and above y = H, so the
//!   wall planes y = 0 and y = H lie midway between wall and fluid layers. The top wall moves
//!   with (U, 0, 0), its particles with it. Fluid and walls start at rest density ρ0, fluid at rest.
//! - Solids: random sequential addition from the portable seeded generator; no two overlap
//!   (centre distance ≥ d), and with walls every centre keeps one diameter from each wall plane.
//!   They are laid over the fluid lattice (no fluid particle is removed), as in the reference
//!   LAMMPS input, since a primary (6 µm) is smaller than one lattice cell (≈11 µm).

use std::collections::HashMap;
use std::f64::consts::PI;

use glam::DVec3;

use crate::derived::Derived;
use crate::error::SceneError;
use crate::particles::{Particle, ParticleKind, ParticleStore};
use crate::rng::PortableRng;
use crate::scene::{InitialFlow, Placement, Scene};

/// Attempts per primary before placement gives up.
pub const PLACEMENT_TRIES: usize = 20_000;

/// Builds the particles of a scene. `derived` must come from `scene.validate()`.
///
/// Fails only when the solids cannot be placed without overlap (a dense request whose random
/// packing jams); the error names `solids.amount` and how many were placed.
pub fn build_particles(scene: &Scene, derived: &Derived) -> Result<ParticleStore, SceneError> {
    let mut store = ParticleStore::default();
    if let (Some(f), Some(lat)) = (&scene.fluid, &derived.lattice) {
        let [nx, ny, nz] = lat.cells;
        let [dx, dy, dz] = lat.spacing;
        let mass = f.density * lat.cell_volume();
        let base = Particle {
            kind: ParticleKind::Fluid,
            position: DVec3::ZERO,
            velocity: DVec3::ZERO,
            mass,
            radius: 0.0,
            density: f.density,
        };
        let at = |i: u32, y: f64, k: u32| DVec3::new((i as f64 + 0.5) * dx, y, (k as f64 + 0.5) * dz);
        let couette = f.initial == InitialFlow::Couette && scene.walls.is_some();
        for j in 0..ny {
            let y = (j as f64 + 0.5) * dy;
            let u = if couette {
                derived.top_velocity * y / scene.domain.size[1]
            } else {
                0.0
            };
            for k in 0..nz {
                for i in 0..nx {
                    store.push(Particle {
                        position: at(i, y, k),
                        velocity: DVec3::new(u, 0.0, 0.0),
                        ..base
                    });
                }
            }
        }
        if scene.walls.is_some() {
            let top = DVec3::new(derived.top_velocity, 0.0, 0.0);
            let h = scene.domain.size[1];
            for (y0, sign, v) in [(0.0, -1.0, DVec3::ZERO), (h, 1.0, top)] {
                for layer in 0..derived.wall_layers {
                    let y = y0 + sign * (layer as f64 + 0.5) * dy;
                    for k in 0..nz {
                        for i in 0..nx {
                            store.push(Particle {
                                kind: ParticleKind::Wall,
                                position: at(i, y, k),
                                velocity: v,
                                ..base
                            });
                        }
                    }
                }
            }
        }
    }
    if let Some(so) = &scene.solids {
        let (positions, velocities) = match &so.placement {
            Placement::Random => {
                let (x, mut rng) = place_solids(scene, derived)?;
                // Random directions, uniform on the sphere, from the same stream after placement.
                let couette = scene.walls.is_some()
                    && scene
                        .fluid
                        .as_ref()
                        .is_some_and(|f| f.initial == InitialFlow::Couette);
                let h = scene.domain.size[1];
                let v = x
                    .iter()
                    .map(|p| {
                        let flow = if couette {
                            DVec3::new(derived.top_velocity * p.y / h, 0.0, 0.0)
                        } else {
                            DVec3::ZERO
                        };
                        let z = rng.uniform_in(-1.0, 1.0);
                        let phi = rng.uniform_in(0.0, 2.0 * PI);
                        let s = (1.0 - z * z).sqrt();
                        flow + DVec3::new(s * phi.cos(), s * phi.sin(), z) * so.initial_speed
                    })
                    .collect();
                (x, v)
            }
            Placement::Explicit(list) => (
                list.iter()
                    .map(|p| derived.sim_box.wrap(DVec3::from_array(p.position)))
                    .collect(),
                list.iter()
                    .map(|p| DVec3::from_array(p.velocity))
                    .collect::<Vec<_>>(),
            ),
        };
        let r = so.diameter / 2.0;
        let mass = so.density * PI * so.diameter.powi(3) / 6.0;
        // Solids carry an SPH density as boundary particles; without fluid, their own.
        let density = scene.fluid.as_ref().map_or(so.density, |f| f.density);
        for (p, v) in positions.into_iter().zip(velocities) {
            store.push(Particle {
                kind: ParticleKind::Solid,
                position: p,
                velocity: v,
                mass,
                radius: r,
                density,
            });
        }
    }
    Ok(store)
}

/// Random sequential addition of `derived.solid_count` spheres of diameter d.
fn place_solids(scene: &Scene, derived: &Derived) -> Result<(Vec<DVec3>, PortableRng), SceneError> {
    let so = scene.solids.as_ref().expect("called with solids");
    let d = so.diameter;
    let n = derived.solid_count;
    let b = &derived.sim_box;
    let (lo, hi) = (b.lo.to_array(), b.hi.to_array());
    let mut range = [(0.0, 0.0); 3];
    for a in 0..3 {
        range[a] = if a == 1 && scene.walls.is_some() {
            (d, scene.domain.size[1] - d)
        } else if b.periodic[a] {
            (lo[a], hi[a])
        } else {
            (lo[a] + d / 2.0, hi[a] - d / 2.0)
        };
    }
    let mut rng = PortableRng::new(scene.seed);
    let mut placed: Vec<DVec3> = Vec::with_capacity(n);
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    // Hash grid with cells of at least d per axis (m cells tile a periodic axis exactly), so an
    // overlap can only come from the 27 surrounding cells, wrapped along periodic axes.
    let len = b.lengths().to_array();
    let m: [i64; 3] = std::array::from_fn(|a| ((len[a] / d).floor() as i64).max(1));
    let cell_of = |p: DVec3| -> [i64; 3] {
        let p = p.to_array();
        std::array::from_fn(|a| {
            let c = ((p[a] - lo[a]) / (len[a] / m[a] as f64)).floor() as i64;
            if b.periodic[a] {
                c.clamp(0, m[a] - 1)
            } else {
                c
            }
        })
    };
    let d2 = d * d;
    for _ in 0..n {
        let mut ok = None;
        for _ in 0..PLACEMENT_TRIES {
            let p = b.wrap(DVec3::new(
                rng.uniform_in(range[0].0, range[0].1),
                rng.uniform_in(range[1].0, range[1].1),
                rng.uniform_in(range[2].0, range[2].1),
            ));
            let c = cell_of(p);
            let overlaps = neighbour_keys(c, m, b.periodic).any(|key| {
                grid.get(&key).is_some_and(|list| {
                    list.iter()
                        .any(|&q| b.separation(p, placed[q]).length_squared() < d2)
                })
            });
            if !overlaps {
                ok = Some((p, c));
                break;
            }
        }
        let Some((p, c)) = ok else {
            return Err(SceneError::invalid(
                "solids.amount",
                format!("{n} primaries (volume fraction {:.4})", derived.solid_volume_fraction),
                format!(
                    "random placement jammed after {} primaries ({PLACEMENT_TRIES} tries for the next); lower the count or fraction",
                    placed.len()
                ),
            ));
        };
        grid.entry(c).or_default().push(placed.len());
        placed.push(p);
    }
    Ok((placed, rng))
}

/// The (up to 27) grid keys around cell `c`, wrapped along periodic axes.
fn neighbour_keys(c: [i64; 3], m: [i64; 3], periodic: [bool; 3]) -> impl Iterator<Item = [i64; 3]> {
    (0..27).map(move |k| {
        let o = [k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1];
        std::array::from_fn(|a| {
            let v = c[a] + o[a];
            if periodic[a] {
                v.rem_euclid(m[a])
            } else {
                v
            }
        })
    })
}
