//! Conditions: the [`Condition`] trait, ternary strings over packed bit
//! masks ([`Ternary`] matched against [`BitInput`]) and unordered-bound real
//! intervals ([`Interval`] matched against `[f64]`).

use std::borrow::Borrow;
use std::fmt;

use rand::Rng as _;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The one random generator type every system uses (seeded, serialisable,
/// so a saved state resumes bit-identically).
pub type Rng = rand_pcg::Pcg64Mcg;

/// Which crossover a system asks of its conditions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CrossoverKind {
    /// One point chosen uniformly over the alleles (ZCS, TCS, X-TCS).
    OnePoint,
    /// Two points (Butz & Wilson 2001 XCS).
    TwoPoint,
}

/// The parameters of the condition operators, copied from a system's config (and saved
/// with the system's state).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OperatorParams {
    /// P#: probability of `#` per position when covering or creating a random
    /// ternary condition.
    pub p_hash: f64,
    /// C_max: the largest spread on each side of the input when covering an
    /// interval.
    pub c_max: f64,
    /// mu: mutation probability per allele.
    pub mu: f64,
    /// m: the fixed step of interval mutation.
    pub mutation_step: f64,
}

/// A condition over some input type: what a classifier matches.
///
/// Implementations must keep `cover(x)` matching `x` and `a.subsumes(b)`
/// implying that `a` matches everything `b` matches; the crate's tests check
/// both as properties for every implementation.
pub trait Condition:
    Clone + fmt::Debug + PartialEq + fmt::Display + Serialize + DeserializeOwned + Send + 'static
{
    /// The input the condition is matched against.
    type Input: ?Sized;
    /// An owned copy of an input (kept for niche mutation on `\[A\]-1`).
    type Owned: Clone + fmt::Debug + Default + PartialEq + Serialize + DeserializeOwned + Send + Borrow<Self::Input>;
    /// Short name used in saved-state headers (`ternary`, `interval`).
    const KIND: &'static str;

    /// Number of positions (bits or reals) of an input.
    fn input_len(x: &Self::Input) -> usize;
    /// Checks an input is acceptable (e.g. reals inside [0, 1]); the message
    /// says why not.
    fn check_input(x: &Self::Input) -> Result<(), String>;
    /// Copies `x` into `into`, reusing its storage.
    fn store(x: &Self::Input, into: &mut Self::Owned);
    /// Number of input positions this condition covers.
    fn len(&self) -> usize;
    /// Whether the condition has no positions.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Whether the condition matches `x` (lengths are checked by the systems).
    fn matches(&self, x: &Self::Input) -> bool;
    /// A small copy of the part of the condition that decides most matches. The accuracy-based
    /// core keeps one per classifier in a dense array beside the population, so forming
    /// \[M\] reads a few bytes per classifier instead of the whole classifier.
    type Key: Copy + fmt::Debug + PartialEq + Send + 'static;
    /// This condition's key. Conditions that are equal have equal keys.
    fn key(&self) -> Self::Key;
    /// Whether the key alone decides every match of its condition ([`Self::key_may_match`]
    /// is then exactly [`Self::matches`]).
    fn key_decides(key: &Self::Key) -> bool;
    /// `false` when the condition of this key cannot match `x`; when the key decides, exactly
    /// whether it matches.
    fn key_may_match(key: &Self::Key, x: &Self::Input) -> bool;
    /// A digest of `x` such that two inputs (of one length) with equal digests are matched
    /// alike by every key that decides its matches ([`Self::key_decides`]); `None` (the
    /// default) where there is none. The accuracy-based core remembers the match sets of
    /// recent inputs by it.
    fn input_digest(_x: &Self::Input) -> Option<u64> {
        None
    }
    /// A digest of a key: equal keys have equal digests (the default, 0, is one). The
    /// accuracy-based core looks for an identical classifier among the keys of equal digest.
    fn key_digest(_key: &Self::Key) -> u64 {
        0
    }
    /// A new condition matching `x`.
    fn cover(x: &Self::Input, ops: &OperatorParams, rng: &mut Rng) -> Self;
    /// A random condition of `len` positions (initial populations).
    fn random(len: usize, ops: &OperatorParams, rng: &mut Rng) -> Self;
    /// Specificity in [0, 1]: fraction of non-`#` positions for ternary,
    /// `1 - mean |a - b|` for intervals.
    fn specificity(&self) -> f64;
    /// Generality used to rank subsumers: number of `#`, or summed widths.
    fn generality(&self) -> f64;
    /// Whether every input matched by `other` is matched by `self`.
    fn subsumes(&self, other: &Self) -> bool;
    /// `subsumes` and strictly more general (matches a proper superset).
    fn is_more_general(&self, other: &Self) -> bool;
    /// Mutates each allele with probability `ops.mu`. With `Some(x)`, ternary
    /// conditions use niche mutation (the result still matches `x`). Returns
    /// whether anything changed.
    fn mutate(&mut self, x: Option<&Self::Input>, ops: &OperatorParams, rng: &mut Rng) -> bool;
    /// Crosses `self` with `other` in place.
    fn crossover(&mut self, other: &mut Self, kind: CrossoverKind, rng: &mut Rng);
    /// Whether the internal representation is consistent (checked when a
    /// saved state is loaded, as its bytes come from outside).
    fn is_valid(&self) -> bool;
}

/// A binary input of any length, packed 64 bits a word (bit `i` is bit
/// `i % 64` of word `i / 64`). Inputs of up to 64 bits use one word, which is
/// the fast path of [`Ternary::matches`].
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct BitInput {
    len: u32,
    words: Vec<u64>,
}

fn words_for(len: usize) -> usize {
    len.div_ceil(64).max(1)
}

impl BitInput {
    /// All-zero input of `len` bits.
    pub fn zeros(len: usize) -> Self {
        BitInput { len: len as u32, words: vec![0; words_for(len)] }
    }
    /// From the low `len` bits of `bits` (bit 0 = position 0); `len <= 64`.
    pub fn from_u64(bits: u64, len: usize) -> Self {
        let len = len.min(64);
        let mask = if len == 64 { u64::MAX } else { (1u64 << len) - 1 };
        BitInput { len: len as u32, words: vec![bits & mask] }
    }
    /// From booleans, position 0 first.
    pub fn from_bools(bits: &[bool]) -> Self {
        let mut x = Self::zeros(bits.len());
        for (i, &b) in bits.iter().enumerate() {
            x.set(i, b);
        }
        x
    }
    /// Parses a string of `0`/`1`, position 0 first.
    pub fn parse(s: &str) -> Result<Self, String> {
        let mut x = Self::zeros(s.len());
        for (i, c) in s.chars().enumerate() {
            match c {
                '0' => {}
                '1' => x.set(i, true),
                _ => return Err(format!("bad bit {c:?} at position {i}")),
            }
        }
        Ok(x)
    }
    /// Number of bits.
    pub fn len(&self) -> usize {
        self.len as usize
    }
    /// Whether the input has no bits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Bit `i` (false beyond the length).
    pub fn get(&self, i: usize) -> bool {
        i < self.len() && (self.words[i / 64] >> (i % 64)) & 1 == 1
    }
    /// Sets bit `i`; ignored beyond the length.
    pub fn set(&mut self, i: usize, b: bool) {
        if i < self.len() {
            let m = 1u64 << (i % 64);
            if b {
                self.words[i / 64] |= m;
            } else {
                self.words[i / 64] &= !m;
            }
        }
    }
    /// The packed words.
    pub fn words(&self) -> &[u64] {
        &self.words
    }
}

impl fmt::Display for BitInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for i in 0..self.len() {
            f.write_str(if self.get(i) { "1" } else { "0" })?;
        }
        Ok(())
    }
}

/// A ternary condition over {0, 1, #}, stored as `care`/`value` bit masks:
/// position `i` is `#` when its care bit is 0, else it must equal its value
/// bit. The first word is inline (the small-input fast path); longer
/// conditions keep the further words interleaved (care, value) in `rest`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Ternary {
    len: u32,
    care0: u64,
    value0: u64,
    rest: Vec<u64>,
}

impl Ternary {
    /// An all-`#` condition of `len` positions.
    pub fn all_hash(len: usize) -> Self {
        Ternary { len: len as u32, care0: 0, value0: 0, rest: vec![0; 2 * (words_for(len) - 1)] }
    }
    /// Parses `0`, `1` and `#`, position 0 first.
    pub fn parse(s: &str) -> Result<Self, String> {
        let mut t = Self::all_hash(s.chars().count());
        for (i, c) in s.chars().enumerate() {
            match c {
                '#' => {}
                '0' => t.set(i, Some(false)),
                '1' => t.set(i, Some(true)),
                _ => return Err(format!("bad ternary symbol {c:?} at position {i}")),
            }
        }
        Ok(t)
    }
    fn nwords(&self) -> usize {
        1 + self.rest.len() / 2
    }
    fn word(&self, w: usize) -> (u64, u64) {
        if w == 0 {
            (self.care0, self.value0)
        } else {
            (self.rest[2 * (w - 1)], self.rest[2 * (w - 1) + 1])
        }
    }
    fn set_word(&mut self, w: usize, care: u64, value: u64) {
        if w == 0 {
            self.care0 = care;
            self.value0 = value & care;
        } else {
            self.rest[2 * (w - 1)] = care;
            self.rest[2 * (w - 1) + 1] = value & care;
        }
    }
    /// Position `i`: `None` for `#`, else the required bit.
    pub fn get(&self, i: usize) -> Option<bool> {
        let (c, v) = self.word(i / 64);
        let m = 1u64 << (i % 64);
        (c & m != 0).then_some(v & m != 0)
    }
    /// Sets position `i` (`None` = `#`); ignored beyond the length.
    pub fn set(&mut self, i: usize, s: Option<bool>) {
        if i >= self.len as usize {
            return;
        }
        let w = i / 64;
        let m = 1u64 << (i % 64);
        let (mut c, mut v) = self.word(w);
        match s {
            None => {
                c &= !m;
                v &= !m;
            }
            Some(b) => {
                c |= m;
                if b {
                    v |= m
                } else {
                    v &= !m
                }
            }
        }
        self.set_word(w, c, v);
    }
    /// Number of `#` positions.
    pub fn hash_count(&self) -> usize {
        let cares: u32 = (0..self.nwords()).map(|w| self.word(w).0.count_ones()).sum();
        self.len as usize - cares as usize
    }
    /// Swaps positions `from..to` between `a` and `b`.
    fn swap_range(a: &mut Ternary, b: &mut Ternary, from: usize, to: usize) {
        for w in 0..a.nwords() {
            let lo = w * 64;
            let hi = lo + 64;
            let s = from.max(lo);
            let e = to.min(hi);
            if s >= e {
                continue;
            }
            let width = e - s;
            let mask = if width == 64 { u64::MAX } else { ((1u64 << width) - 1) << (s - lo) };
            let (ac, av) = a.word(w);
            let (bc, bv) = b.word(w);
            a.set_word(w, (ac & !mask) | (bc & mask), (av & !mask) | (bv & mask));
            b.set_word(w, (bc & !mask) | (ac & mask), (bv & !mask) | (av & mask));
        }
    }
}

impl fmt::Display for Ternary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for i in 0..self.len as usize {
            f.write_str(match self.get(i) {
                None => "#",
                Some(false) => "0",
                Some(true) => "1",
            })?;
        }
        Ok(())
    }
}

/// The first word of a [`Ternary`] condition (positions 0-63), which decides every match of
/// an input of up to 64 bits, and whether there are more words.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TernaryKey {
    care0: u64,
    value0: u64,
    long: bool,
}

impl Condition for Ternary {
    fn is_valid(&self) -> bool {
        let len = self.len as usize;
        let tail = |w: usize| -> u64 {
            let hi = (w + 1) * 64;
            if hi <= len {
                0
            } else if w * 64 >= len {
                u64::MAX
            } else {
                u64::MAX << (len - w * 64)
            }
        };
        self.rest.len() == 2 * (words_for(len) - 1)
            && (0..self.nwords()).all(|w| {
                let (c, v) = self.word(w);
                v & !c == 0 && c & tail(w) == 0
            })
    }
    type Input = BitInput;
    type Owned = BitInput;
    const KIND: &'static str = "ternary";
    type Key = TernaryKey;

    #[inline]
    fn key(&self) -> TernaryKey {
        TernaryKey { care0: self.care0, value0: self.value0, long: !self.rest.is_empty() }
    }
    #[inline]
    fn key_decides(key: &TernaryKey) -> bool {
        !key.long
    }
    #[inline]
    fn key_may_match(key: &TernaryKey, x: &BitInput) -> bool {
        (x.words[0] ^ key.value0) & key.care0 == 0
    }
    /// The first word: all that a key reads.
    #[inline]
    fn input_digest(x: &BitInput) -> Option<u64> {
        Some(x.words[0])
    }
    #[inline]
    fn key_digest(key: &TernaryKey) -> u64 {
        key.care0 ^ key.value0.rotate_left(32) ^ key.long as u64
    }

    fn input_len(x: &BitInput) -> usize {
        x.len()
    }
    fn check_input(_x: &BitInput) -> Result<(), String> {
        Ok(())
    }
    fn store(x: &BitInput, into: &mut BitInput) {
        into.clone_from(x);
    }
    fn len(&self) -> usize {
        self.len as usize
    }
    #[inline]
    fn matches(&self, x: &BitInput) -> bool {
        if (x.words[0] ^ self.value0) & self.care0 != 0 {
            return false;
        }
        // Long inputs only: compare the remaining words.
        self.rest.chunks_exact(2).zip(&x.words[1..]).all(|(cv, &xw)| (xw ^ cv[1]) & cv[0] == 0)
    }
    fn cover(x: &BitInput, ops: &OperatorParams, rng: &mut Rng) -> Self {
        let mut t = Self::all_hash(x.len());
        for i in 0..x.len() {
            if rng.random::<f64>() >= ops.p_hash {
                t.set(i, Some(x.get(i)));
            }
        }
        t
    }
    fn random(len: usize, ops: &OperatorParams, rng: &mut Rng) -> Self {
        let mut t = Self::all_hash(len);
        for i in 0..len {
            if rng.random::<f64>() >= ops.p_hash {
                t.set(i, Some(rng.random::<bool>()));
            }
        }
        t
    }
    fn specificity(&self) -> f64 {
        if self.len == 0 {
            return 0.0;
        }
        1.0 - self.hash_count() as f64 / self.len as f64
    }
    fn generality(&self) -> f64 {
        self.hash_count() as f64
    }
    fn subsumes(&self, other: &Self) -> bool {
        self.len == other.len
            && (0..self.nwords()).all(|w| {
                let (sc, sv) = self.word(w);
                let (oc, ov) = other.word(w);
                sc & !oc == 0 && (sv ^ ov) & sc == 0
            })
    }
    fn is_more_general(&self, other: &Self) -> bool {
        self.subsumes(other) && self.hash_count() > other.hash_count()
    }
    fn mutate(&mut self, x: Option<&BitInput>, ops: &OperatorParams, rng: &mut Rng) -> bool {
        let mut changed = false;
        for i in 0..self.len as usize {
            if rng.random::<f64>() >= ops.mu {
                continue;
            }
            changed = true;
            let cur = self.get(i);
            let new = match (x, cur) {
                // Niche mutation: toggle between `#` and the input's bit.
                (Some(_), Some(_)) => None,
                (Some(x), None) => Some(x.get(i)),
                // Free mutation: one of the two other symbols, uniformly.
                (None, Some(b)) => {
                    if rng.random::<bool>() {
                        None
                    } else {
                        Some(!b)
                    }
                }
                (None, None) => Some(rng.random::<bool>()),
            };
            self.set(i, new);
        }
        changed
    }
    fn crossover(&mut self, other: &mut Self, kind: CrossoverKind, rng: &mut Rng) {
        let len = self.len as usize;
        if len < 2 || other.len != self.len {
            return;
        }
        match kind {
            CrossoverKind::OnePoint => {
                let p = rng.random_range(1..len);
                Self::swap_range(self, other, p, len);
            }
            CrossoverKind::TwoPoint => {
                // Butz & Wilson 2001: x, y uniform over 0..=len, swap [x, y).
                let mut a = rng.random_range(0..=len);
                let mut b = rng.random_range(0..=len);
                if a > b {
                    std::mem::swap(&mut a, &mut b);
                }
                Self::swap_range(self, other, a, b);
            }
        }
    }
}

/// An unordered-bound interval condition (Stone & Bull 2003): one pair
/// `(a, b)` in [0, 1] per input; `x` matches when `min(a,b) <= x <= max(a,b)`.
/// Alleles are stored flat, `a0, b0, a1, b1, ...`, and never re-ordered.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    alleles: Vec<f64>,
}

impl Interval {
    /// From `(a, b)` pairs, kept in the given order.
    pub fn from_pairs(pairs: &[(f64, f64)]) -> Self {
        Interval { alleles: pairs.iter().flat_map(|&(a, b)| [a, b]).collect() }
    }
    /// The `(a, b)` pair of position `i`.
    pub fn pair(&self, i: usize) -> (f64, f64) {
        (self.alleles[2 * i], self.alleles[2 * i + 1])
    }
    /// All alleles, flat.
    pub fn alleles(&self) -> &[f64] {
        &self.alleles
    }
    fn bounds(&self, i: usize) -> (f64, f64) {
        let (a, b) = self.pair(i);
        (a.min(b), a.max(b))
    }
    fn swap_range(a: &mut Interval, b: &mut Interval, from: usize, to: usize) {
        for k in from..to {
            std::mem::swap(&mut a.alleles[k], &mut b.alleles[k]);
        }
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for i in 0..self.len() {
            if i > 0 {
                f.write_str(" ")?;
            }
            let (a, b) = self.pair(i);
            write!(f, "[{a:.2},{b:.2}]")?;
        }
        Ok(())
    }
}

impl Condition for Interval {
    fn is_valid(&self) -> bool {
        self.alleles.len().is_multiple_of(2) && self.alleles.iter().all(|a| (0.0..=1.0).contains(a))
    }
    type Input = [f64];
    type Owned = Vec<f64>;
    const KIND: &'static str = "interval";
    type Key = ();

    fn key(&self) {}
    fn key_decides(_key: &()) -> bool {
        false
    }
    fn key_may_match(_key: &(), _x: &[f64]) -> bool {
        true
    }

    fn input_len(x: &[f64]) -> usize {
        x.len()
    }
    fn check_input(x: &[f64]) -> Result<(), String> {
        match x.iter().position(|v| !(0.0..=1.0).contains(v)) {
            Some(i) => Err(format!("input {i} = {} is outside [0, 1]", x[i])),
            None => Ok(()),
        }
    }
    fn store(x: &[f64], into: &mut Vec<f64>) {
        into.clear();
        into.extend_from_slice(x);
    }
    fn len(&self) -> usize {
        self.alleles.len() / 2
    }
    #[inline]
    fn matches(&self, x: &[f64]) -> bool {
        self.alleles.chunks_exact(2).zip(x).all(|(ab, &v)| {
            let (lo, hi) = if ab[0] <= ab[1] { (ab[0], ab[1]) } else { (ab[1], ab[0]) };
            lo <= v && v <= hi
        })
    }
    fn cover(x: &[f64], ops: &OperatorParams, rng: &mut Rng) -> Self {
        let mut alleles = Vec::with_capacity(2 * x.len());
        for &v in x {
            let lo = (v - rng.random::<f64>() * ops.c_max).clamp(0.0, 1.0);
            let hi = (v + rng.random::<f64>() * ops.c_max).clamp(0.0, 1.0);
            if rng.random::<bool>() {
                alleles.extend([lo, hi]);
            } else {
                alleles.extend([hi, lo]);
            }
        }
        Interval { alleles }
    }
    fn random(len: usize, _ops: &OperatorParams, rng: &mut Rng) -> Self {
        Interval { alleles: (0..2 * len).map(|_| rng.random::<f64>()).collect() }
    }
    fn specificity(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        1.0 - self.generality() / self.len() as f64
    }
    fn generality(&self) -> f64 {
        self.alleles.chunks_exact(2).map(|ab| (ab[0] - ab[1]).abs()).sum()
    }
    fn subsumes(&self, other: &Self) -> bool {
        self.len() == other.len()
            && (0..self.len()).all(|i| {
                let (sl, sh) = self.bounds(i);
                let (ol, oh) = other.bounds(i);
                sl <= ol && oh <= sh
            })
    }
    fn is_more_general(&self, other: &Self) -> bool {
        self.subsumes(other) && (0..self.len()).any(|i| self.bounds(i) != other.bounds(i))
    }
    fn mutate(&mut self, _x: Option<&[f64]>, ops: &OperatorParams, rng: &mut Rng) -> bool {
        let mut changed = false;
        for a in self.alleles.iter_mut() {
            if rng.random::<f64>() < ops.mu {
                let step = if rng.random::<bool>() { ops.mutation_step } else { -ops.mutation_step };
                *a = (*a + step).clamp(0.0, 1.0);
                changed = true;
            }
        }
        changed
    }
    fn crossover(&mut self, other: &mut Self, kind: CrossoverKind, rng: &mut Rng) {
        let n = self.alleles.len();
        if n < 2 || other.alleles.len() != n {
            return;
        }
        match kind {
            CrossoverKind::OnePoint => {
                let p = rng.random_range(1..n);
                Self::swap_range(self, other, p, n);
            }
            CrossoverKind::TwoPoint => {
                let mut a = rng.random_range(0..=n);
                let mut b = rng.random_range(0..=n);
                if a > b {
                    std::mem::swap(&mut a, &mut b);
                }
                Self::swap_range(self, other, a, b);
            }
        }
    }
}

/// The mean specificity of (specificity, weight) pairs — numerosity, or 1 for a
/// macroclassifier counted once — summed in order; `None` when the weights sum to 0 (nothing
/// matched).
pub(crate) fn mean_specificity(items: impl Iterator<Item = (f64, f64)>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0.0);
    for (spec, w) in items {
        s += spec * w;
        n += w;
    }
    (n > 0.0).then(|| s / n)
}
