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
    /// The fingerprint of the state: time; per interior z-plane in order, a hash of its
    /// populations (natural layout, direction by direction), lagged force density and mass
    /// source; then per particle (in id order) its position, velocity and the force it last
    /// gave the fluid. Formed plane by plane, it is the same for any decomposition (on a slab
    /// the call is collective: the plane hashes and the particles are gathered).
    pub fn state_hash(&self) -> u64 {
        let grid = self.fluid.grid();
        let pops = self.fluid.populations();
        let [nx, ny, nz] = grid.n();
        let (force, source) = (self.force_density(), self.mass_source());
        let planes: Vec<f64> = (0..nz)
            .map(|z| {
                let nodes: Vec<usize> = (0..ny)
                    .flat_map(|y| (0..nx).map(move |x| grid.interior_index(x, y, z)))
                    .collect();
                let mut h = Fnv1a::default();
                for q in 0..crate::lattice::Q {
                    let dir = pops.dir(q);
                    for &i in &nodes {
                        h.f64(dir[i]);
                    }
                }
                for &i in &nodes {
                    for a in 0..3 {
                        h.f64(force.comp[a][i]);
                    }
                    h.f64(source.data[i]);
                }
                // carried as the bits of a double through the gather
                f64::from_bits(h.finish())
            })
            .collect();
        let planes = self.gather(&planes);
        let p = &self.particles;
        let mut rows = Vec::with_capacity(p.len() * 10);
        for k in 0..p.len() {
            rows.push(p.id[k] as f64);
            for a in 0..3 {
                rows.extend([p.x[a][k], p.v[a][k], p.fluid_force[a][k]]);
            }
        }
        let rows = self.gather(&rows);
        let mut by_id: Vec<&[f64]> = rows.chunks_exact(10).collect();
        by_id.sort_unstable_by_key(|r| r[0] as u32);
        let mut h = Fnv1a::default();
        h.word(self.fluid.time());
        for plane in planes {
            h.word(plane.to_bits());
        }
        for r in by_id {
            h.word(r[0] as u64);
            for v in &r[1..] {
                h.f64(*v);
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
