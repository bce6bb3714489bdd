//! A fingerprint of the coupled state: a 64-bit FNV-1a hash of the bits of every quantity the
//! next step depends on, with the particles in the order of their ids (so it does not depend
//! on how the fast path has sorted them). Equal fingerprints mean bit-identical states, up to
//! the 2⁻⁶⁴ chance of a collision; used by the thread-determinism check and by restarts.

use super::system::CoupledSystem;

/// 64-bit FNV-1a over a stream of words.
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Feeds `bytes`.
    pub fn bytes(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.0 ^= byte as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Feeds the eight bytes of `word` (little-endian).
    pub fn word(&mut self, word: u64) {
        self.bytes(&word.to_le_bytes());
    }

    /// Feeds the bits of `v`.
    pub fn f64(&mut self, v: f64) {
        self.word(v.to_bits());
    }

    /// The hash so far.
    pub fn finish(self) -> u64 {
        self.0
    }
}

impl CoupledSystem {
    /// The fingerprint of the state: time, the populations of the interior nodes (natural
    /// layout), the lagged force density and mass source, and per particle (in id order) its
    /// position, velocity and the force it last gave the fluid.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv1a::default();
        h.word(self.fluid.time());
        let grid = self.fluid.grid();
        let pops = self.fluid.populations();
        let interior: Vec<usize> = grid
            .interior()
            .map(|x| grid.interior_index(x[0], x[1], x[2]))
            .collect();
        for q in 0..crate::lattice::Q {
            let dir = pops.dir(q);
            for &i in &interior {
                h.f64(dir[i]);
            }
        }
        for &i in &interior {
            for a in 0..3 {
                h.f64(self.force_density().comp[a][i]);
            }
            h.f64(self.mass_source().data[i]);
        }
        let p = &self.particles;
        let mut by_id: Vec<usize> = (0..p.len()).collect();
        by_id.sort_unstable_by_key(|&k| p.id[k]);
        for k in by_id {
            h.word(p.id[k] as u64);
            for a in 0..3 {
                h.f64(p.x[a][k]);
                h.f64(p.v[a][k]);
                h.f64(p.fluid_force[a][k]);
            }
        }
        h.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::Fnv1a;

    fn hash(bytes: &[u8]) -> u64 {
        let mut h = Fnv1a::default();
        h.bytes(bytes);
        h.finish()
    }

    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        // Test vectors of the FNV reference implementation (Fowler, Noll, Vo).
        assert_eq!(hash(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(hash(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(hash(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn one_bit_of_state_changes_the_hash_but_the_storage_order_does_not() {
        let s = crate::verification::kernels::coupled_system(Default::default());
        let base = s.state_hash();
        let mut t = s.clone();
        t.particles.v[2][17] = f64::from_bits(t.particles.v[2][17].to_bits() ^ 1);
        assert_ne!(t.state_hash(), base);
        let mut u = s.clone();
        let reversed: Vec<u32> = (0..u.particles.len() as u32).rev().collect();
        u.particles.permute(&reversed);
        assert_eq!(u.state_hash(), base);
    }
}
