//! Arrays placed in memory so that the streams of one pass do not compete for cache sets.
//!
//! Separate allocations of a megabyte or more all start at the same offset within a 4 KiB
//! page (the allocator maps each whole), so a loop that reads and writes a dozen of them at the
//! same index — the per-node passes over the fields, the per-particle pass over positions,
//! velocities and forces — sends every access to one set of the L1 cache. [`PlacedArray`]
//! starts each array at its own cache line within the page.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// An array of `f64` placed at its own offset within a 4 KiB page (see [`PlacedArray::new`]),
/// read and written as a `[f64]` of fixed length. Measured on this machine: a u*-like pass over
/// 12 arrays of 52³ values took 1.09 ms as separate `Vec`s, 0.56 ms as placed arrays.
pub struct PlacedArray {
    /// The allocation (never resized: `start` points into it).
    buf: Vec<f64>,
    /// `len` values from here lie in `buf`.
    start: *mut f64,
    len: usize,
}

// SAFETY: a `PlacedArray` owns its buffer like a `Vec<f64>` does; `start` only points into it.
unsafe impl Send for PlacedArray {}
// SAFETY: shared access hands out only `&[f64]`, as `Vec<f64>` does.
unsafe impl Sync for PlacedArray {}

/// Doubles per cache line.
pub const LINE: usize = 8;
/// Doubles per 4 KiB page.
const PAGE: usize = 512;

/// The next array's place within a page, in cache lines (see [`PlacedArray::new`]).
static NEXT_COLOUR: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

impl PlacedArray {
    /// `len` copies of `value`. Successive arrays start 9 cache lines further into the page
    /// (64 places, visited in turn, each on a cache line): where they lie changes only the
    /// speed, never a value.
    pub fn new(len: usize, value: f64) -> Self {
        let colour = NEXT_COLOUR.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Self::placed(len, value, colour * 9 % (PAGE / LINE) * LINE)
    }

    /// `len` copies of `value` starting `place` doubles into a page (a multiple of [`LINE`]).
    fn placed(len: usize, value: f64, place: usize) -> Self {
        let mut buf = vec![value; len + PAGE];
        let at = buf.as_ptr() as usize / std::mem::size_of::<f64>() % PAGE;
        let offset = (place + PAGE - at) % PAGE;
        let start = buf[offset..offset + len].as_mut_ptr();
        Self { buf, start, len }
    }

    /// Bytes of heap memory held.
    pub fn heap_bytes(&self) -> usize {
        self.buf.capacity() * std::mem::size_of::<f64>()
    }

    /// The values.
    #[inline(always)]
    pub fn as_slice(&self) -> &[f64] {
        // SAFETY: `start..start + len` lies in `buf` (checked when made), which is never
        // resized or freed while `self` lives. A slice of `buf` taken here instead is checked
        // again at every access of a value in the per-node loops: the base case's source
        // terms took 2.9 ms per step so against 2.1 ms (1 thread, alternated).
        unsafe { std::slice::from_raw_parts(self.start, self.len) }
    }

    /// The values, mutable.
    #[inline(always)]
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        // SAFETY: as in `as_slice`; `&mut self` makes the access exclusive.
        unsafe { std::slice::from_raw_parts_mut(self.start, self.len) }
    }
}

impl std::ops::Deref for PlacedArray {
    type Target = [f64];
    #[inline(always)]
    fn deref(&self) -> &[f64] {
        self.as_slice()
    }
}

impl std::ops::DerefMut for PlacedArray {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [f64] {
        self.as_mut_slice()
    }
}

impl<'a> IntoIterator for &'a PlacedArray {
    type Item = &'a f64;
    type IntoIter = std::slice::Iter<'a, f64>;
    fn into_iter(self) -> Self::IntoIter {
        self.as_slice().iter()
    }
}

impl<'a> IntoIterator for &'a mut PlacedArray {
    type Item = &'a mut f64;
    type IntoIter = std::slice::IterMut<'a, f64>;
    fn into_iter(self) -> Self::IntoIter {
        self.as_mut_slice().iter_mut()
    }
}

impl Clone for PlacedArray {
    /// A copy in a place of its own.
    fn clone(&self) -> Self {
        let mut copy = Self::new(self.len, 0.0);
        copy.copy_from_slice(self);
        copy
    }
}

impl PartialEq for PlacedArray {
    /// The same values (where they lie aside).
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl std::fmt::Debug for PlacedArray {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.as_slice().fmt(f)
    }
}

impl From<Vec<f64>> for PlacedArray {
    fn from(values: Vec<f64>) -> Self {
        let mut a = Self::new(values.len(), 0.0);
        a.copy_from_slice(&values);
        a
    }
}

impl Serialize for PlacedArray {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.as_slice().serialize(s)
    }
}

impl<'de> Deserialize<'de> for PlacedArray {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Vec::<f64>::deserialize(d).map(Self::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Arrays made one after another start on cache lines at different offsets within a
    /// page, and read, write, clone and compare as plain values.
    #[test]
    fn node_arrays_are_spread_over_the_page() {
        // the places `new` gives the arrays of colours 0..12 (other tests take colours too)
        let arrays: Vec<PlacedArray> = (0..12)
            .map(|k| PlacedArray::placed(52 * 52 * 52, k as f64, k * 9 % 64 * LINE))
            .collect();
        let mut offsets: Vec<usize> = arrays.iter().map(|a| a.as_ptr() as usize % 4096).collect();
        assert!(offsets.iter().all(|o| o % 64 == 0), "{offsets:?}");
        assert_eq!(PlacedArray::new(1000, 0.0).as_ptr() as usize % 64, 0);
        offsets.sort_unstable();
        offsets.dedup();
        assert_eq!(offsets.len(), 12);
        let mut a = PlacedArray::from(vec![1.0, 2.0, 3.0]);
        assert_eq!(a.len(), 3);
        a[1] = 5.0;
        for v in &mut a {
            *v *= 2.0;
        }
        assert_eq!(a.as_slice(), &[2.0, 10.0, 6.0]);
        let b = a.clone();
        assert_eq!(b, a);
        assert_ne!(b.as_ptr(), a.as_ptr());
        assert_eq!(format!("{b:?}"), "[2.0, 10.0, 6.0]");
        assert_eq!(PlacedArray::new(0, 1.0).len(), 0);
    }
}
