//! Reusable index sets over a population, kept valid across removals.
//!
//! Sets are `Vec<u32>` of population indices. The population removes by
//! `swap_remove`, so after removing index `i` every set drops `i` and
//! renames the old last index to `i`. Sets are reused step to step, so the
//! hot path does not allocate.

use serde::{Deserialize, Serialize};

/// Names of the sets a system keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Set {
    /// \[M\]
    M,
    /// \[A\]
    A,
    /// \[A\]-1
    Prev,
    /// Scratch: continue set, or victims.
    S1,
    /// Scratch: drop set, or the subsumer.
    S2,
    /// The last non-empty drop set of the running action.
    LastDrop,
    /// \[M\]-1, the previous step's match set (kept only where the GA runs in \[M\]).
    PrevM,
}

/// All the index sets of one system.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sets {
    pub m: Vec<u32>,
    pub a: Vec<u32>,
    pub prev: Vec<u32>,
    pub s1: Vec<u32>,
    pub s2: Vec<u32>,
    pub last_drop: Vec<u32>,
    /// Only used where the GA runs in \[M\]: absent from a saved state while empty, so states
    /// saved before it existed load, and the default's states are unchanged.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub prev_m: Vec<u32>,
}

impl Sets {
    pub fn get(&self, s: Set) -> &Vec<u32> {
        match s {
            Set::M => &self.m,
            Set::A => &self.a,
            Set::Prev => &self.prev,
            Set::S1 => &self.s1,
            Set::S2 => &self.s2,
            Set::LastDrop => &self.last_drop,
            Set::PrevM => &self.prev_m,
        }
    }
    pub fn get_mut(&mut self, s: Set) -> &mut Vec<u32> {
        match s {
            Set::M => &mut self.m,
            Set::A => &mut self.a,
            Set::Prev => &mut self.prev,
            Set::S1 => &mut self.s1,
            Set::S2 => &mut self.s2,
            Set::LastDrop => &mut self.last_drop,
            Set::PrevM => &mut self.prev_m,
        }
    }
    /// Copies set `from` into set `to` (no allocation once sized).
    pub fn copy(&mut self, from: Set, to: Set) {
        if from == to {
            return;
        }
        let mut dst = std::mem::take(self.get_mut(to));
        dst.clear();
        dst.extend_from_slice(self.get(from));
        *self.get_mut(to) = dst;
    }
    /// \[A\] = the members `i` of \[M\] with `in_a(i)`, in \[M\]'s order. Without a branch
    /// on the test (one member in a few passes it, unpredictably): every member is written,
    /// and the length moves on only for one that passes.
    pub fn form_action_set(&mut self, in_a: impl Fn(u32) -> bool) {
        let Sets { m, a, .. } = self;
        a.clear();
        a.resize(m.len(), 0);
        let mut len = 0;
        for &i in m.iter() {
            a[len] = i;
            len += in_a(i) as usize;
        }
        a.truncate(len);
    }
    /// Splits \[A\]: the members `i` with `keeps(i)` into S1 (continue), the others into S2
    /// (drop).
    pub fn split_action_set(&mut self, keeps: impl Fn(u32) -> bool) {
        let Sets { a, s1, s2, .. } = self;
        s1.clear();
        s2.clear();
        for &i in a.iter() {
            if keeps(i) {
                s1.push(i);
            } else {
                s2.push(i);
            }
        }
    }
    /// Whether every index is below `len` (checked on load).
    pub fn valid(&self, len: usize) -> bool {
        [&self.m, &self.a, &self.prev, &self.s1, &self.s2, &self.last_drop, &self.prev_m]
            .iter()
            .all(|v| v.iter().all(|&i| (i as usize) < len))
    }
    /// Patches every set after `swap_remove(removed)` on a population whose
    /// last index was `last`.
    pub fn patch_removal(&mut self, removed: u32, last: u32) {
        for v in [
            &mut self.m,
            &mut self.a,
            &mut self.prev,
            &mut self.s1,
            &mut self.s2,
            &mut self.last_drop,
            &mut self.prev_m,
        ] {
            v.retain(|&j| j != removed);
            if removed != last {
                for j in v.iter_mut() {
                    if *j == last {
                        *j = removed;
                    }
                }
            }
        }
    }
}

/// Removes `pop[i]` by swap and patches the sets.
pub(crate) fn remove_at<T>(pop: &mut Vec<T>, sets: &mut Sets, i: usize) -> T {
    let last = pop.len() - 1;
    let cl = pop.swap_remove(i);
    sets.patch_removal(i as u32, last as u32);
    cl
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removal_patches_all_sets() {
        let mut pop = vec![10, 11, 12, 13, 14];
        let mut s = Sets { m: vec![0, 2, 4], a: vec![4, 1], prev: vec![2], ..Default::default() };
        let gone = remove_at(&mut pop, &mut s, 2);
        assert_eq!(gone, 12);
        assert_eq!(pop, vec![10, 11, 14, 13]);
        assert_eq!(s.m, vec![0, 2]); // 2 removed, 4 renamed to 2
        assert_eq!(s.a, vec![2, 1]);
        assert!(s.prev.is_empty());
        let gone = remove_at(&mut pop, &mut s, 3);
        assert_eq!(gone, 13);
        assert_eq!(s.m, vec![0, 2]);
    }
}
