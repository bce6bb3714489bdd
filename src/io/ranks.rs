//! The ranks of a job as a run folder sees them (issue #19): who writes the folder's files
//! (rank 0), how the ranks agree on an error or a signal so that none is left waiting in an
//! exchange, and the per-rank checkpoint files of a decomposed run.
//!
//! A run on one process (no communicator) keeps the folder layout of a one-process run:
//! one `checkpoint.bin`. A run on `N > 1` ranks writes one file per rank and checkpoint step,
//! `checkpoint.rankRRRR-of-NNNN.stepSSSSSSSSSSSS.bin`; the files of an older step are removed
//! only once every rank has written the newer one, so that an interruption at any moment leaves
//! a complete set.

use crate::coupling::decomposition::Communicator;
use std::path::Path;
use std::sync::Arc;

/// The ranks of a job, seen from one of them. Every collective method must be called by all
/// ranks in the same order.
#[derive(Clone, Debug, Default)]
pub struct RunRanks {
    comm: Option<Arc<dyn Communicator>>,
}

/// An error every rank agreed on: the first failing rank's, in rank order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AgreedError {
    /// The failing rank.
    pub rank: usize,
    /// A class the caller chose for the error (for instance its exit code).
    pub class: u8,
    /// Its message.
    pub message: String,
}

impl RunRanks {
    /// One process, the whole box.
    pub fn single() -> Self {
        Self { comm: None }
    }

    /// The ranks of `comm` (`None`: one process).
    pub fn new(comm: Option<Arc<dyn Communicator>>) -> Self {
        Self { comm }
    }

    /// The communicator (`None` on one process).
    pub fn comm(&self) -> Option<Arc<dyn Communicator>> {
        self.comm.clone()
    }

    /// This rank.
    pub fn rank(&self) -> usize {
        self.comm.as_ref().map_or(0, |c| c.rank())
    }

    /// Number of ranks.
    pub fn size(&self) -> usize {
        self.comm.as_ref().map_or(1, |c| c.size())
    }

    /// Whether this rank writes the folder's shared files (rank 0).
    pub fn is_root(&self) -> bool {
        self.rank() == 0
    }

    /// Every rank's `local`, in rank order (collective; `local` itself on one process).
    pub fn gather(&self, local: &[f64]) -> Vec<f64> {
        match &self.comm {
            Some(c) => c.all_gather(local),
            None => local.to_vec(),
        }
    }

    /// Collective: `Ok` where every rank's result is `Ok`, else on every rank the error of the
    /// first rank (in rank order) that failed, with its class and message. On one process the
    /// error itself.
    pub fn agree<T>(&self, result: Result<T, (u8, String)>) -> Result<T, AgreedError> {
        let Some(comm) = &self.comm else {
            return result.map_err(|(class, message)| AgreedError {
                rank: 0,
                class,
                message,
            });
        };
        // [failed, class, length, bytes...] per rank
        let local: Vec<f64> = match &result {
            Ok(_) => vec![0.0, 0.0, 0.0],
            Err((class, message)) => {
                let mut v = vec![1.0, f64::from(*class), message.len() as f64];
                v.extend(message.bytes().map(f64::from));
                v
            }
        };
        let all = comm.all_gather(&local);
        let mut at = 0;
        for rank in 0..comm.size() {
            let (failed, class, len) = (all[at], all[at + 1], all[at + 2] as usize);
            if failed != 0.0 {
                let bytes: Vec<u8> = all[at + 3..at + 3 + len].iter().map(|&b| b as u8).collect();
                return Err(AgreedError {
                    rank,
                    class: class as u8,
                    message: String::from_utf8_lossy(&bytes).into_owned(),
                });
            }
            at += 3 + len;
        }
        result.map_err(|_| unreachable!("a failed rank is found above"))
    }

    /// Collective: the largest signal number any rank has received (`own` on one process).
    /// Slurm and `mpirun` signal every rank, but not at the same step; agreeing makes every
    /// rank stop after the same one.
    pub fn signal(&self, own: Option<i32>) -> Option<i32> {
        match &self.comm {
            None => own,
            Some(c) => {
                let all = c.all_gather(&[own.map_or(0.0, f64::from)]);
                let max = all.into_iter().fold(0.0, f64::max);
                (max > 0.0).then_some(max as i32)
            }
        }
    }

    /// Collective: the newest of `saved` (this rank's checkpoint steps) that every rank has.
    pub fn newest_common_step(&self, saved: &[u64]) -> Option<u64> {
        let counts = self.gather(&[saved.len() as f64]);
        let lists = self.gather(&saved.iter().map(|&s| s as f64).collect::<Vec<_>>());
        let mut offset = 0;
        let mut common: Option<Vec<u64>> = None;
        for &count in &counts {
            let list: Vec<u64> = lists[offset..offset + count as usize]
                .iter()
                .map(|&s| s as u64)
                .collect();
            offset += count as usize;
            common = Some(match common {
                None => list,
                Some(c) => c.into_iter().filter(|s| list.contains(s)).collect(),
            });
        }
        common.unwrap_or_default().into_iter().max()
    }
}

/// The checkpoint file of `rank` of `ranks` at `step` (a decomposed run's).
pub fn checkpoint_name(rank: usize, ranks: usize, step: u64) -> String {
    format!("checkpoint.rank{rank:04}-of-{ranks:04}.step{step:012}.bin")
}

/// The steps of `rank`'s checkpoint files of a `ranks`-rank run in `dir` (ascending), and the
/// rank counts of the per-rank checkpoint files there of any other count.
pub fn checkpoint_steps(dir: &Path, rank: usize, ranks: usize) -> (Vec<u64>, Vec<usize>) {
    let mine = format!("checkpoint.rank{rank:04}-of-{ranks:04}.step");
    let mut steps = Vec::new();
    let mut counts = Vec::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        if let Some(step) = name
            .strip_prefix(&mine)
            .and_then(|r| r.strip_suffix(".bin"))
            .and_then(|r| r.parse().ok())
        {
            steps.push(step);
        } else if let Some(n) = name
            .strip_prefix("checkpoint.rank")
            .and_then(|r| r.get(8..12))
            .and_then(|r| r.parse::<usize>().ok())
        {
            if n != ranks {
                counts.push(n);
            }
        }
    }
    steps.sort_unstable();
    counts.sort_unstable();
    counts.dedup();
    (steps, counts)
}

/// The rank counts whose checkpoints `dir` holds: 1 for a one-process `checkpoint.bin`, `N`
/// for per-rank files of an `N`-rank run (ascending).
pub fn checkpoint_rank_counts(dir: &Path) -> Vec<usize> {
    let mut counts = checkpoint_steps(dir, 0, 0).1;
    if dir.join(super::checkpoint::FILE_NAME).exists() {
        counts.insert(0, 1);
    }
    counts.dedup();
    counts
}

/// Whether `dir` holds a checkpoint of any rank count.
pub fn has_checkpoint(dir: &Path) -> bool {
    !checkpoint_rank_counts(dir).is_empty()
}

/// How to resume a folder whose checkpoints were written on `counts` ranks.
pub fn resume_hint(dir: &Path, counts: &[usize]) -> String {
    let how = |n: usize| {
        if n == 1 {
            format!("`sedlbm run --resume {}` on one process", dir.display())
        } else {
            format!("`mpirun -np {n} sedlbm run --resume {}`", dir.display())
        }
    };
    counts
        .iter()
        .map(|&n| how(n))
        .collect::<Vec<_>>()
        .join(" or ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::thread_ranks::ThreadRank;

    #[test]
    fn every_rank_gets_the_first_failing_ranks_message() {
        let ranks = ThreadRank::ranks(3);
        let results: Vec<_> = std::thread::scope(|s| {
            let handles: Vec<_> = ranks
                .into_iter()
                .map(|r| {
                    s.spawn(move || {
                        let me = r.rank();
                        let ranks = RunRanks::new(Some(Arc::new(r)));
                        let ok = ranks.agree::<()>(Ok(()));
                        let one = ranks.agree::<()>(if me >= 1 {
                            Err((7, format!("rank {me} says ü")))
                        } else {
                            Ok(())
                        });
                        let signal = ranks.signal((me == 2).then_some(15));
                        let common = ranks.newest_common_step(&[10, 20 + me as u64 * 10, 5]);
                        (ok, one, signal, common)
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for (ok, one, signal, common) in results {
            assert_eq!(ok, Ok(()));
            assert_eq!(
                one,
                Err(AgreedError {
                    rank: 1,
                    class: 7,
                    message: "rank 1 says ü".into()
                })
            );
            assert_eq!(signal, Some(15));
            assert_eq!(common, Some(10));
        }
        let single = RunRanks::single();
        assert_eq!(single.signal(None), None);
        assert_eq!(
            single.agree::<()>(Err((2, "x".into()))).unwrap_err().rank,
            0
        );
    }

    #[test]
    fn checkpoint_files_are_found_by_rank_count() {
        let dir = std::env::temp_dir().join(format!("sedlbm-rankfiles-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert!(!has_checkpoint(&dir));
        for (rank, ranks, step) in [(0, 2, 40), (1, 2, 40), (0, 2, 20), (3, 4, 8)] {
            std::fs::write(dir.join(checkpoint_name(rank, ranks, step)), b"").unwrap();
        }
        assert_eq!(checkpoint_steps(&dir, 0, 2), (vec![20, 40], vec![4]));
        assert_eq!(checkpoint_steps(&dir, 1, 2), (vec![40], vec![4]));
        assert_eq!(checkpoint_rank_counts(&dir), vec![2, 4]);
        std::fs::write(dir.join(crate::io::checkpoint::FILE_NAME), b"").unwrap();
        assert_eq!(checkpoint_rank_counts(&dir), vec![1, 2, 4]);
        assert!(resume_hint(&dir, &[1, 2]).contains("mpirun -np 2"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
