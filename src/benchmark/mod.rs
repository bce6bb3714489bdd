//! `sedlbm bench`: the speed of the fluid kernels and of the coupled step, measured as medians
//! of repeated samples, with the machine and build they ran on (issue #4, item 4).
//!
//! * Fluid: MLUPS (million node updates per second) of one whole periodic step of each kernel
//!   on 32³, 64³ and 128³, with the node values ρ, u written (as the coupled step needs them)
//!   and without (as a pure fluid step, and as the peer kernels run).
//! * Coupled: time per step and particle-steps per second of the fast path for the paper's base
//!   case (50³, φ = 0.01, L/d_p = 200, d_p/h = 0.25: 152 789 particles) and a quarter-size box
//!   (32³, L/d_p = 128, 0.26 of the volume), with the time per phase; the reference path on the
//!   base case for the ratio.
//! * Flatness: the cost per node and per particle of the fast coupled step at fixed φ from
//!   L/d_p = 52 to 400 (13³ to 100³ nodes, 2 700 to 1.2 million particles), at one thread (the
//!   cost of the algorithm and the memory hierarchy alone) and at the bench's thread count (which
//!   adds the start-up of each parallel loop, a fixed cost per step that small boxes feel).
//! * Memory per node and per particle (heap bytes actually held).
//! * The in-place streaming limit ([`streaming`]): a read-modify-write sweep of 18 f64 arrays of
//!   n³ at the bench's thread count, alternated with the fast kernel on 64³ and 128³, and the
//!   kernel's fraction of it.
//! * Optionally the peer: lbmpy's in-place D3Q19 kernels (MRT with Guo forcing, SRT) on 64³ and
//!   128³, alternated with the fast kernel so that the ratios of medians come from one run.

pub mod machine;
pub mod peer;
pub mod streaming;
pub mod timing;

use crate::cases::setup::{build_system, initial_positions};
use crate::cases::{derive, CaseInputs};
use crate::coupling::{CoupledSystem, PhaseTimes};
use crate::fluid::parallel::with_workers_awake;
use crate::fluid::{
    kernel_by_name, FluidKernel, FluidLattice, Forcing, Grid, SchemeParams, YBoundary,
};
use crate::particles::closures::LiftVorticity;
use machine::Machine;
use peer::{PeerComparison, PeerSetup};
use serde::Serialize;
use std::collections::BTreeMap;
use timing::{time_steps, Sampling, StepTime};

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Worker threads in use (reported; the pool is set up by the caller).
    pub threads: usize,
    /// Fewer and shorter samples: the whole run in under two minutes.
    pub quick: bool,
    /// Run the peer comparison with this setup.
    pub peer: Option<PeerSetup>,
}

/// Fluid figures of one kernel on one grid.
#[derive(Clone, Debug, Serialize)]
pub struct FluidFigures {
    /// MLUPS of the step with the node values written (the coupled solver's configuration).
    pub mlups: f64,
    /// MLUPS without the node values (a pure fluid step).
    pub mlups_no_node_values: f64,
    /// The timing behind `mlups`.
    pub step: StepTime,
    /// The timing behind `mlups_no_node_values`.
    pub step_no_node_values: StepTime,
}

/// Figures of the coupled step for one case.
#[derive(Clone, Debug, Serialize)]
pub struct CoupledFigures {
    /// `L/d_p` of the case.
    pub l_over_dp: f64,
    /// Fluid nodes.
    pub nodes: usize,
    /// Particles.
    pub particles: usize,
    /// Kernel (the fast kernel takes the fast particle path).
    pub kernel: String,
    /// Median time per coupled step.
    pub ms_per_step: f64,
    /// Particles times steps per second.
    pub particle_steps_per_s: f64,
    /// Time per node and step, ns.
    pub ns_per_node: f64,
    /// Time per particle and step, ns.
    pub ns_per_particle: f64,
    /// Mean time per step of each phase over all timed steps, ms.
    pub phases_ms: BTreeMap<&'static str, f64>,
    /// The timing behind `ms_per_step`.
    pub step: StepTime,
}

/// Memory actually held by the fast coupled system of the base case.
#[derive(Clone, Debug, Serialize)]
pub struct Memory {
    /// Bytes per fluid node: populations (one buffer with the in-place fast kernel), node values,
    /// coupling fields and the fast path's packed fields, halo included.
    pub bytes_per_node: f64,
    /// Bytes per particle: position, velocity, last fluid force, id and fast-path buffers.
    pub bytes_per_particle: f64,
    /// Bytes per fluid node of the same system stepped with the reference kernel instead: its
    /// second population buffer, and the vorticity and fluid-acceleration fields its particle
    /// path interpolates, in place of the fast path's packed node values.
    pub reference_kernel_bytes_per_node: f64,
}

/// The flatness table at one thread count.
#[derive(Clone, Debug, Serialize)]
pub struct Flatness {
    /// Worker threads of this table.
    pub threads: usize,
    /// One row per `L/d_p`.
    pub rows: Vec<CoupledFigures>,
    /// Largest over smallest time per node (equal to that per particle at fixed φ up to
    /// the rounding of the particle count): 1 is perfectly flat.
    pub max_over_min_per_node: f64,
    /// The same for the time per particle.
    pub max_over_min_per_particle: f64,
    /// Largest over smallest time per node over `L/d_p` = 100–400, the range of issue #16's
    /// target (the smallest box, 13³ nodes, is dominated by the pool's wake-ups).
    pub max_over_min_per_node_100_to_400: f64,
}

/// Everything `sedlbm bench` measured.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Worker threads.
    pub threads: usize,
    /// Whether the quick settings were used.
    pub quick: bool,
    /// Machine and build.
    pub machine: Machine,
    /// `fluid[kernel][n]`.
    pub fluid: BTreeMap<String, BTreeMap<String, FluidFigures>>,
    /// Fast over reference MLUPS per grid (node values written, as both run in a coupled step).
    pub fluid_speedup: BTreeMap<String, f64>,
    /// The fast kernel (node values written) at [`CLIFF_SIZES`], whose allocated rows are a
    /// multiple of 8 nodes: the grids where arrays packed back to back would share their
    /// offsets within a page. Each beside the grid of [`FLUID_SIZES`] two nodes larger.
    pub fluid_cliff: BTreeMap<String, FluidFigures>,
    /// `coupled["base" | "base_self_correction" | "base_oseen_filtered" | "quarter" | "base_reference"]`.
    pub coupled: BTreeMap<String, CoupledFigures>,
    /// Memory per node and per particle.
    pub memory: Memory,
    /// Cost per node and particle against the box size: at one thread (where no start-up of
    /// parallel loops enters) and, if more, at the bench's thread count.
    pub flatness: Vec<Flatness>,
    /// `streaming_limit[n]`: the fast kernel against the in-place streaming limit.
    pub streaming_limit: BTreeMap<String, StreamingFigures>,
    /// The peer comparisons (one per lbmpy variant and grid), if run.
    pub peer: Option<Vec<PeerComparison>>,
}

/// The fast kernel against this machine's in-place streaming limit on one grid, alternated.
#[derive(Clone, Debug, Serialize)]
pub struct StreamingFigures {
    /// Node updates per second (millions) of the in-place sweep of 18 arrays, median of rounds.
    pub limit_mlups: f64,
    /// The same in GB/s (one read and one write of 18 doubles per node).
    pub limit_gb_per_s: f64,
    /// The fast kernel without node values, median of rounds.
    pub fast_mlups: f64,
    /// `fast_mlups / limit_mlups`.
    pub ratio: f64,
    /// The sweep's MLUPS, one per round.
    pub limit_rounds: Vec<f64>,
    /// The kernel's MLUPS, one per round.
    pub fast_rounds: Vec<f64>,
}

/// Grids of the streaming-limit comparison.
pub const STREAMING_SIZES: [usize; 2] = [64, 128];

/// Alternates the fast kernel (no node values) and the in-place sweep on `n³`.
fn streaming_figures(fast: &dyn FluidKernel, n: usize, quick: bool) -> StreamingFigures {
    let sampling = fluid_sampling(quick);
    let (mut limit, mut kernel) = (Vec::new(), Vec::new());
    for _ in 0..if quick { 1 } else { 3 } {
        kernel.push(mlups(
            n,
            fluid_step_time(fast, n, false, sampling).median_ms,
        ));
        limit.push(mlups(n, streaming::sweep_time(n, sampling).median_ms));
    }
    let (l, k) = (timing::median(&limit), timing::median(&kernel));
    StreamingFigures {
        limit_mlups: l,
        limit_gb_per_s: l * 1e6 * (2 * streaming::ARRAYS * 8) as f64 / 1e9,
        fast_mlups: k,
        ratio: k / l,
        limit_rounds: limit,
        fast_rounds: kernel,
    }
}

/// Grids of the fluid benchmark.
pub const FLUID_SIZES: [usize; 3] = [32, 64, 128];

/// Grids checked for a cache cliff (allocated extents 64 and 128), each two nodes smaller than
/// one of [`FLUID_SIZES`].
pub const CLIFF_SIZES: [usize; 2] = [62, 126];

fn fluid_sampling(quick: bool) -> Sampling {
    Sampling {
        warmup_steps: 3,
        step_multiple: 2, // the fast kernel alternates two kinds of step
        min_sample_s: if quick { 0.15 } else { 0.5 },
        samples: if quick { 3 } else { 7 },
    }
}

/// Times one whole periodic fluid step of `kernel` on `n³`.
pub fn fluid_step_time(
    kernel: &dyn FluidKernel,
    n: usize,
    node_values: bool,
    sampling: Sampling,
) -> StepTime {
    let mut lattice = FluidLattice::new(
        Grid::periodic_box([n; 3]),
        SchemeParams::paper(0.01),
        YBoundary::Periodic,
    )
    .expect("valid viscosity");
    lattice.write_node_values = node_values;
    time_steps(sampling, || kernel.step(&mut lattice, &Forcing::none()))
}

/// MLUPS of `n³` nodes at `ms` per step.
pub fn mlups(n: usize, ms: f64) -> f64 {
    (n * n * n) as f64 / (ms * 1e-3) / 1e6
}

/// The coupled system of the paper's base case with `L/d_p` changed.
pub fn base_case_system(l_over_dp: f64) -> CoupledSystem {
    base_case_variant(l_over_dp, BaseVariant::Default)
}

/// The readings the coupled bench times besides the default.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseVariant {
    /// The paper's readings (the defaults).
    Default,
    /// `self_correction = true` (issue #16's second target).
    SelfCorrection,
    /// `lift_vorticity = "oseen_filtered"`, issue #17's reading for Fig. 6a (a spectral filter
    /// per step).
    OseenFilteredLift,
}

/// The base case's system with `L/d_p` changed and one reading changed.
pub fn base_case_variant(l_over_dp: f64, variant: BaseVariant) -> CoupledSystem {
    let mut inputs = CaseInputs {
        l_over_dp,
        ..CaseInputs::paper_base()
    };
    match variant {
        BaseVariant::Default => {}
        BaseVariant::SelfCorrection => inputs.coupling.self_correction = true,
        BaseVariant::OseenFilteredLift => {
            inputs.closures.lift_vorticity = LiftVorticity::OseenFiltered
        }
    }
    let case = derive(&inputs).expect("the base case is valid");
    build_system(&inputs, &case, &initial_positions(&inputs, &case))
}

/// Times the coupled step of `system` with `kernel`.
pub fn coupled_figures(
    mut system: CoupledSystem,
    l_over_dp: f64,
    kernel: &dyn FluidKernel,
    sampling: Sampling,
) -> CoupledFigures {
    let nodes = system.fluid.grid().interior_len();
    let particles = system.particles.len();
    // as a run takes the steps between its checks, samples and checkpoints (`io::run`):
    // without storing the collision's node values
    system.fluid.write_node_values = false;
    let mut reset = true;
    let step = time_steps(sampling, || {
        if reset && system.phase_times.steps as usize == sampling.warmup_steps {
            system.phase_times = PhaseTimes::default();
            reset = false;
        }
        // as a run steps (`io::run`): the pool's workers polling between the step's loops
        with_workers_awake(|| system.step(kernel)).expect("the base case steps");
    });
    let ms = step.median_ms;
    let pt = system.phase_times;
    let per = |s: f64| s * 1e3 / pt.steps.max(1) as f64;
    let phases_ms = BTreeMap::from([
        ("sort", per(pt.sort)),
        ("grid", per(pt.grid)),
        ("particles", per(pt.particles)),
        ("spreading", per(pt.spreading)),
        ("sources", per(pt.sources)),
        ("fluid", per(pt.fluid)),
    ]);
    CoupledFigures {
        l_over_dp,
        nodes,
        particles,
        kernel: kernel.name().to_string(),
        ms_per_step: ms,
        particle_steps_per_s: particles as f64 / (ms * 1e-3),
        ns_per_node: ms * 1e6 / nodes as f64,
        ns_per_particle: ms * 1e6 / particles.max(1) as f64,
        phases_ms,
        step,
    }
}

fn ratio_spread(values: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    hi / lo
}

/// The coupled step of the base case at `L/d_p` = 52 (13³ nodes) to 400 (100³ nodes), on
/// `threads` workers: the current pool (as the other coupled figures) if it has that many,
/// a pool of its own otherwise.
fn flatness_table(
    threads: usize,
    quick: bool,
    fast: &dyn FluidKernel,
    progress: &mut impl FnMut(&str),
) -> Flatness {
    let own = (rayon::current_num_threads() != threads).then(|| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool")
    });
    let mut rows = Vec::new();
    for l_over_dp in [52.0, 100.0, 200.0, 400.0] {
        let s = Sampling {
            warmup_steps: 2,
            step_multiple: if quick { 2 } else { 8 },
            min_sample_s: if quick { 0.2 } else { 1.0 },
            samples: 3,
        };
        let measure = || coupled_figures(base_case_system(l_over_dp), l_over_dp, fast, s);
        let f = match &own {
            Some(pool) => pool.install(measure),
            None => measure(),
        };
        progress(&format!(
            "flatness, {threads} thread(s), L/d_p = {l_over_dp:>3}: {:8.2} ms/step, {:6.1} ns/node, {:6.1} ns/particle",
            f.ms_per_step, f.ns_per_node, f.ns_per_particle
        ));
        rows.push(f);
    }
    Flatness {
        threads,
        max_over_min_per_node: ratio_spread(rows.iter().map(|r| r.ns_per_node)),
        max_over_min_per_particle: ratio_spread(rows.iter().map(|r| r.ns_per_particle)),
        max_over_min_per_node_100_to_400: ratio_spread(
            rows.iter()
                .filter(|r| r.l_over_dp >= 100.0)
                .map(|r| r.ns_per_node),
        ),
        rows,
    }
}

/// Runs the benchmarks, reporting progress lines to `progress`.
pub fn run(options: &BenchOptions, mut progress: impl FnMut(&str)) -> BenchReport {
    let quick = options.quick;
    let fast = kernel_by_name("fast").expect("built-in");
    let reference = kernel_by_name("reference").expect("built-in");

    // the fluid step of `kernel` on n³ with and without writing the node values
    let mut figures = |kernel: &dyn FluidKernel, n: usize, what: &str| {
        let sampling = fluid_sampling(quick);
        let with = fluid_step_time(kernel, n, true, sampling);
        let without = fluid_step_time(kernel, n, false, sampling);
        let f = FluidFigures {
            mlups: mlups(n, with.median_ms),
            mlups_no_node_values: mlups(n, without.median_ms),
            step: with,
            step_no_node_values: without,
        };
        progress(&format!(
            "fluid {:>9} {n:>3}³: {:7.1} MLUPS ({:7.1} without node values){what}",
            kernel.name(),
            f.mlups,
            f.mlups_no_node_values
        ));
        f
    };
    let mut fluid: BTreeMap<String, BTreeMap<String, FluidFigures>> = BTreeMap::new();
    for kernel in [&fast, &reference] {
        for n in FLUID_SIZES {
            fluid
                .entry(kernel.name().to_string())
                .or_default()
                .insert(n.to_string(), figures(kernel.as_ref(), n, ""));
        }
    }
    let fluid_cliff = CLIFF_SIZES
        .iter()
        .map(|&n| {
            let f = figures(fast.as_ref(), n, "; cache-cliff check");
            (n.to_string(), f)
        })
        .collect();

    let streaming_limit: BTreeMap<String, StreamingFigures> = STREAMING_SIZES
        .iter()
        .map(|&n| {
            let f = streaming_figures(fast.as_ref(), n, quick);
            progress(&format!(
                "streaming limit {n:>3}³: {:.1} MLUPS ({:.1} GB/s); fast kernel {:.1} MLUPS, {:.0}% of it",
                f.limit_mlups,
                f.limit_gb_per_s,
                f.fast_mlups,
                100.0 * f.ratio
            ));
            (n.to_string(), f)
        })
        .collect();

    let fluid_speedup = FLUID_SIZES
        .iter()
        .map(|n| {
            let k = n.to_string();
            (
                k.clone(),
                fluid["fast"][&k].mlups / fluid["reference"][&k].mlups,
            )
        })
        .collect();

    let coupled_sampling = |multiple: usize, min_s: f64| Sampling {
        warmup_steps: 2,
        step_multiple: multiple,
        min_sample_s: min_s,
        samples: if quick { 3 } else { 5 },
    };
    let mut coupled = BTreeMap::new();
    // whole sort intervals, so the amortised sort is included
    let sort = crate::coupling::fast_particles::SORT_INTERVAL as usize;
    let multiple = if quick { 16 } else { sort };
    for (name, l_over_dp, variant) in [
        ("base", 200.0, BaseVariant::Default),
        ("base_self_correction", 200.0, BaseVariant::SelfCorrection),
        ("base_oseen_filtered", 200.0, BaseVariant::OseenFilteredLift),
        ("quarter", 128.0, BaseVariant::Default),
    ] {
        let system = base_case_variant(l_over_dp, variant);
        let f = coupled_figures(
            system,
            l_over_dp,
            fast.as_ref(),
            coupled_sampling(multiple, 0.5),
        );
        progress(&format!(
            "coupled {name:>8} ({} nodes, {} particles), fast path: {:.2} ms/step, {:.3e} particle-steps/s",
            f.nodes, f.particles, f.ms_per_step, f.particle_steps_per_s
        ));
        coupled.insert(name.to_string(), f);
    }
    {
        let system = base_case_system(200.0);
        let s = if quick {
            Sampling {
                warmup_steps: 1,
                step_multiple: 1,
                min_sample_s: 0.3,
                samples: 1,
            }
        } else {
            coupled_sampling(1, 1.0)
        };
        let f = coupled_figures(system, 200.0, reference.as_ref(), s);
        progress(&format!(
            "coupled     base, reference path: {:.2} ms/step",
            f.ms_per_step
        ));
        coupled.insert("base_reference".to_string(), f);
    }

    let memory = {
        // heap bytes after one step, per interior node and per particle
        let held = |kernel: &dyn FluidKernel| {
            let mut system = base_case_system(200.0);
            system.step(kernel).expect("the base case steps");
            let (grid_bytes, particle_bytes) = system.heap_bytes();
            let nodes = system.fluid.grid().interior_len() as f64;
            (
                grid_bytes as f64 / nodes,
                particle_bytes as f64 / system.particles.len() as f64,
            )
        };
        let (bytes_per_node, bytes_per_particle) = held(fast.as_ref());
        Memory {
            bytes_per_node,
            bytes_per_particle,
            reference_kernel_bytes_per_node: held(reference.as_ref()).0,
        }
    };
    progress(&format!(
        "memory: {:.0} B per node, {:.0} B per particle",
        memory.bytes_per_node, memory.bytes_per_particle
    ));

    let mut flatness = Vec::new();
    let mut counts = vec![1];
    if options.threads > 1 {
        counts.push(options.threads);
    }
    for threads in counts {
        flatness.push(flatness_table(threads, quick, fast.as_ref(), &mut progress));
    }

    let peer = options.peer.as_ref().map(|setup| {
        peer::compare_all(setup, fast.as_ref(), options.threads, quick, &mut progress)
    });

    BenchReport {
        threads: options.threads,
        quick,
        machine: Machine::detect(options.threads),
        fluid,
        fluid_speedup,
        fluid_cliff,
        streaming_limit,
        coupled,
        memory,
        flatness,
        peer,
    }
}

/// The report as markdown tables (as pasted in the README).
pub fn markdown(r: &BenchReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "Machine: {} ({} logical CPUs, {} threads used), fast kernel {}; build {} {}.\n\n",
        r.machine.cpu,
        r.machine.logical_cpus,
        r.threads,
        r.machine.fast_kernel_simd,
        r.machine.build.profile,
        r.machine.build.target
    ));
    s.push_str(
        "| fluid step, MLUPS (node values written / not) | 32³ | 64³ | 128³ |\n|---|---|---|---|\n",
    );
    for k in ["fast", "reference"] {
        s.push_str(&format!("| {k} |"));
        for n in FLUID_SIZES {
            let f = &r.fluid[k][&n.to_string()];
            s.push_str(&format!(
                " {:.1} / {:.1} |",
                f.mlups, f.mlups_no_node_values
            ));
        }
        s.push('\n');
    }
    s.push_str("| fast / reference |");
    for n in FLUID_SIZES {
        s.push_str(&format!(" {:.1}× |", r.fluid_speedup[&n.to_string()]));
    }
    s.push_str("\n\n| cache-cliff check, MLUPS (node values written / not) | 62³ | 64³ | 126³ | 128³ |\n|---|---|---|---|---|\n| fast |");
    for n in [62, 64, 126, 128] {
        let f = r
            .fluid_cliff
            .get(&n.to_string())
            .unwrap_or_else(|| &r.fluid["fast"][&n.to_string()]);
        s.push_str(&format!(
            " {:.1} / {:.1} |",
            f.mlups, f.mlups_no_node_values
        ));
    }
    s.push_str(&format!("\n\n| in-place streaming limit, {} thread(s) | sweep of 18 arrays, MLUPS (GB/s) | fast kernel, MLUPS | fast / limit |\n|---|---|---|---|\n", r.threads));
    for (n, f) in &r.streaming_limit {
        s.push_str(&format!(
            "| {n}³ | {:.1} ({:.1}) | {:.1} | {:.2} |\n",
            f.limit_mlups, f.limit_gb_per_s, f.fast_mlups, f.ratio
        ));
    }
    s.push_str("\n| coupled step | nodes | particles | ms/step | particle-steps/s | sort | grid | particles | spreading | sources | fluid |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (name, f) in &r.coupled {
        s.push_str(&format!(
            "| {name} ({}) | {} | {} | {:.2} | {:.3e} |",
            f.kernel, f.nodes, f.particles, f.ms_per_step, f.particle_steps_per_s
        ));
        for p in ["sort", "grid", "particles", "spreading", "sources", "fluid"] {
            s.push_str(&format!(" {:.2} |", f.phases_ms[p]));
        }
        s.push('\n');
    }
    s.push_str(&format!(
        "\nMemory: {:.0} B per node, {:.0} B per particle ({:.0} B per node with the reference kernel).\n\n",
        r.memory.bytes_per_node,
        r.memory.bytes_per_particle,
        r.memory.reference_kernel_bytes_per_node
    ));
    for table in &r.flatness {
        s.push_str(&format!(
            "| L/d_p, {} thread(s) | nodes | particles | ms/step | ns per node | ns per particle |\n|---|---|---|---|---|---|\n",
            table.threads
        ));
        for f in &table.rows {
            s.push_str(&format!(
                "| {} | {} | {} | {:.2} | {:.1} | {:.1} |\n",
                f.l_over_dp, f.nodes, f.particles, f.ms_per_step, f.ns_per_node, f.ns_per_particle
            ));
        }
        s.push_str(&format!(
            "\nLargest / smallest cost per node, {} thread(s): {:.2}; per particle: {:.2}; per node over L/d_p = 100–400 (issue #16's range): {:.2}.\n\n",
            table.threads,
            table.max_over_min_per_node,
            table.max_over_min_per_particle,
            table.max_over_min_per_node_100_to_400
        ));
    }
    if let Some(p) = &r.peer {
        s.push('\n');
        s.push_str(&peer::markdown(p));
    }
    s
}
