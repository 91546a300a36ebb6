//! The particle store: every particle of a run, fluid, wall and solid, as a struct of arrays.
//!
//! Index `i` addresses the same particle in every array. Indices change when particles are
//! removed (swap-remove) or reordered; the `id` of a particle never does, so anything that
//! must outlive a reordering (contact histories, output) keys on ids.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// What a particle is, which decides which forces act on it (model §3–§5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ParticleKind {
    /// Weakly compressible SPH liquid particle; integrated in time.
    Fluid,
    /// Frozen SPH boundary particle. Its `velocity` is the wall velocity and enters every
    /// velocity difference; its position is never updated.
    Wall,
    /// DEM primary particle (sphere of `radius`); with `coupling.hydrodynamics:
    /// BoundaryParticles` also a moving SPH boundary particle for the fluid.
    Solid,
}

/// Stable identifier of a particle, unique within a store for its whole life.
pub type ParticleId = u64;

/// One particle's data, used to add a particle to a [`ParticleStore`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    /// What the particle is.
    pub kind: ParticleKind,
    /// Position, m.
    pub position: DVec3,
    /// Velocity, m/s (for walls: the wall velocity).
    pub velocity: DVec3,
    /// Mass, kg.
    pub mass: f64,
    /// Sphere radius, m (0 for SPH particles).
    pub radius: f64,
    /// Density, kg/m³ (SPH density for fluid and wall, material density for solids).
    pub density: f64,
}

/// Struct-of-arrays particle data (salva style): one `Vec` a field, all of length [`len`](Self::len).
///
/// ```
/// use floc_core::{Particle, ParticleKind, ParticleStore};
/// use glam::DVec3;
/// let mut store = ParticleStore::default();
/// let p = Particle { kind: ParticleKind::Fluid, position: DVec3::ZERO, velocity: DVec3::ZERO,
///                    mass: 1.0e-12, radius: 0.0, density: 1000.0 };
/// let a = store.push(p);
/// let b = store.push(Particle { position: DVec3::X, ..p });
/// store.swap_remove(0);
/// assert_eq!(store.len(), 1);
/// assert_eq!(store.index_of(b), Some(0));
/// assert_eq!(store.index_of(a), None);
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ParticleStore {
    /// Particle kind.
    pub kind: Vec<ParticleKind>,
    /// Stable id.
    pub id: Vec<ParticleId>,
    /// Position, m.
    pub position: Vec<DVec3>,
    /// Velocity, m/s.
    pub velocity: Vec<DVec3>,
    /// Angular velocity, rad/s (only solids rotate; zero for SPH particles).
    pub angular_velocity: Vec<DVec3>,
    /// Mass, kg.
    pub mass: Vec<f64>,
    /// Radius, m (0 for SPH particles).
    pub radius: Vec<f64>,
    /// Density, kg/m³.
    pub density: Vec<f64>,
    /// Density rate dρ/dt, kg/(m³·s) (continuity equation, model §3).
    pub density_rate: Vec<f64>,
    /// Next id to hand out; ids are never reused.
    next_id: ParticleId,
}

impl ParticleStore {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when the store holds no particle.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Adds a particle at the end and returns its new id.
    pub fn push(&mut self, p: Particle) -> ParticleId {
        let id = self.next_id;
        self.next_id += 1;
        self.kind.push(p.kind);
        self.id.push(id);
        self.position.push(p.position);
        self.velocity.push(p.velocity);
        self.angular_velocity.push(DVec3::ZERO);
        self.mass.push(p.mass);
        self.radius.push(p.radius);
        self.density.push(p.density);
        self.density_rate.push(0.0);
        id
    }

    /// Removes the particle at `index`, moving the last particle into its place.
    /// Ids of every other particle are unchanged. Panics if `index` is out of bounds,
    /// like `Vec::swap_remove`.
    pub fn swap_remove(&mut self, index: usize) {
        self.kind.swap_remove(index);
        self.id.swap_remove(index);
        self.position.swap_remove(index);
        self.velocity.swap_remove(index);
        self.angular_velocity.swap_remove(index);
        self.mass.swap_remove(index);
        self.radius.swap_remove(index);
        self.density.swap_remove(index);
        self.density_rate.swap_remove(index);
    }

    /// Current index of the particle with id `id`, if it is still in the store. O(n).
    pub fn index_of(&self, id: ParticleId) -> Option<usize> {
        self.id.iter().position(|&x| x == id)
    }

    /// Number of particles of a kind.
    pub fn count(&self, kind: ParticleKind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }

    /// Indices of the particles of a kind, in store order.
    pub fn indices_of(&self, kind: ParticleKind) -> Vec<usize> {
        (0..self.len()).filter(|&i| self.kind[i] == kind).collect()
    }

    /// Checks that every array has the same length (an invariant every method keeps; useful
    /// after deserialising a store from a checkpoint).
    pub fn is_consistent(&self) -> bool {
        let n = self.id.len();
        [
            self.kind.len(),
            self.position.len(),
            self.velocity.len(),
            self.angular_velocity.len(),
            self.mass.len(),
            self.radius.len(),
            self.density.len(),
            self.density_rate.len(),
        ]
        .iter()
        .all(|&l| l == n)
            && self.id.iter().all(|&id| id < self.next_id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fluid(x: f64) -> Particle {
        Particle {
            kind: ParticleKind::Fluid,
            position: DVec3::new(x, 0.0, 0.0),
            velocity: DVec3::ZERO,
            mass: 1.0,
            radius: 0.0,
            density: 1000.0,
        }
    }

    #[test]
    fn ids_stay_stable_through_removal_and_are_never_reused() {
        let mut s = ParticleStore::default();
        let ids: Vec<_> = (0..5).map(|i| s.push(fluid(i as f64))).collect();
        s.swap_remove(1);
        s.swap_remove(0);
        for (k, &id) in ids.iter().enumerate() {
            match s.index_of(id) {
                Some(i) => assert_eq!(s.position[i].x, k as f64, "id {id} points at wrong data"),
                None => assert!(k == 0 || k == 1),
            }
        }
        let new = s.push(fluid(9.0));
        assert!(!ids.contains(&new));
        assert!(s.is_consistent());
        assert_eq!(s.count(ParticleKind::Fluid), 4);
    }
}
