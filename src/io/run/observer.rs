//! What the run loop drives: observers of the coupled system, each with its cadence, its rank
//! role and its share of the checkpoint (issue #19 item 6). The loop steps the system and,
//! after each step, hands the observers that are due an [`Observation`]; adding an output is
//! one new [`Observer`] and no edit of the loop.
//!
//! **Rank roles.** On a decomposed run every rank runs every observer (they are collective).
//! A [`Role::Root`] observer sees the particles of all ranks, gathered to every rank in the
//! order of the one list, and forms on every rank the same numbers as a one-process run; only
//! rank 0 writes its files. A [`Role::EveryRank`] observer sees its rank's own slab and
//! particles (the stability check). Collective calls ([`Observation::velocities`],
//! [`crate::coupling::CoupledSystem::gather`]) must be made on every rank, before any
//! root-only write, so that a failed write does not leave the other ranks waiting.

use super::RunError;
use crate::cases::LatticeCase;
use crate::coupling::CoupledSystem;
use crate::io::checkpoint::Checkpoint;
use crate::io::progress::Progress;
use crate::statistics::{frame_velocities, snapshot_of, FrameVelocities, Snapshot};
use std::cell::OnceCell;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::PathBuf;

/// Which part of a decomposed system an observer sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The particles of all ranks (gathered) and the rank's fluid slab; forms the same numbers
    /// on every rank; rank 0 writes.
    Root,
    /// Its rank's own slab and particles; acts on every rank (errors are agreed by the loop).
    EveryRank,
}

/// What every observer of a run knows about it.
#[derive(Clone, Debug)]
pub struct RunContext {
    /// The run folder.
    pub out: PathBuf,
    /// Whether this rank writes the folder's files (rank 0).
    pub root: bool,
    /// Ranks of the job.
    pub ranks: usize,
    /// Steps of the whole run.
    pub steps: u64,
    /// Steps between two samples of the time series.
    pub sample_every: u64,
    /// Steps between two checkpoints.
    pub checkpoint_every: u64,
    /// First step of the averaging window.
    pub window_start: u64,
    /// Steps per Stokes time.
    pub steps_per_stokes: f64,
    /// The case in lattice units.
    pub case: LatticeCase,
}

impl RunContext {
    /// The steps the time series samples.
    pub fn samples(&self) -> SampleSteps {
        SampleSteps {
            every: self.sample_every,
            last: self.steps,
        }
    }
}

/// The steps a run samples: its sampling grid and its last step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleSteps {
    /// Steps between two samples.
    pub every: u64,
    /// The run's last step.
    pub last: u64,
}

impl SampleSteps {
    /// Whether step `n` is sampled.
    pub fn contains(&self, n: u64) -> bool {
        n % self.every == 0 || n == self.last
    }
}

/// The system after a step, as observers see it. The frame velocities and the sample are
/// formed once, by the first observer that asks (collectively: see the module documentation).
pub struct Observation<'a> {
    /// The system (on a decomposed run: with every particle for a [`Role::Root`] observer).
    pub system: &'a CoupledSystem,
    /// Completed steps.
    pub step: u64,
    /// The run.
    pub ctx: &'a RunContext,
    velocities: OnceCell<FrameVelocities>,
    snapshot: OnceCell<Snapshot>,
}

impl<'a> Observation<'a> {
    /// The observation of `system` after `step` steps.
    pub fn new(system: &'a CoupledSystem, step: u64, ctx: &'a RunContext) -> Self {
        Self {
            system,
            step,
            ctx,
            velocities: OnceCell::new(),
            snapshot: OnceCell::new(),
        }
    }

    /// The particle velocities in the zero-volume-flux frame (collective).
    pub fn velocities(&self) -> &FrameVelocities {
        self.velocities
            .get_or_init(|| frame_velocities(self.system))
    }

    /// The sample of the time series (collective).
    pub fn snapshot(&self) -> &Snapshot {
        self.snapshot
            .get_or_init(|| snapshot_of(self.system, self.velocities()))
    }
}

/// An observer of a run: what it does after the steps it is due, what it keeps in the
/// checkpoint, and what it writes at the end.
pub trait Observer {
    /// Which part of a decomposed system it sees.
    fn role(&self) -> Role {
        Role::Root
    }

    /// Whether it observes the initial state of a run that starts (not one that resumes).
    fn at_start(&self) -> bool {
        false
    }

    /// Whether it acts after step `n` (`stopping`: a signal stops the run after this step).
    /// The same answer on every rank. Never, for an observer of the end only.
    fn due(&self, _n: u64, _stopping: bool) -> bool {
        false
    }

    /// Takes its share of a checkpoint that a resumed run continues from; returns warnings.
    fn restore(&mut self, _from: &Checkpoint, _ctx: &RunContext) -> Result<Vec<String>, RunError> {
        Ok(Vec::new())
    }

    /// Prepares its files before the first step of this process (`resumed_at`: the step of
    /// the checkpoint it continues from).
    fn start(&mut self, _ctx: &RunContext, _resumed_at: Option<u64>) -> Result<(), RunError> {
        Ok(())
    }

    /// Acts on the system after a step it is due (or on the initial state, see
    /// [`Self::at_start`]).
    fn observe(&mut self, _at: &Observation) -> Result<(), RunError> {
        Ok(())
    }

    /// Puts its share into a checkpoint being written.
    fn save(&self, _into: &mut Checkpoint) {}

    /// Writes its end-of-run output (after `summary.json`).
    fn finish(&mut self, _at: &Observation, _progress: &mut Progress) -> Result<(), RunError> {
        Ok(())
    }
}

/// A file of lines that a run appends to: rewritten at the start of a process with what the
/// checkpoint knows (atomically), then appended to and flushed line by line.
pub struct LineFile {
    writer: BufWriter<File>,
    path: PathBuf,
}

impl LineFile {
    /// Writes `text` to `path` and opens it for appending.
    pub fn start(path: PathBuf, text: &str) -> Result<Self, RunError> {
        crate::io::atomic::write(&path, text.as_bytes()).map_err(super::output_error(&path))?;
        let file = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(super::output_error(&path))?;
        Ok(Self {
            writer: BufWriter::new(file),
            path,
        })
    }

    /// Appends `line` and a newline, flushed.
    pub fn line(&mut self, line: &str) -> Result<(), RunError> {
        writeln!(self.writer, "{line}")
            .and_then(|()| self.writer.flush())
            .map_err(super::output_error(&self.path))
    }
}
