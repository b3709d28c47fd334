//! Contact parameters stored once per distinct set.
//!
//! A model value is a contact's parameters (stiffnesses, strengths, modes): 72 bytes for the
//! linear law, 144 for soft-bond. In most scenes every contact has the same ones (a packing's
//! benchmark law, a genesis law), so keeping one copy per contact makes the force kernel stream
//! bytes that never differ. A [`ModelStore`] keeps a *palette* of distinct values and one
//! `u32` index per contact; the kernel reads `palette[index[c]]`, and a palette of a few
//! entries stays in L1.
//!
//! Values are interned by a hash of their exact bits (their postcard encoding) and compared
//! equal, so two contacts share an entry only when their parameters are the same. Each
//! distinct value is encoded once; a rebuild copies the hashes with the values, so the lookup
//! is rebuilt without encoding anything. Where each contact has its own values
//! (deformability from the radii, scattered strengths), the palette grows with the contacts;
//! past [`SHARED_LIMIT`] entries it stops looking values up (the map would cost more than it
//! saves) and a new contact simply appends its own entry. [`ModelStore::compact`], called when
//! the contact list is rebuilt, drops entries no contact uses any more.
//!
//! The serialized form is the per-contact sequence, exactly as a `Vec<M>`: checkpoints written
//! before the palette existed load unchanged, and new ones are byte-identical to them.

use contact_api::ContactModel;
use serde::de::{Deserializer, SeqAccess, Visitor};
use serde::ser::{SerializeSeq, Serializer};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::marker::PhantomData;

/// Palette size past which new values are appended without a lookup.
pub(crate) const SHARED_LIMIT: usize = 4096;

/// The contacts' parameters: distinct values and each contact's index into them.
#[derive(Debug, Clone)]
pub(crate) struct ModelStore<M: ContactModel> {
    palette: Vec<M>,
    /// Hash of each palette entry's encoding (`None`: it cannot be encoded, never shared).
    /// Computed once per distinct value and carried along by [`Self::push_from`], so a rebuild
    /// of `lookup` hashes integers, not values.
    hashes: Vec<Option<u64>>,
    /// Whether `hashes` are out of date (the palette was changed in place).
    stale: bool,
    index: Vec<u32>,
    /// Hash of an encoding → palette entry; `None` when it must be rebuilt (from `hashes`) by
    /// the next lookup, or when the palette is past [`SHARED_LIMIT`].
    lookup: Option<HashMap<u64, u32>>,
    /// The entry the last interned value matched: consecutive contacts from one template
    /// skip the encoding.
    last: u32,
    /// Reused encoding buffer.
    scratch: Vec<u8>,
}

impl<M: ContactModel> Default for ModelStore<M> {
    fn default() -> Self {
        ModelStore {
            palette: Vec::new(),
            hashes: Vec::new(),
            stale: false,
            index: Vec::new(),
            lookup: None,
            last: 0,
            scratch: Vec::new(),
        }
    }
}

impl<M: ContactModel> PartialEq for ModelStore<M> {
    /// Equal when every contact has equal parameters (the palettes may differ).
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len() && self.iter().zip(other.iter()).all(|(a, b)| a == b)
    }
}

impl<M: ContactModel> ModelStore<M> {
    /// Number of contacts.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.index.len()
    }

    /// Number of distinct parameter sets held (entries may be unused until [`Self::compact`]).
    #[cfg(test)]
    pub(crate) fn distinct(&self) -> usize {
        self.palette.len()
    }

    /// A read-only view for the kernels.
    #[inline]
    pub(crate) fn view(&self) -> Models<'_, M> {
        Models {
            palette: &self.palette,
            index: &self.index,
        }
    }

    /// Parameters of contact `c`.
    #[inline]
    pub(crate) fn get(&self, c: usize) -> &M {
        &self.palette[self.index[c] as usize]
    }

    pub(crate) fn iter(&self) -> impl ExactSizeIterator<Item = &M> + '_ {
        self.index.iter().map(|&k| &self.palette[k as usize])
    }

    /// Makes room for `n` contacts in all (the palette grows as values arrive).
    pub(crate) fn reserve_contacts(&mut self, n: usize) {
        if self.index.capacity() < n {
            self.index.reserve_exact(n - self.index.len());
        }
    }

    /// Appends a contact with parameters `m`.
    pub(crate) fn push(&mut self, m: M) {
        let k = self.intern(m);
        self.index.push(k);
    }

    /// Grows or shrinks to `n` contacts. New contacts point at entry 0, which may not exist:
    /// each must be [`Self::put`] before the store is read.
    pub(crate) fn resize_index(&mut self, n: usize) {
        self.index.resize(n, 0);
    }

    /// Gives contact `c` the parameters `m`, whatever its entry held (it may hold none yet,
    /// after [`Self::resize_index`]).
    pub(crate) fn put(&mut self, c: usize, m: M) {
        self.index[c] = self.intern(m);
    }

    /// Sets the parameters of contact `c` (its old entry stays until [`Self::compact`]).
    pub(crate) fn set(&mut self, c: usize, m: M) {
        if self.palette[self.index[c] as usize] != m {
            self.index[c] = self.intern(m);
        }
    }

    /// Calls `f` on a copy of contact `c`'s parameters and stores the result.
    pub(crate) fn update<R>(&mut self, c: usize, f: impl FnOnce(&mut M) -> R) -> R {
        let mut m = self.get(c).clone();
        let r = f(&mut m);
        self.set(c, m);
        r
    }

    /// Every distinct parameter set, mutable: a change applied to each entry is applied to
    /// every contact.
    pub(crate) fn distinct_mut(&mut self) -> &mut [M] {
        self.lookup = None;
        self.stale = true;
        &mut self.palette
    }

    pub(crate) fn swap(&mut self, a: usize, b: usize) {
        self.index.swap(a, b);
    }

    pub(crate) fn truncate(&mut self, n: usize) {
        self.index.truncate(n);
    }

    /// Drops the palette entries no contact uses (order of first use kept).
    pub(crate) fn compact(&mut self) {
        let mut remap = vec![u32::MAX; self.palette.len()];
        let mut palette = Vec::new();
        let mut hashes = Vec::new();
        for k in &mut self.index {
            let slot = &mut remap[*k as usize];
            if *slot == u32::MAX {
                *slot = palette.len() as u32;
                palette.push(self.palette[*k as usize].clone());
                hashes.push(self.hashes[*k as usize]);
            }
            *k = *slot;
        }
        // Replaced unless it is the same palette in the same order: with every entry used but
        // first used in another order (a contact given a new value), the index above already
        // points into the new order.
        let same = palette.len() == self.palette.len()
            && remap
                .iter()
                .enumerate()
                .all(|(k, &slot)| slot as usize == k);
        if !same {
            self.palette = palette;
            self.hashes = hashes;
            self.lookup = None;
            self.last = 0;
        }
    }

    /// The palette entry holding `m`, added when new. Two values share an entry when their
    /// encodings hash alike and they compare equal.
    fn intern(&mut self, m: M) -> u32 {
        if let Some(p) = self.palette.get(self.last as usize)
            && *p == m
        {
            return self.last;
        }
        if self.palette.len() >= SHARED_LIMIT {
            self.lookup = None;
            return self.append(m, None);
        }
        if self.stale {
            self.stale = false;
            let mut scratch = std::mem::take(&mut self.scratch);
            for (h, p) in self.hashes.iter_mut().zip(&self.palette) {
                *h = hash_of(p, &mut scratch);
            }
            self.scratch = scratch;
        }
        let Some(key) = hash_of(&m, &mut self.scratch) else {
            return self.append(m, None);
        };
        let map = self.lookup.get_or_insert_with(|| {
            let mut map = HashMap::with_capacity(self.palette.len());
            for (k, h) in self.hashes.iter().enumerate() {
                if let Some(h) = h {
                    map.entry(*h).or_insert(k as u32);
                }
            }
            map
        });
        match map.get(&key) {
            Some(&k) if self.palette[k as usize] == m => {
                self.last = k;
                k
            }
            // A new value, or (once in 2⁶⁴) another value with the same hash: then this one
            // is simply not shared.
            found => {
                let k = self.palette.len() as u32;
                if found.is_none() {
                    map.insert(key, k);
                }
                self.append(m, Some(key))
            }
        }
    }

    fn append(&mut self, m: M, hash: Option<u64>) -> u32 {
        let k = self.palette.len() as u32;
        self.palette.push(m);
        self.hashes.push(hash);
        self.last = k;
        k
    }
}

/// A hash of a value's exact bits (its postcard encoding, written into `scratch`); `None` if
/// it cannot be encoded (then it is never shared). SipHash with fixed keys: the same in every
/// run, though nothing depends on that.
fn hash_of<M: Serialize>(m: &M, scratch: &mut Vec<u8>) -> Option<u64> {
    use std::hash::{DefaultHasher, Hasher};
    scratch.clear();
    let buf = postcard::to_extend(m, std::mem::take(scratch)).ok()?;
    let mut h = DefaultHasher::new();
    h.write(&buf);
    let hash = h.finish();
    *scratch = buf;
    Some(hash)
}

/// Contact parameters, read-only: `models[c]` is contact `c`'s value.
#[derive(Debug)]
pub struct Models<'a, M> {
    palette: &'a [M],
    index: &'a [u32],
}

impl<M> Clone for Models<'_, M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for Models<'_, M> {}

impl<'a, M> Models<'a, M> {
    /// Number of contacts.
    #[inline]
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// True when there is no contact.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Parameters of contact `c`; `None` when out of range.
    #[inline]
    pub fn get(&self, c: usize) -> Option<&'a M> {
        self.index.get(c).map(|&k| &self.palette[k as usize])
    }

    /// Every contact's parameters, in contact order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &'a M> + 'a {
        let palette = self.palette;
        self.index.iter().map(move |&k| &palette[k as usize])
    }

    /// The distinct parameter sets (each contact uses one of them).
    pub fn distinct(&self) -> &'a [M] {
        self.palette
    }

    /// Contacts `c0..c0 + len`.
    #[inline]
    pub(crate) fn range(&self, c0: usize, len: usize) -> Models<'a, M> {
        Models {
            palette: self.palette,
            index: &self.index[c0..c0 + len],
        }
    }
}

impl<M> std::ops::Index<usize> for Models<'_, M> {
    type Output = M;

    /// # Panics
    /// When `c` is out of range.
    #[inline]
    fn index(&self, c: usize) -> &M {
        let k = self.index[c] as usize;
        debug_assert!(k < self.palette.len());
        // SAFETY: every index a `ModelStore` writes comes from `intern`, `append` or
        // `compact`, which return positions inside its palette, and the palette never shrinks
        // without `compact` remapping every index; a view borrows both unchanged. The force
        // kernel reads a contact's model twice per step, so the second bounds check is worth
        // removing.
        unsafe { self.palette.get_unchecked(k) }
    }
}

impl<M: ContactModel> Serialize for ModelStore<M> {
    /// The per-contact sequence, as a `Vec<M>` encodes.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.len()))?;
        for m in self.iter() {
            seq.serialize_element(m)?;
        }
        seq.end()
    }
}

impl<'de, M: ContactModel> Deserialize<'de> for ModelStore<M> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Seq<M>(PhantomData<M>);
        impl<'de, M: ContactModel> Visitor<'de> for Seq<M> {
            type Value = ModelStore<M>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a sequence of contact models")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut store = ModelStore::default();
                // The length is untrusted input: grow as elements arrive.
                while let Some(m) = seq.next_element::<M>()? {
                    store.push(m);
                }
                Ok(store)
            }
        }
        d.deserialize_seq(Seq(PhantomData))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use models::Linear;

    fn lin(kn: f64) -> Linear {
        Linear {
            kn,
            ..Default::default()
        }
    }

    #[test]
    fn equal_values_share_one_entry() {
        let mut s = ModelStore::<Linear>::default();
        for k in [1.0, 2.0, 1.0, 1.0, 2.0, 3.0] {
            s.push(lin(k));
        }
        assert_eq!(s.len(), 6);
        assert_eq!(s.distinct(), 3);
        let kn: Vec<f64> = s.iter().map(|m| m.kn).collect();
        assert_eq!(kn, [1.0, 2.0, 1.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn set_update_and_compact_keep_per_contact_values() {
        let mut s = ModelStore::<Linear>::default();
        for _ in 0..4 {
            s.push(lin(1.0));
        }
        s.set(1, lin(5.0));
        s.update(2, |m| m.kn = 7.0);
        assert_eq!(s.distinct(), 3);
        s.set(1, lin(1.0));
        s.compact();
        assert_eq!(s.distinct(), 2);
        let kn: Vec<f64> = s.iter().map(|m| m.kn).collect();
        assert_eq!(kn, [1.0, 1.0, 7.0, 1.0]);
        // A value equal to a compacted-away one is interned afresh, correctly.
        s.push(lin(5.0));
        assert_eq!(s.get(4).kn, 5.0);
        assert_eq!(s.distinct(), 3);
    }

    #[test]
    fn distinct_mut_changes_every_contact() {
        let mut s = ModelStore::<Linear>::default();
        for k in [1.0, 2.0, 1.0] {
            s.push(lin(k));
        }
        for m in s.distinct_mut() {
            m.kn *= 4.0;
        }
        // The lookup is rebuilt after the change: 8.0 is found, not duplicated.
        s.push(lin(8.0));
        assert_eq!(s.distinct(), 2);
        let kn: Vec<f64> = s.iter().map(|m| m.kn).collect();
        assert_eq!(kn, [4.0, 8.0, 4.0, 8.0]);
    }

    #[test]
    fn past_the_limit_values_are_appended() {
        let mut s = ModelStore::<Linear>::default();
        for k in 0..SHARED_LIMIT + 10 {
            s.push(lin(k as f64));
        }
        assert_eq!(s.distinct(), SHARED_LIMIT + 10);
        s.push(lin(3.0));
        assert_eq!(s.get(SHARED_LIMIT + 10).kn, 3.0);
        assert_eq!(s.distinct(), SHARED_LIMIT + 11);
    }

    #[test]
    fn serialized_as_the_per_contact_sequence() {
        let values = vec![lin(1.0), lin(2.0), lin(1.0)];
        let mut s = ModelStore::<Linear>::default();
        for m in &values {
            s.push(m.clone());
        }
        let bytes = postcard::to_stdvec(&s).unwrap();
        assert_eq!(bytes, postcard::to_stdvec(&values).unwrap());
        let back: ModelStore<Linear> = postcard::from_bytes(&bytes).unwrap();
        assert!(back == s);
        assert_eq!(back.distinct(), 2);
    }

    /// Every entry used, but first used in another order than the palette's: the values of
    /// every contact survive compaction.
    #[test]
    fn compaction_reorders_a_fully_used_palette() {
        let mut s = ModelStore::<Linear>::default();
        s.push(lin(1.0));
        s.push(lin(2.0));
        s.set(0, lin(3.0));
        s.set(1, lin(1.0));
        s.truncate(2);
        let before: Vec<f64> = s.iter().map(|m| m.kn).collect();
        s.compact();
        assert_eq!(s.iter().map(|m| m.kn).collect::<Vec<_>>(), before);
        assert_eq!(before, [3.0, 1.0]);
    }

    #[test]
    fn view_put_and_compact_share_entries() {
        let mut a = ModelStore::<Linear>::default();
        for k in [1.0, 2.0, 1.0] {
            a.push(lin(k));
        }
        assert_eq!(a.distinct(), 2);
        let v = a.view();
        assert_eq!((v.len(), v[0].kn, v[1].kn, v[2].kn), (3, 1.0, 2.0, 1.0));
        assert_eq!(v.range(1, 2).iter().map(|m| m.kn).sum::<f64>(), 3.0);
        assert!(v.get(3).is_none());
        // Grown in place (as a merge does) and filled: an existing value is found.
        a.resize_index(5);
        a.put(3, lin(2.0));
        a.put(4, lin(3.0));
        assert_eq!(a.distinct(), 3);
        assert_eq!(
            a.iter().map(|m| m.kn).collect::<Vec<_>>(),
            [1.0, 2.0, 1.0, 2.0, 3.0]
        );
        // Compaction keeps first-use order and the hashes: values are still found.
        a.swap(0, 4);
        a.truncate(2);
        a.compact();
        assert_eq!(a.distinct(), 2);
        assert_eq!(a.iter().map(|m| m.kn).collect::<Vec<_>>(), [3.0, 2.0]);
        a.push(lin(2.0));
        a.push(lin(3.0));
        assert_eq!(a.distinct(), 2);
        // Also after the values were changed in place (the hashes are recomputed).
        for m in a.distinct_mut() {
            m.kn += 10.0;
        }
        a.compact();
        a.push(lin(12.0));
        assert_eq!(a.distinct(), 2);
        assert_eq!(a.get(a.len() - 1).kn, 12.0);
    }
}
