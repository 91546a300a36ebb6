//! Contact history owned per pair, keyed by the particles' stable ids, so it survives
//! neighbour-list rebuilds, periodic wraps and particle reordering.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// State of one contact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactState {
    /// The pair is in contact (JKR: since δ reached 0, until δ < δ_c).
    pub touching: bool,
    /// Accumulated tangential displacement ξ, m, in the contact plane.
    pub xi: DVec3,
    /// Contact radius at the last evaluation, m (0 before the first): the JKR law starts its
    /// Newton iteration from it.
    #[serde(default)]
    pub contact_radius: f64,
}

/// Key of a contact: (smaller id, larger id) for a pair of particles, or (id, WALL_BASE + k)
/// for particle `id` against wall plane k.
pub type PairKey = (u64, u64);

/// Wall planes are keyed above every particle id.
pub const WALL_BASE: u64 = u64::MAX - 16;

/// Multiply–rotate hasher for integer keys (deterministic, not DoS-resistant: keys are ids).
#[derive(Default, Clone, Copy)]
pub struct IdHasher(u64);

impl Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

/// All contact states of a run. Iteration order is never used for physics; [`sorted`](Self::sorted)
/// gives a canonical order for checkpoints.
#[derive(Clone, Debug, Default)]
pub struct ContactHistory {
    map: HashMap<PairKey, (ContactState, u64), BuildHasherDefault<IdHasher>>,
    stamp: u64,
}

impl ContactHistory {
    /// Key of the pair of ids `a`, `b` (order-free).
    #[inline]
    pub fn key(a: u64, b: u64) -> PairKey {
        if a < b {
            (a, b)
        } else {
            (b, a)
        }
    }

    /// Starts a force evaluation: states not touched until [`end_pass`](Self::end_pass) are dropped.
    pub fn begin_pass(&mut self) {
        self.stamp += 1;
    }

    /// The state of a pair (default when it has none).
    #[inline]
    pub fn get(&self, key: PairKey) -> ContactState {
        self.map.get(&key).map(|s| s.0).unwrap_or_default()
    }

    /// Stores the state of a pair evaluated in this pass (dropped when not touching).
    #[inline]
    pub fn put(&mut self, key: PairKey, state: ContactState) {
        if state.touching {
            self.map.insert(key, (state, self.stamp));
        } else {
            self.map.remove(&key);
        }
    }

    /// Ends a pass: drops the states of pairs that were not evaluated (they left contact range).
    pub fn end_pass(&mut self) {
        let stamp = self.stamp;
        self.map.retain(|_, v| v.1 == stamp);
    }

    /// Number of stored (touching) contacts.
    pub fn len(&self) -> usize {
        self.map.len()
    }

    /// True when no contact is stored.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    /// All contacts in key order (for checkpoints, output and the contact graph).
    pub fn sorted(&self) -> Vec<(PairKey, ContactState)> {
        let mut v: Vec<_> = self.map.iter().map(|(k, s)| (*k, s.0)).collect();
        v.sort_by_key(|e| e.0);
        v
    }

    /// Rebuilds a history from [`sorted`](Self::sorted) output (a checkpoint).
    pub fn from_sorted(entries: &[(PairKey, ContactState)]) -> Self {
        let mut h = ContactHistory::default();
        for &(k, s) in entries {
            h.map.insert(k, (s, 0));
        }
        h
    }
}
