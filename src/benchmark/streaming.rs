//! The in-place streaming limit of this machine (issue #16): the time of a sweep that reads and
//! writes back 18 f64 arrays of n³ in place, with no arithmetic but a sign flip, at the
//! thread count of the run. An in-place (AA-pattern) lattice-Boltzmann step of 18 populations
//! moves the same bytes per node (one read and one write of each population), so its MLUPS
//! over this sweep's node rate is the fraction of the memory system's reach it attains.
//!
//! The sweep visits the nodes plane by plane, all 18 arrays within a plane, as the fast kernel
//! does; the planes are shared out over the thread pool, and the arrays are first touched the
//! same way, so that the pages lie where the threads read them.

use super::timing::{time_steps, Sampling, StepTime};
use rayon::prelude::*;

/// Populations of the lattice (D3Q18: the FCHC projection without the rest particle).
pub const ARRAYS: usize = 18;

/// `n³` nodes of [`ARRAYS`] arrays, swept in place.
pub struct InPlaceSweep {
    n: usize,
    arrays: Vec<Vec<f64>>,
}

impl InPlaceSweep {
    /// Allocates the arrays, first touched plane by plane on the pool.
    pub fn new(n: usize) -> Self {
        let plane = n * n;
        let arrays = (0..ARRAYS)
            .map(|q| {
                let mut a = vec![0.0f64; n * plane];
                a.par_chunks_mut(plane).enumerate().for_each(|(z, p)| {
                    p.iter_mut()
                        .enumerate()
                        .for_each(|(i, v)| *v = (q * 7 + z + i) as f64);
                });
                a
            })
            .collect();
        Self { n, arrays }
    }

    /// One sweep: every value of every array read and written back with its sign flipped.
    pub fn sweep(&mut self) {
        let plane = self.n * self.n;
        let mut by_plane: Vec<Vec<&mut [f64]>> = (0..self.n).map(|_| Vec::new()).collect();
        for a in &mut self.arrays {
            for (z, p) in a.chunks_mut(plane).enumerate() {
                by_plane[z].push(p);
            }
        }
        by_plane.par_iter_mut().for_each(|arrays| {
            for a in arrays.iter_mut() {
                for v in a.iter_mut() {
                    *v = -*v;
                }
            }
        });
    }

    /// A checksum that depends on every value (so the sweeps cannot be elided).
    pub fn checksum(&self) -> f64 {
        self.arrays.iter().map(|a| a.iter().sum::<f64>()).sum()
    }
}

/// Times [`InPlaceSweep::sweep`] on `n³` (call inside the pool of the thread count wanted).
pub fn sweep_time(n: usize, sampling: Sampling) -> StepTime {
    let mut s = InPlaceSweep::new(n);
    let t = time_steps(sampling, || s.sweep());
    std::hint::black_box(s.checksum());
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two sweeps give back every value; one flips every sign.
    #[test]
    fn a_sweep_flips_every_value_and_two_restore_them() {
        let mut s = InPlaceSweep::new(6);
        let before = s.arrays.clone();
        s.sweep();
        for (a, b) in s.arrays.iter().zip(&before) {
            assert!(a.iter().zip(b).all(|(x, y)| *x == -*y));
        }
        s.sweep();
        assert_eq!(s.arrays, before);
        assert_eq!(s.arrays.len(), ARRAYS);
        assert!(s.arrays.iter().all(|a| a.len() == 216));
    }
}
