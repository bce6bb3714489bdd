//! `determinism/ranks/{2,4}`: the case of issue #7 — 48³ nodes, 20 000 particles, 500 steps —
//! run on 2 and on 4 ranks (slabs along z, ranks as threads of this process talking through
//! [`ThreadRank`] channels, the same calls the MPI communicator makes) ends in the same
//! particle positions, velocities and fluid forces, the same fluid velocity at every node and
//! the same state fingerprint (populations, lagged force and mass source of every node) as the
//! run on the whole box: every double is compared, and none may differ.
//!
//! Why the bits can agree: the fluid step is local to a node once the halo planes hold the
//! neighbours' populations; a particle's closures read only the packed fields at its 8
//! corners; every sum that feeds back (the slab sums of `F_G`, the per-plane sums of the
//! back-coupling and of the compensating force's terms) is formed per plane or per spreading
//! slab and added in plane order over all ranks; a node's spread value is its own slab's sum
//! plus one sum from the slab below, on this rank or the one below; and the particles of a
//! slab are taken in the order of the one list of all particles (order keys, kept through
//! migration and sorting).
//!
//! `determinism/ranks/oseen_filtered/3` repeats it with the Oseen-filtered lift, whose filter
//! needs the whole box: every rank gathers u* and transforms the whole box as one rank does.

use crate::cases::setup::{build_rank_system, initial_positions};
use crate::cases::{derive, CaseInputs, LatticeCase, PlacementKind};
use crate::coupling::decomposition::Communicator;
use crate::coupling::thread_ranks::ThreadRank;
use crate::coupling::CoupledSystem;
use crate::fluid::FastKernel;
use crate::verification::{Case, Row, Suite};
use std::sync::Arc;

/// Steps of the comparison.
const STEPS: usize = 500;
/// Particles.
const PARTICLES: usize = 20_000;

/// 48³ nodes (`L/d_p = 192`, `d_p/h = 0.25`), 20 000 random particles, `Re_p = 0.6`, 100
/// steps per Stokes time.
pub fn inputs() -> CaseInputs {
    CaseInputs {
        re_p: 0.6,
        l_over_dp: 192.0,
        steps_per_stokes: 100.0,
        particles: Some(PARTICLES),
        placement: PlacementKind::Random,
        seed: 7,
        ..CaseInputs::paper_base()
    }
}

/// What a run ends with: `(id, [x, v, fluid force])` per particle in id order, and u* at every
/// interior node of the box (x fastest, then y, z; three components per node).
#[derive(Debug, PartialEq)]
pub struct EndState {
    /// Particles by id.
    pub particles: Vec<(u32, [f64; 9])>,
    /// Node velocities.
    pub u: Vec<f64>,
    /// The state fingerprint (populations, lagged force and mass source per plane, particles).
    pub hash: u64,
}

/// What this rank holds at the end (the hash is collective: every rank computes it).
fn local_state(s: &CoupledSystem) -> EndState {
    let p = &s.particles;
    let particles = (0..p.len())
        .map(|k| {
            let mut v = [0.0; 9];
            for a in 0..3 {
                v[a] = p.x[a][k];
                v[3 + a] = p.v[a][k];
                v[6 + a] = p.fluid_force[a][k];
            }
            (p.id[k], v)
        })
        .collect();
    let grid = s.fluid.grid();
    let u = grid
        .interior()
        .flat_map(|[x, y, z]| s.fluid.u.at(grid.interior_index(x, y, z)))
        .collect();
    EndState {
        particles,
        u,
        hash: s.state_hash(),
    }
}

/// The end state after `steps` fast-kernel steps of `case` on `ranks` ranks (1: the whole box).
pub fn run_on_ranks(
    inputs: &CaseInputs,
    case: &LatticeCase,
    ranks: usize,
    steps: usize,
) -> EndState {
    let positions = initial_positions(inputs, case);
    let kernel = FastKernel::new();
    let run = |comm: Option<Arc<dyn Communicator>>| {
        let mut s = build_rank_system(inputs, case, &positions, comm);
        for _ in 0..steps {
            s.step(&kernel).expect("valid step");
        }
        local_state(&s)
    };
    let mut parts: Vec<EndState> = if ranks == 1 {
        vec![run(None)]
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = ThreadRank::ranks(ranks)
                .into_iter()
                .map(|r| scope.spawn(|| run(Some(Arc::new(r)))))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("a rank's thread"))
                .collect()
        })
    };
    // slabs in rank order are the z-planes in order
    let u = parts.iter().flat_map(|p| p.u.iter().copied()).collect();
    let mut particles: Vec<(u32, [f64; 9])> = parts
        .iter_mut()
        .flat_map(|p| p.particles.drain(..))
        .collect();
    particles.sort_by_key(|p| p.0);
    EndState {
        particles,
        u,
        hash: parts[0].hash,
    }
}

/// How many doubles of `b` differ from `a` in their bits (a missing particle counts 9).
pub fn differing(a: &EndState, b: &EndState) -> usize {
    let bits = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .filter(|(p, q)| p.to_bits() != q.to_bits())
            .count()
    };
    let mut n = bits(&a.u, &b.u) + 3 * a.u.len().abs_diff(b.u.len());
    // the populations, the lagged force and the mass source, through the fingerprint
    n += usize::from(a.hash != b.hash);
    n += 9 * a.particles.len().abs_diff(b.particles.len());
    for (p, q) in a.particles.iter().zip(&b.particles) {
        n += if p.0 == q.0 { bits(&p.1, &q.1) } else { 9 };
    }
    n
}

/// Steps of the comparison with the Oseen-filtered lift.
const FILTERED_STEPS: usize = 200;

/// `determinism/ranks/oseen_filtered/3`: the same comparison with
/// `lift_vorticity = "oseen_filtered"` (issue #17's reading for Fig. 6a), whose filter
/// transforms the whole box: 24³ nodes (`L/d_p = 96`), 3000 particles, on 3 ranks of 8 planes.
pub fn filtered_inputs() -> CaseInputs {
    let mut i = CaseInputs {
        l_over_dp: 96.0,
        particles: Some(3000),
        ..inputs()
    };
    i.closures.lift_vorticity = crate::particles::closures::LiftVorticity::OseenFiltered;
    i
}

/// The quick-suite cases: one row per rank count, and the filtered lift's row.
pub fn cases() -> Vec<Case> {
    let filtered = "determinism/ranks/oseen_filtered".to_string();
    let filtered_row = format!("{filtered}/3");
    let filtered_case = Case::new(
        filtered,
        vec![filtered_row.clone()],
        Suite::Quick,
        move |_| {
            let inputs = filtered_inputs();
            let case = derive(&inputs).expect("a valid case");
            let whole = run_on_ranks(&inputs, &case, 1, FILTERED_STEPS);
            let split = run_on_ranks(&inputs, &case, 3, FILTERED_STEPS);
            vec![Row::within(
            filtered_row.clone(),
            &format!("doubles differing from 1 rank after {FILTERED_STEPS} steps with the Oseen-filtered lift, 24^3 nodes, 3000 particles (x, V, force; u at every node; +1 if the state hash differs)"),
            differing(&whole, &split) as f64,
            0.0,
            0.0,
        )
        .with_kernel("fast")]
        },
    );
    let name = "determinism/ranks".to_string();
    let ids: Vec<String> = [2, 4].iter().map(|r| format!("{name}/{r}")).collect();
    let rows = ids.clone();
    vec![
        Case::new(name, ids, Suite::Quick, move |_| {
            let inputs = inputs();
            let case = derive(&inputs).expect("a valid case");
            let whole = run_on_ranks(&inputs, &case, 1, STEPS);
            [2, 4]
            .iter()
            .zip(&rows)
            .map(|(&ranks, id)| {
                let split = run_on_ranks(&inputs, &case, ranks, STEPS);
                Row::within(
                    id.clone(),
                    &format!("doubles differing from 1 rank after {STEPS} steps, 48^3 nodes, {PARTICLES} particles (x, V, force; u at every node; +1 if the state hash differs)"),
                    differing(&whole, &split) as f64,
                    0.0,
                    0.0,
                )
                .with_kernel("fast")
            })
            .collect()
        }),
        filtered_case,
    ]
}
