//! The ranks of an MPI job as a [`Communicator`] (cargo feature `mpi`; rsmpi over the system's
//! MPI library). Start the job with `mpirun -np N sedlbm ...`; each process is one rank and
//! holds one z-slab.

use super::decomposition::Communicator;
use mpi::collective::CommunicatorCollectives;
use mpi::datatype::PartitionMut;
use mpi::point_to_point::{send_receive_into_with_tags, send_receive_with_tags};
use mpi::topology::{Communicator as _, SimpleCommunicator};
use mpi::Threading;

/// Message tags of a shift.
const DOWN: mpi::Tag = 1;
const UP: mpi::Tag = 2;

/// The world of an MPI job. Its calls are made by one thread at a time (the thread that
/// steps the coupled system), as MPI's `MPI_THREAD_SERIALIZED` level allows.
pub struct MpiRanks {
    // dropped last: finalises MPI
    world: SimpleCommunicator,
    _universe: mpi::environment::Universe,
}

impl std::fmt::Debug for MpiRanks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "MpiRanks(rank {} of {})",
            self.world.rank(),
            self.world.size()
        )
    }
}

// SAFETY: MPI is initialised with `Threading::Serialized` (checked in `init`), so any thread may
// call it as long as no two do so at once; the coupled system makes its communicator calls
// from the one thread that steps it, outside its parallel loops.
unsafe impl Send for MpiRanks {}
// SAFETY: as above.
unsafe impl Sync for MpiRanks {}

impl MpiRanks {
    /// Initialises MPI (once per process).
    ///
    /// # Errors
    /// If MPI was initialised already or cannot give serialised thread support.
    pub fn init() -> Result<Self, String> {
        let (universe, threading) = mpi::initialize_with_threading(Threading::Serialized)
            .ok_or("MPI is initialised already")?;
        if threading < Threading::Serialized {
            return Err(format!(
                "the MPI library gives thread support {threading:?}; serialised calls from the stepping thread need at least Serialized"
            ));
        }
        let world = universe.world();
        Ok(Self {
            world,
            _universe: universe,
        })
    }

    /// Exchanges with one neighbour pair: sends `data` to `dest` and receives from `src`,
    /// lengths first (they may differ).
    fn send_receive(&self, data: &[f64], dest: i32, src: i32, tag: mpi::Tag) -> Vec<f64> {
        let to = self.world.process_at_rank(dest);
        let from = self.world.process_at_rank(src);
        let (len, _): (u64, _) = send_receive_with_tags(&(data.len() as u64), &to, tag, &from, tag);
        let mut buf = vec![0.0; len as usize];
        send_receive_into_with_tags(data, &to, tag, &mut buf[..], &from, tag);
        buf
    }
}

impl Communicator for MpiRanks {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn shift(&self, to_below: &[f64], to_above: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (rank, size) = (self.world.rank(), self.world.size());
        let below = (rank + size - 1) % size;
        let above = (rank + 1) % size;
        // down to the rank below while receiving what the rank above sends down; then up
        let from_above = self.send_receive(to_below, below, above, DOWN);
        let from_below = self.send_receive(to_above, above, below, UP);
        (from_below, from_above)
    }

    fn all_gather(&self, local: &[f64]) -> Vec<f64> {
        let size = self.world.size() as usize;
        let mut counts = vec![0 as mpi::Count; size];
        self.world
            .all_gather_into(&(local.len() as mpi::Count), &mut counts[..]);
        let displs: Vec<mpi::Count> = counts
            .iter()
            .scan(0, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect();
        let total = counts.iter().sum::<mpi::Count>() as usize;
        let mut out = vec![0.0; total];
        {
            let mut part = PartitionMut::new(&mut out[..], &counts[..], &displs[..]);
            self.world.all_gather_varcount_into(local, &mut part);
        }
        out
    }
}
