//! The match sets of recent inputs, kept in step with the population, so that forming \[M\]
//! for an input seen before reads a bitset instead of every classifier's key.
//!
//! A grid world shows a learner few distinct inputs (one per cell and state bits), again
//! and again, while the population changes by a few classifiers per step. For each
//! remembered input, [`MatchMemo`] holds a bitset over population indices: bit `i` is
//! whether classifier `i`'s key matches it. Every change of the keys is mirrored: a
//! classifier pushed at the end sets its bit in each bitset (one key test per remembered
//! input), a removal by swap moves the last classifier's bit to the freed index, and a
//! rebuild of the keys forgets everything. Forming \[M\] from a bitset gives the indices in
//! ascending order, as the scan does, so \[M\] (and everything drawn from it) is the scan's,
//! element for element.
//!
//! Only used while every key decides its matches alone ([`Condition::key_decides`]), with
//! inputs told apart by [`Condition::input_digest`].

use std::borrow::Borrow;
use std::collections::HashMap;

use crate::condition::Condition;

/// How many inputs are remembered at most (the one remembered longest is forgotten first).
/// A choice of speed only, no figure depends on it: room for many times a maze's cells
/// (each with its state bits), few enough that the upkeep per push or removal (one key
/// test or one bit move per remembered input) stays well below a scan.
pub(crate) const CAPACITY: usize = 512;

/// The match sets of recent inputs (see the module docs). A cache: never saved, never part
/// of equality.
#[derive(Clone, Debug)]
pub(crate) struct MatchMemo<C: Condition> {
    /// The remembered inputs' digests, to their slot.
    slots: HashMap<u64, usize>,
    /// Per slot: the digest, the input, and the bitset over population indices.
    digests: Vec<u64>,
    inputs: Vec<C::Owned>,
    bits: Vec<Vec<u64>>,
    /// The slot the next new input takes once every slot is used.
    next: usize,
}

impl<C: Condition> Default for MatchMemo<C> {
    fn default() -> Self {
        Self { slots: HashMap::new(), digests: Vec::new(), inputs: Vec::new(), bits: Vec::new(), next: 0 }
    }
}

impl<C: Condition> PartialEq for MatchMemo<C> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<C: Condition> MatchMemo<C> {
    /// Forgets every input (the keys were rebuilt, or a key no longer decides).
    pub(crate) fn clear(&mut self) {
        self.slots.clear();
        self.digests.clear();
        self.inputs.clear();
        self.bits.clear();
        self.next = 0;
    }

    /// The bitset of the input of digest `d`, if remembered.
    #[inline]
    pub(crate) fn get(&self, d: u64) -> Option<&[u64]> {
        self.slots.get(&d).map(|&s| &self.bits[s][..])
    }

    /// Remembers `x` (of digest `d`, not remembered yet), whose match set over a population
    /// of `len` classifiers is `m` (ascending indices).
    pub(crate) fn remember(&mut self, d: u64, x: &C::Input, m: &[u32], len: usize) {
        let slot = if self.digests.len() < CAPACITY {
            self.digests.push(d);
            self.inputs.push(C::Owned::default());
            self.bits.push(Vec::new());
            self.digests.len() - 1
        } else {
            let s = self.next;
            self.next = (s + 1) % CAPACITY;
            self.slots.remove(&self.digests[s]);
            self.digests[s] = d;
            s
        };
        self.slots.insert(d, slot);
        C::store(x, &mut self.inputs[slot]);
        let bits = &mut self.bits[slot];
        bits.clear();
        bits.resize(len.div_ceil(64), 0);
        for &i in m {
            bits[i as usize / 64] |= 1 << (i % 64);
        }
    }

    /// Whether every remembered match set is, bit for bit, what testing `keys` gives (and
    /// nothing is remembered unless every key decides its matches).
    #[cfg(test)]
    pub(crate) fn agrees(&self, keys: &[C::Key], all_decide: bool) -> bool {
        (all_decide || self.digests.is_empty())
            && self.slots.len() == self.digests.len()
            && self.digests.iter().enumerate().all(|(s, d)| {
                let (bits, x) = (&self.bits[s], Borrow::<C::Input>::borrow(&self.inputs[s]));
                let bit = |i: usize| bits.get(i / 64).is_some_and(|w| w >> (i % 64) & 1 == 1);
                self.slots.get(d) == Some(&s)
                    && C::input_digest(x) == Some(*d)
                    && (0..bits.len() * 64).all(|i| bit(i) == keys.get(i).is_some_and(|k| C::key_may_match(k, x)))
            })
    }

    /// How many inputs are remembered.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.digests.len()
    }

    /// Classifier `i` (the population's last) with key `key` was added.
    pub(crate) fn pushed(&mut self, i: usize, key: &C::Key) {
        let (w, b) = (i / 64, i % 64);
        for (bits, x) in self.bits.iter_mut().zip(&self.inputs) {
            if bits.len() <= w {
                bits.resize(w + 1, 0);
            }
            bits[w] |= (C::key_may_match(key, Borrow::<C::Input>::borrow(x)) as u64) << b;
        }
    }

    /// Classifier `i` was removed and the last one, `last`, took its index.
    pub(crate) fn removed(&mut self, i: usize, last: usize) {
        for bits in &mut self.bits {
            let hit = bits[last / 64] >> (last % 64) & 1;
            bits[last / 64] &= !(1 << (last % 64));
            if i != last {
                bits[i / 64] = bits[i / 64] & !(1 << (i % 64)) | hit << (i % 64);
            }
        }
    }
}
