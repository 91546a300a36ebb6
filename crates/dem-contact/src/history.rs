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
    /// Newton iteration from it where the scaled overlap is beyond its table.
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

/// All contact states of a run, in two forms:
///
/// - *slots* aligned with the caller's list of candidate pairs (a neighbour list, then wall
///   entries): the force loop reads and writes slot k of candidate k with no hashing, as
///   LAMMPS's `fix neigh/history` does. [`align`](Self::align) re-keys the slots when the
///   candidate list is rebuilt, carrying every touching contact over by its key (stable ids),
///   so history survives rebuilds, periodic wraps and reordering; a touching contact whose
///   pair is no longer a candidate has left contact range and is dropped.
/// - keyed states not yet aligned (a checkpoint just read), moved into slots at the next
///   [`align`](Self::align).
///
/// Iteration order is never used for physics; [`sorted`](Self::sorted) gives a canonical order
/// for checkpoints and the contact graph.
#[derive(Clone, Debug, Default)]
pub struct ContactHistory {
    pending: HashMap<PairKey, ContactState, BuildHasherDefault<IdHasher>>,
    keys: Vec<PairKey>,
    slots: Vec<ContactState>,
    /// Caller's tag of the candidate list the slots are aligned with (e.g. its build count).
    aligned_to: Option<u64>,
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

    /// Whether the slots are aligned with the candidate list tagged `tag`.
    #[inline]
    pub fn is_aligned_to(&self, tag: u64) -> bool {
        self.aligned_to == Some(tag)
    }

    /// Aligns the slots with a new candidate list (`keys` in the list's order), tagged `tag`:
    /// touching contacts keep their state by key, every other slot starts empty.
    pub fn align(&mut self, tag: u64, keys: impl Iterator<Item = PairKey>) {
        let mut carried = std::mem::take(&mut self.pending);
        for (k, s) in self.keys.iter().zip(&self.slots) {
            if s.touching {
                carried.insert(*k, *s);
            }
        }
        self.keys.clear();
        self.keys.extend(keys);
        self.slots.clear();
        self.slots.extend(
            self.keys
                .iter()
                .map(|k| carried.get(k).copied().unwrap_or_default()),
        );
        self.aligned_to = Some(tag);
    }

    /// All slots, for a force loop that splits the candidates among threads (store a state
    /// that is not touching as `ContactState::default()`, as [`set_slot`](Self::set_slot) does).
    pub fn slots_mut(&mut self) -> &mut [ContactState] {
        &mut self.slots
    }

    /// The state in slot `k` (the caller's candidate k since the last [`align`](Self::align)).
    #[inline]
    pub fn slot(&self, k: usize) -> ContactState {
        self.slots[k]
    }

    /// Stores the state of slot `k`; a state that is not touching is stored empty.
    #[inline]
    pub fn set_slot(&mut self, k: usize, state: ContactState) {
        self.slots[k] = if state.touching {
            state
        } else {
            ContactState::default()
        };
    }

    /// Empties slot `k` (its pair is out of contact range).
    #[inline]
    pub fn clear_slot(&mut self, k: usize) {
        if self.slots[k].touching {
            self.slots[k] = ContactState::default();
        }
    }

    /// Number of stored (touching) contacts.
    pub fn len(&self) -> usize {
        self.pending.len() + self.slots.iter().filter(|s| s.touching).count()
    }

    /// True when no contact is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// All contacts in key order (for checkpoints, output and the contact graph).
    pub fn sorted(&self) -> Vec<(PairKey, ContactState)> {
        let mut v: Vec<_> = self.pending.iter().map(|(k, s)| (*k, *s)).collect();
        v.extend(
            self.keys
                .iter()
                .zip(&self.slots)
                .filter(|(_, s)| s.touching)
                .map(|(k, s)| (*k, *s)),
        );
        v.sort_by_key(|e| e.0);
        v
    }

    /// Rebuilds a history from [`sorted`](Self::sorted) output (a checkpoint); the states are
    /// aligned with the candidate list at its first use.
    pub fn from_sorted(entries: &[(PairKey, ContactState)]) -> Self {
        let mut h = ContactHistory::default();
        for &(k, s) in entries {
            h.pending.insert(k, s);
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touching(x: f64) -> ContactState {
        ContactState {
            touching: true,
            xi: DVec3::new(x, 0.0, 0.0),
            contact_radius: 1e-7,
        }
    }

    #[test]
    fn align_carries_touching_contacts_by_key_and_drops_the_rest() {
        let mut h = ContactHistory::default();
        h.align(1, [(1, 2), (1, 3), (2, 3)].into_iter());
        h.set_slot(0, touching(1.0));
        h.set_slot(2, touching(3.0));
        h.set_slot(1, ContactState::default());
        assert_eq!(h.len(), 2);
        assert!(h.is_aligned_to(1) && !h.is_aligned_to(2));
        // A rebuild reorders the candidates and loses (1, 2): its contact is dropped, (2, 3)
        // keeps its state in its new slot, the new candidate starts empty.
        h.align(2, [(3, 4), (2, 3), (1, 3)].into_iter());
        assert_eq!(h.slot(1), touching(3.0));
        assert_eq!(h.slot(0), ContactState::default());
        assert_eq!(h.slot(2), ContactState::default());
        assert_eq!(h.sorted(), vec![((2, 3), touching(3.0))]);
    }

    #[test]
    fn a_checkpointed_history_is_aligned_at_first_use() {
        let h0 = vec![((1, 5), touching(2.0)), ((2, 9), touching(4.0))];
        let mut h = ContactHistory::from_sorted(&h0);
        assert_eq!(h.sorted(), h0);
        assert_eq!(h.len(), 2);
        h.align(7, [(2, 9), (1, 5), (5, 6)].into_iter());
        assert_eq!(
            (h.slot(0), h.slot(1), h.slot(2)),
            (touching(4.0), touching(2.0), ContactState::default())
        );
        assert_eq!(h.sorted(), h0);
        // A non-touching state is stored empty.
        h.set_slot(
            0,
            ContactState {
                touching: false,
                ..touching(1.0)
            },
        );
        assert_eq!(h.slot(0), ContactState::default());
        assert_eq!(h.len(), 1);
    }
}
