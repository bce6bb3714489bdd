//! Ranks as threads of one process: a [`Communicator`] over channels, so that a decomposed
//! run can be checked against the whole box by `cargo test` without MPI (the `mpi` feature
//! adds the same communicator over MPI).

use super::decomposition::Communicator;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Mutex;

/// What a message is, so that the two messages of a shift between the same pair of ranks
/// (on a ring of two, the rank below is the rank above) are told apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Tag {
    Down,
    Up,
    Gather,
}

const TAGS: usize = 3;

/// The sending end of a channel to one rank.
type Outbox = Sender<Vec<f64>>;
/// The receiving end of a channel from one rank.
type Inbox = Mutex<Receiver<Vec<f64>>>;

/// One rank's end of the channels between `size` in-process ranks.
#[derive(Debug)]
pub struct ThreadRank {
    rank: usize,
    size: usize,
    /// `to[dst][tag]`.
    to: Vec<Vec<Outbox>>,
    /// `from[src][tag]`.
    from: Vec<Vec<Inbox>>,
}

impl ThreadRank {
    /// The ends of `size` ranks, in rank order: give one to each thread.
    pub fn ranks(size: usize) -> Vec<ThreadRank> {
        // to[src][dst][tag] and from[dst][src][tag] are the two ends of one channel
        let mut to: Vec<Vec<Vec<Outbox>>> = (0..size).map(|_| vec![Vec::new(); size]).collect();
        let mut from: Vec<Vec<Vec<Inbox>>> = (0..size)
            .map(|_| (0..size).map(|_| Vec::new()).collect())
            .collect();
        for src in 0..size {
            for dst in 0..size {
                for _ in 0..TAGS {
                    let (s, r) = channel();
                    to[src][dst].push(s);
                    from[dst][src].push(Mutex::new(r));
                }
            }
        }
        to.into_iter()
            .zip(from)
            .enumerate()
            .map(|(rank, (to, from))| ThreadRank {
                rank,
                size,
                to,
                from,
            })
            .collect()
    }

    fn send(&self, dst: usize, tag: Tag, data: &[f64]) {
        self.to[dst][tag as usize]
            .send(data.to_vec())
            .expect("the other rank's thread ended");
    }

    fn receive(&self, src: usize, tag: Tag) -> Vec<f64> {
        self.from[src][tag as usize]
            .lock()
            .expect("lock")
            .recv()
            .expect("the other rank's thread ended")
    }
}

impl Communicator for ThreadRank {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn shift(&self, to_below: &[f64], to_above: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let below = (self.rank + self.size - 1) % self.size;
        let above = (self.rank + 1) % self.size;
        self.send(below, Tag::Down, to_below);
        self.send(above, Tag::Up, to_above);
        let from_below = self.receive(below, Tag::Up);
        let from_above = self.receive(above, Tag::Down);
        (from_below, from_above)
    }

    fn all_gather(&self, local: &[f64]) -> Vec<f64> {
        for dst in 0..self.size {
            self.send(dst, Tag::Gather, local);
        }
        (0..self.size)
            .flat_map(|src| self.receive(src, Tag::Gather))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifts_and_gathers_on_rings_of_one_two_and_three() {
        for size in 1..=3 {
            let ranks = ThreadRank::ranks(size);
            let results: Vec<_> = std::thread::scope(|s| {
                let handles: Vec<_> = ranks
                    .iter()
                    .map(|r| {
                        s.spawn(move || {
                            let me = r.rank() as f64;
                            let shifted = r.shift(&[me, -1.0], &[me, 1.0]);
                            (shifted, r.all_gather(&vec![me; r.rank() + 1]))
                        })
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            for (rank, ((from_below, from_above), gathered)) in results.into_iter().enumerate() {
                let below = ((rank + size - 1) % size) as f64;
                let above = ((rank + 1) % size) as f64;
                assert_eq!(from_below, vec![below, 1.0]);
                assert_eq!(from_above, vec![above, -1.0]);
                let expected: Vec<f64> = (0..size).flat_map(|r| vec![r as f64; r + 1]).collect();
                assert_eq!(gathered, expected);
            }
        }
    }
}
