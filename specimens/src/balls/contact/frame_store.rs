//! Contact frames in blocks of [`LANES`] contacts, one array per component ("array of
//! structs of arrays"): contact `c` is lane `c % LANES` of block `c / LANES`.
//!
//! Why: the lane-batched kernel ([`super::batch`]) reads the stored frame of every contact and
//! writes the transported one back each cycle. Stored as `[ContactFrame]`, that is nine scalar
//! loads into its lanes and nine scalar stores back per contact; in blocks, the kernel's
//! stages read and write the components as packed vectors, in place. Lanes past the last
//! contact of the last block hold no contact: their values are never read as frames.
//!
//! Serialised as the sequence of [`ContactFrame`]s, so the checkpoint bytes are those of a
//! `Vec<ContactFrame>`.

use contact_api::ContactFrame;
use nalgebra::Vector3;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Contacts per block; the lane count of the batched kernel.
pub(crate) const LANES: usize = 32;

/// One `f64` per lane.
pub(crate) type Lanes = [f64; LANES];

/// A vector per lane, one array per component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct V3 {
    pub(crate) x: Lanes,
    pub(crate) y: Lanes,
    pub(crate) z: Lanes,
}

impl V3 {
    pub(crate) const ZERO: V3 = V3 {
        x: [0.0; LANES],
        y: [0.0; LANES],
        z: [0.0; LANES],
    };

    #[inline(always)]
    pub(crate) fn set(&mut self, l: usize, v: &Vector3<f64>) {
        self.x[l] = v.x;
        self.y[l] = v.y;
        self.z[l] = v.z;
    }

    #[inline(always)]
    pub(crate) fn get(&self, l: usize) -> Vector3<f64> {
        Vector3::new(self.x[l], self.y[l], self.z[l])
    }
}

/// The frames of [`LANES`] consecutive contacts (global components).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FrameBlock {
    /// Unit normals.
    pub(crate) n: V3,
    /// First shear axes.
    pub(crate) t1: V3,
    /// Second shear axes.
    pub(crate) t2: V3,
}

impl FrameBlock {
    const ZERO: FrameBlock = FrameBlock {
        n: V3::ZERO,
        t1: V3::ZERO,
        t2: V3::ZERO,
    };

    /// The frame in lane `l`.
    #[inline(always)]
    pub(crate) fn get(&self, l: usize) -> ContactFrame {
        ContactFrame {
            normal: self.n.get(l),
            t1: self.t1.get(l),
            t2: self.t2.get(l),
        }
    }

    /// Stores `f` in lane `l`.
    #[inline(always)]
    pub(crate) fn set(&mut self, l: usize, f: &ContactFrame) {
        self.n.set(l, &f.normal);
        self.t1.set(l, &f.t1);
        self.t2.set(l, &f.t2);
    }
}

/// The frames of a contact list, in blocks (see the module docs).
#[derive(Clone, Default)]
pub(crate) struct FrameStore {
    blocks: Vec<FrameBlock>,
    len: usize,
}

impl FrameStore {
    /// The frame of contact `c` (`c < len`).
    #[inline]
    pub(crate) fn get(&self, c: usize) -> ContactFrame {
        debug_assert!(c < self.len);
        self.blocks[c / LANES].get(c % LANES)
    }

    /// Replaces the frame of contact `c` (`c < len`).
    #[inline]
    pub(crate) fn set(&mut self, c: usize, f: &ContactFrame) {
        debug_assert!(c < self.len);
        self.blocks[c / LANES].set(c % LANES, f);
    }

    /// Appends a frame.
    pub(crate) fn push(&mut self, f: &ContactFrame) {
        if self.len == self.blocks.len() * LANES {
            self.blocks.push(FrameBlock::ZERO);
        }
        self.len += 1;
        self.set(self.len - 1, f);
    }

    /// Makes room for `n` frames in all (exactly, when short of it).
    pub(crate) fn reserve_frames(&mut self, n: usize) {
        let blocks = n.div_ceil(LANES);
        if self.blocks.capacity() < blocks {
            self.blocks.reserve_exact(blocks - self.blocks.len());
        }
    }

    /// Grows or shrinks to `n` frames; new ones are zero until set.
    pub(crate) fn resize_frames(&mut self, n: usize) {
        self.blocks.resize(n.div_ceil(LANES), FrameBlock::ZERO);
        self.len = n;
    }

    /// Removes every frame (keeps the allocation).
    #[cfg(test)]
    pub(crate) fn clear(&mut self) {
        self.blocks.clear();
        self.len = 0;
    }

    /// Keeps the first `n` frames.
    pub(crate) fn truncate(&mut self, n: usize) {
        if n < self.len {
            self.len = n;
            self.blocks.truncate(n.div_ceil(LANES));
        }
    }

    /// Swaps the frames of contacts `a` and `b`.
    pub(crate) fn swap(&mut self, a: usize, b: usize) {
        let (fa, fb) = (self.get(a), self.get(b));
        self.set(a, &fb);
        self.set(b, &fa);
    }

    /// Every frame, in contact order.
    pub(crate) fn iter(&self) -> impl ExactSizeIterator<Item = ContactFrame> + '_ {
        (0..self.len).map(|c| self.get(c))
    }

    /// The blocks, mutable (the last one may be partly used).
    #[inline]
    pub(crate) fn blocks_mut(&mut self) -> &mut [FrameBlock] {
        &mut self.blocks
    }
}

/// Equal frames, whatever the unused lanes of the last block hold.
impl PartialEq for FrameStore {
    fn eq(&self, other: &Self) -> bool {
        self.len == other.len && self.iter().eq(other.iter())
    }
}

impl std::fmt::Debug for FrameStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl Serialize for FrameStore {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.iter())
    }
}

impl<'de> Deserialize<'de> for FrameStore {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let frames = Vec::<ContactFrame>::deserialize(d)?;
        let mut store = FrameStore::default();
        for f in &frames {
            store.push(f);
        }
        Ok(store)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(k: usize) -> ContactFrame {
        let v = |a: f64| Vector3::new(a, a + 0.25, a + 0.5);
        ContactFrame {
            normal: v(k as f64),
            t1: v(-(k as f64)),
            t2: v(1e3 + k as f64),
        }
    }

    #[test]
    fn push_get_swap_truncate_across_blocks() {
        let mut s = FrameStore::default();
        let n = 2 * LANES + 5;
        for k in 0..n {
            s.push(&frame(k));
        }
        assert_eq!(s.iter().len(), n);
        assert_eq!(s.blocks_mut().len(), 3);
        for k in 0..n {
            assert_eq!(s.get(k), frame(k), "frame {k}");
        }
        s.swap(3, LANES + 7);
        assert_eq!(s.get(3), frame(LANES + 7));
        assert_eq!(s.get(LANES + 7), frame(3));
        s.truncate(LANES);
        assert_eq!(s.iter().len(), LANES);
        assert_eq!(s.blocks_mut().len(), 1);
        s.push(&frame(99));
        assert_eq!(s.get(LANES), frame(99));
        assert_eq!(s.blocks_mut().len(), 2);
        s.clear();
        assert_eq!(s.iter().count(), 0);
    }

    /// The bytes are those of the `Vec<ContactFrame>` it replaces (checkpoints unchanged),
    /// and they read back to the same frames.
    #[test]
    fn serialises_as_a_sequence_of_frames() {
        let frames: Vec<ContactFrame> = (0..LANES + 3).map(frame).collect();
        let mut s = FrameStore::default();
        for f in &frames {
            s.push(f);
        }
        let bytes = postcard::to_allocvec(&s).unwrap();
        assert_eq!(bytes, postcard::to_allocvec(&frames).unwrap());
        let back: FrameStore = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(back.iter().collect::<Vec<_>>(), frames);
        assert_eq!(back, s);
    }
}
