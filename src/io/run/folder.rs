//! The checkpoints of a run folder on any rank count: one `checkpoint.bin` on one process,
//! one file per rank and checkpoint step on `N > 1` ranks ([`crate::io::ranks`]). A run
//! resumes on the rank count that wrote its checkpoints; another count is refused with the
//! counts found.

use super::observer::Observer;
use super::{output_error, RunError, RESOLVED_CASE};
use crate::coupling::CoupledSystem;
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::ranks::{
    checkpoint_name, checkpoint_rank_counts, checkpoint_steps, resume_hint, RunRanks,
};
use std::path::{Path, PathBuf};

/// A run folder's checkpoints, seen from one rank.
pub struct Checkpoints<'a> {
    out: &'a Path,
    ranks: &'a RunRanks,
    case_hash: String,
    seed: u64,
}

impl<'a> Checkpoints<'a> {
    /// The checkpoints of the run of `case_hash` (seed `seed`) in `out`.
    pub fn new(out: &'a Path, ranks: &'a RunRanks, case_hash: String, seed: u64) -> Self {
        Self {
            out,
            ranks,
            case_hash,
            seed,
        }
    }

    /// This rank's file of step `step`.
    fn path(&self, step: u64) -> PathBuf {
        match self.ranks.size() {
            1 => self.out.join(checkpoint::FILE_NAME),
            n => self.out.join(checkpoint_name(self.ranks.rank(), n, step)),
        }
    }

    /// How to resume this folder on this job's rank count.
    pub fn resume_command(&self) -> String {
        resume_hint(self.out, &[self.ranks.size()])
    }

    /// Collective: the checkpoint this rank continues from (`resume`), or `None` for a run
    /// that starts, after checking that the folder holds no other run.
    pub fn load(&self, resume: bool) -> Result<Option<Checkpoint>, RunError> {
        let size = self.ranks.size();
        // every rank reads the same folder; rank 0 judges it for all
        let counts = checkpoint_rank_counts(self.out);
        if !resume {
            // a folder whose run stopped before its first checkpoint holds nothing to lose
            let verdict = if self.ranks.is_root() && !counts.is_empty() {
                Err(RunError::Resume(format!(
                    "{} holds a run already: continue it with {}, or choose another --out folder",
                    self.out.display(),
                    resume_hint(self.out, &counts)
                )))
            } else {
                Ok(())
            };
            return super::agree(self.ranks, verdict).map(|()| None);
        }
        let step = if size == 1 {
            self.out.join(checkpoint::FILE_NAME).exists().then_some(0)
        } else {
            let (mine, _) = checkpoint_steps(self.out, self.ranks.rank(), size);
            self.ranks.newest_common_step(&mine)
        };
        let Some(step) = step else {
            let others: Vec<usize> = counts.into_iter().filter(|&n| n != size).collect();
            let mut message = if others.is_empty() {
                format!(
                    "{} has no checkpoint to resume{} (the run stopped before its first one); start it again with `sedlbm run {} --out {}`",
                    self.out.display(),
                    if size > 1 { format!(" that all {size} ranks wrote") } else { String::new() },
                    self.out.join(RESOLVED_CASE).display(),
                    self.out.display()
                )
            } else {
                format!(
                    "{} holds checkpoints of {} rank(s), not {size}: resume it with {}",
                    self.out.display(),
                    others
                        .iter()
                        .map(|n| n.to_string())
                        .collect::<Vec<_>>()
                        .join(" and "),
                    resume_hint(self.out, &others)
                )
            };
            if size > 1 && others.is_empty() {
                message.push_str(" (or a checkpoint file of some rank is missing)");
            }
            return Err(RunError::Resume(message));
        };
        let path = self.path(step);
        let read = Checkpoint::read(&path, Some(&self.case_hash))
            .map_err(|e| RunError::Resume(e.to_string()));
        super::agree(self.ranks, read).map(Some)
    }

    /// Collective: writes every rank's checkpoint of the current state with the observers'
    /// shares; on several ranks the files of older steps go once all ranks have written.
    pub fn save(
        &self,
        system: &CoupledSystem,
        observers: &[&dyn Observer],
    ) -> Result<(), RunError> {
        let step = system.fluid.time();
        let mut c = Checkpoint {
            state: system.save_state(),
            samples: Vec::new(),
            accumulators: Vec::new(),
            case_hash: self.case_hash.clone(),
            seed: self.seed,
        };
        for o in observers {
            o.save(&mut c);
        }
        let path = self.path(step);
        let written = c.write(&path).map_err(output_error(&path));
        super::agree(self.ranks, written)?;
        let size = self.ranks.size();
        if size > 1 {
            for old in checkpoint_steps(self.out, self.ranks.rank(), size).0 {
                if old < step {
                    let _ = std::fs::remove_file(self.out.join(checkpoint_name(
                        self.ranks.rank(),
                        size,
                        old,
                    )));
                }
            }
        }
        Ok(())
    }

    /// For a failure message: where the last good checkpoint is kept, if there is one.
    pub fn kept_note(&self) -> String {
        let size = self.ranks.size();
        let any = if size == 1 {
            self.out.join(checkpoint::FILE_NAME).exists()
        } else {
            !checkpoint_steps(self.out, self.ranks.rank(), size)
                .0
                .is_empty()
        };
        if !any {
            String::new()
        } else if size == 1 {
            format!(
                ", the last good checkpoint is kept in {}",
                self.path(0).display()
            )
        } else {
            format!(
                ", the last good checkpoints of the {size} ranks are kept in {}",
                self.out.display()
            )
        }
    }
}
