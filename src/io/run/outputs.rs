//! The run's further outputs, each an [`Observer`]: the microstructure series (issue #17
//! item 5), the VTK series for ParaView, the final particles (`velocities.csv`, the final
//! microstructure and pair distributions) and the plots.

use super::observer::{LineFile, Observation, Observer, RunContext, SampleSteps};
use super::{output_error, RunError, MICROSTRUCTURE, MICROSTRUCTURE_SERIES, PAIR_DISTRIBUTION};
use crate::coupling::CoupledSystem;
use crate::io::progress::Progress;
use crate::io::{atomic, plots, vtk};
use crate::statistics::microstructure::{microstructure_csv, series_header, series_line};
use crate::statistics::FrameVelocities;
use std::path::Path;

/// The particle positions in id order (the order every position statistic sums in).
fn positions_by_id(system: &CoupledSystem) -> Vec<[f64; 3]> {
    let p = &system.particles;
    p.id_order()
        .into_iter()
        .map(|k| [p.x[0][k], p.x[1][k], p.x[2][k]])
        .collect()
}

/// The microstructure series as the checkpoint at time `t_max` knows it: the lines of an
/// earlier process up to that time (later ones are redone), or only the header.
fn series_up_to(path: &Path, header: &str, t_max: f64) -> String {
    let mut text = format!("{header}\n");
    if let Ok(old) = std::fs::read_to_string(path) {
        if old.lines().next() == Some(header) {
            let fields = header.split(',').count();
            for line in old.lines().skip(1) {
                // a line cut by a kill has fewer fields (and lies after the checkpoint anyway)
                let whole = line.split(',').count() == fields
                    && line.split(',').all(|v| v.parse::<f64>().is_ok());
                let t = line.split(',').next().and_then(|t| t.parse::<f64>().ok());
                if whole && t.is_some_and(|t| t <= t_max) {
                    text.push_str(line);
                    text.push('\n');
                }
            }
        }
    }
    text
}

/// `microstructure_series.csv`: `S(2π/L)` and the sub-box number variance at every sample
/// (runs of two or more particles).
pub struct MicrostructureSeries {
    particles: usize,
    samples: SampleSteps,
    file: Option<LineFile>,
}

impl MicrostructureSeries {
    /// The series of the run `ctx` of `particles` particles.
    pub fn new(particles: usize, ctx: &RunContext) -> Self {
        Self {
            particles,
            samples: ctx.samples(),
            file: None,
        }
    }
}

impl Observer for MicrostructureSeries {
    fn due(&self, n: u64, _stopping: bool) -> bool {
        self.samples.contains(n)
    }

    fn start(&mut self, ctx: &RunContext, resumed_at: Option<u64>) -> Result<(), RunError> {
        if !ctx.root {
            return Ok(());
        }
        let path = ctx.out.join(MICROSTRUCTURE_SERIES);
        let header = series_header(self.particles);
        let t_max = resumed_at.map_or(-1.0, |s| s as f64 / ctx.steps_per_stokes);
        let text = series_up_to(&path, &header, t_max);
        self.file = Some(LineFile::start(path, &text)?);
        Ok(())
    }

    fn observe(&mut self, at: &Observation) -> Result<(), RunError> {
        if let Some(file) = &mut self.file {
            let box_len = at.ctx.case.nodes_per_side as f64;
            let t = at.step as f64 / at.ctx.steps_per_stokes;
            file.line(&series_line(t, &positions_by_id(at.system), box_len))?;
        }
        Ok(())
    }

    fn finish(&mut self, _at: &Observation, _progress: &mut Progress) -> Result<(), RunError> {
        self.file = None;
        Ok(())
    }
}

/// The VTK series (`run.output_every_stokes`): `vtk/fluid_STEP.vti` and
/// `vtk/particles_STEP.vtp` with the `.pvd` collections, the initial state included. On a
/// decomposed run the fluid is gathered and rank 0 writes the whole box, the same file as a
/// one-process run.
pub struct VtkSeries {
    every: u64,
    fluid: Vec<(f64, String)>,
    particles: Vec<(f64, String)>,
}

impl VtkSeries {
    /// Outputs every `every` steps.
    pub fn new(every: u64) -> Self {
        Self {
            every,
            fluid: Vec::new(),
            particles: Vec::new(),
        }
    }

    fn record(&mut self, step: u64, steps_per_stokes: f64) {
        let t = step as f64 / steps_per_stokes;
        self.fluid.push((t, format!("vtk/fluid_{step:09}.vti")));
        self.particles
            .push((t, format!("vtk/particles_{step:09}.vtp")));
    }
}

impl Observer for VtkSeries {
    fn at_start(&self) -> bool {
        true
    }

    fn due(&self, n: u64, _stopping: bool) -> bool {
        n % self.every == 0
    }

    fn start(&mut self, ctx: &RunContext, resumed_at: Option<u64>) -> Result<(), RunError> {
        // the outputs an earlier process wrote up to the checkpoint (the initial state included)
        if let Some(done) = resumed_at {
            for step in (0..=done).step_by(self.every as usize) {
                self.record(step, ctx.steps_per_stokes);
            }
        }
        Ok(())
    }

    fn observe(&mut self, at: &Observation) -> Result<(), RunError> {
        // collective: every rank takes part in gathering the fluid
        let picture = vtk::FluidPicture::of(at.system);
        let ctx = at.ctx;
        self.record(at.step, ctx.steps_per_stokes);
        if !ctx.root {
            return Ok(());
        }
        let vtk_dir = ctx.out.join("vtk");
        std::fs::create_dir_all(&vtk_dir).map_err(output_error(&vtk_dir))?;
        let fluid = ctx.out.join(&self.fluid.last().expect("recorded").1);
        vtk::write_fluid(&picture, at.system, &fluid).map_err(output_error(&fluid))?;
        let particles = ctx.out.join(&self.particles.last().expect("recorded").1);
        vtk::write_particles(at.system, ctx.case.v_t, &particles)
            .map_err(output_error(&particles))?;
        for (name, entries) in [
            ("fluid.pvd", &self.fluid),
            ("particles.pvd", &self.particles),
        ] {
            let path = ctx.out.join(name);
            vtk::write_collection(entries, &path).map_err(output_error(&path))?;
        }
        Ok(())
    }
}

/// Per-particle velocities in the zero-volume-flux frame, over `V_t`, in id order.
fn velocities_csv(system: &CoupledSystem, v: &FrameVelocities, v_t: f64) -> String {
    let p = &system.particles;
    let order = p.id_order();
    let mut s = String::from("id,x,y,z,v_par_over_vt,v_x_over_vt,v_y_over_vt\n");
    for k in order {
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            p.id[k],
            p.x[0][k],
            p.x[1][k],
            p.x[2][k],
            v.par[k] / v_t,
            v.horizontal[0][k] / v_t,
            v.horizontal[1][k] / v_t
        ));
    }
    s
}

/// The final particles: `velocities.csv`, and for two or more particles the final
/// microstructure (issue #17 item 5) and the pair distributions (lattice units).
pub struct FinalParticles;

impl Observer for FinalParticles {
    fn finish(&mut self, at: &Observation, _progress: &mut Progress) -> Result<(), RunError> {
        let velocities = at.velocities();
        let ctx = at.ctx;
        if !ctx.root {
            return Ok(());
        }
        let path = ctx.out.join("velocities.csv");
        atomic::write(
            &path,
            velocities_csv(at.system, velocities, ctx.case.v_t).as_bytes(),
        )
        .map_err(output_error(&path))?;
        let positions = positions_by_id(at.system);
        if positions.len() >= 2 {
            let box_len = ctx.case.nodes_per_side as f64;
            let (micro, pairs) = microstructure_csv(&positions, box_len);
            for (name, text) in [(MICROSTRUCTURE, micro), (PAIR_DISTRIBUTION, pairs)] {
                let path = ctx.out.join(name);
                atomic::write(&path, text.as_bytes()).map_err(output_error(&path))?;
            }
        }
        Ok(())
    }
}

/// The plots of the folder's files ([`plots::plot_run`]), last; a plot that cannot be made is
/// a warning, not an error.
pub struct Plots;

impl Observer for Plots {
    fn finish(&mut self, at: &Observation, progress: &mut Progress) -> Result<(), RunError> {
        if at.ctx.root {
            match plots::plot_run(&at.ctx.out) {
                Ok(files) => progress.event("plots", &format!("{} files", files.len())),
                Err(e) => progress.event("warning", &format!("plots not made: {e}")),
            }
        }
        Ok(())
    }
}
