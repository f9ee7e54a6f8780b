//! Pairs in an encounter: they have touched (a friction collision, a contact
//! the paper's eq. (1) turned down, or a touch without approach) and have
//! not yet separated. Such a pair is no contact again until it has: the
//! straight path of a step is only the secant of the exact response, so
//! after an outcome computed at the velocities of contact the secants of a
//! separating pair may still approach, and re-detecting them would repeat the
//! collision at the same instant (docs/model.md section 5).
//! Pairs are keyed by storage slot, and follow the particles when storage is
//! reordered (`remap`): a checkpoint names them by particle id.

use crate::periodic::{PeriodicBox, Vec3};
use std::collections::BTreeSet;

#[derive(Debug, Default)]
pub struct Encounters {
    /// Storage slots (lower first).
    pairs: BTreeSet<(u32, u32)>,
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

impl Encounters {
    pub fn contains(&self, i: usize, j: usize) -> bool {
        !self.pairs.is_empty() && self.pairs.contains(&key(i as u32, j as u32))
    }

    pub fn insert(&mut self, i: usize, j: usize) {
        self.pairs.insert(key(i as u32, j as u32));
    }

    /// The pairs by particle id (`id` maps slots to ids), for a checkpoint.
    pub fn id_pairs(&self, id: &[u32]) -> Vec<(u32, u32)> {
        self.pairs
            .iter()
            .map(|&(a, b)| key(id[a as usize], id[b as usize]))
            .collect()
    }

    /// The encounters of id pairs, for particles stored with ids `id`; pairs
    /// naming an id not stored are left out.
    pub fn from_id_pairs(pairs: &[(u32, u32)], id: &[u32]) -> Encounters {
        let slot: std::collections::HashMap<u32, u32> =
            id.iter().enumerate().map(|(k, &i)| (i, k as u32)).collect();
        Encounters {
            pairs: pairs
                .iter()
                .filter_map(|(a, b)| Some(key(*slot.get(a)?, *slot.get(b)?)))
                .collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Storage was reordered: `new_slot` gives each old slot's new one, or
    /// None for a particle no longer stored (absorbed), whose pairs end.
    pub fn remap(&mut self, new_slot: impl Fn(u32) -> Option<u32>) {
        if self.pairs.is_empty() {
            return;
        }
        self.pairs = std::mem::take(&mut self.pairs)
            .into_iter()
            .filter_map(|(a, b)| Some(key(new_slot(a)?, new_slot(b)?)))
            .collect();
    }

    /// Ends the encounters of pairs that are now apart.
    pub fn prune(&mut self, pos: &[Vec3], diameter: &[f64], bx: &PeriodicBox) {
        self.pairs.retain(|&(a, b)| {
            let (i, j) = (a as usize, b as usize);
            let contact = 0.5 * (diameter[i] + diameter[j]);
            bx.min_image(&pos[i], &pos[j]).norm_squared() <= contact * contact
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_follow_storage_and_leave_when_apart_or_gone() {
        let bx = PeriodicBox::new(1e-3);
        let mut e = Encounters::default();
        e.insert(3, 1);
        e.insert(1, 2);
        e.insert(0, 2);
        assert!(e.contains(1, 3) && e.contains(3, 1));
        // Slots 0 <-> 3 swap, 2 is absorbed.
        e.remap(|s| [Some(3), Some(1), None, Some(0)][s as usize]);
        assert_eq!(e.len(), 1);
        assert!(e.contains(0, 1));
        let id = [10, 11];
        assert_eq!(e.id_pairs(&id), vec![(10, 11)]);
        assert!(Encounters::from_id_pairs(&[(11, 10), (10, 12)], &id).contains(0, 1));
        let pos = [
            Vec3::new(1e-6, 0.0, 0.0),
            Vec3::new(1e-3 - 2e-6, 0.0, 0.0), // across the periodic face
        ];
        e.prune(&pos, &[5e-6; 2], &bx);
        assert!(e.contains(0, 1));
        e.prune(&[pos[0], Vec3::new(5e-4, 0.0, 0.0)], &[5e-6; 2], &bx);
        assert!(e.is_empty());
    }
}
