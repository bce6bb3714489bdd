//! Tests of the slab spreading (`super`): split from `slab_spreading.rs` to keep it short.

use super::*;
use crate::fluid::simd::SimdLevel;

/// The bucketing is the particle indices stably sorted by slab, with each slab's start,
/// on the serial and the parallel path; so is the kept order after an unchanged bucketing,
/// and the order after slabs changed, a particle was added, or two particles of one slab
/// were swapped.
#[test]
fn a_kept_bucketing_is_a_fresh_one() {
    let grid = Grid::periodic_box([4, 4, 9]);
    let place = |n: usize, shift: f64| -> Vec<[f64; 3]> {
        (0..n)
            .map(|p| {
                let t = p as f64;
                [
                    (t * 1.37) % 4.0,
                    (t * 2.71) % 4.0,
                    (t * 0.913 + shift) % 9.0,
                ]
            })
            .collect()
    };
    // the definition: the indices stably sorted by slab, and where each slab starts
    let fresh = |particles: &Particles| {
        let slab_of: Vec<u32> = particles.x[2]
            .iter()
            .map(|&z| (z as usize).min(8) as u32 / SLAB as u32)
            .collect();
        let mut order: Vec<u32> = (0..slab_of.len() as u32).collect();
        order.sort_by_key(|&p| slab_of[p as usize]);
        let mut start = vec![0usize; 9usize.div_ceil(SLAB) + 1];
        for &s in &slab_of {
            start[s as usize + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        (slab_of, order, start)
    };
    let mut fast = FastParticles::default();
    let mut check = |particles: &Particles, what: &str| {
        fast.bucket(&grid, particles);
        let kept = (
            fast.slab_of.clone(),
            fast.slab_order.clone(),
            fast.slab_start.clone(),
        );
        assert_eq!(kept, fresh(particles), "{what}");
    };
    // more than PARALLEL_MIN_BUCKETING particles: the parallel chunks (and a last chunk that
    // is not full)
    let many = PARALLEL_MIN_BUCKETING + 1000;
    check(
        &Particles::at_rest(&place(many, 0.7), [4.0, 4.0, 9.0]),
        "many",
    );
    check(
        &Particles::at_rest(&place(many, 0.9), [4.0, 4.0, 9.0]),
        "many, moved",
    );
    let base = place(5000, 0.0);
    check(&Particles::at_rest(&base, [4.0, 4.0, 9.0]), "first");
    check(&Particles::at_rest(&base, [4.0, 4.0, 9.0]), "unchanged");
    check(
        &Particles::at_rest(&place(5000, 0.3), [4.0, 4.0, 9.0]),
        "moved",
    );
    check(
        &Particles::at_rest(&place(5001, 0.3), [4.0, 4.0, 9.0]),
        "one more",
    );
    // two particles of one slab swapped: no index changes its slab, and the kept order
    // (indices in storage order per slab) is still the order
    let mut swapped = place(5001, 0.3);
    let same: Vec<usize> = (0..swapped.len())
        .filter(|&p| (swapped[p][2] as usize) / SLAB == (swapped[0][2] as usize) / SLAB)
        .collect();
    swapped.swap(same[0], same[1]);
    check(
        &Particles::at_rest(&swapped, [4.0, 4.0, 9.0]),
        "swapped within a slab",
    );
}

/// A vector spread through the interleaved buffer gives each component the bits of a
/// scalar spread of that component into a zeroed array (the coupled step's use), whatever the
/// targets held before (both overwrite: a second call, and a call into targets holding other
/// values, give the same bits again).
#[test]
fn a_vector_spread_equals_three_scalar_spreads_bit_for_bit() {
    let grid = Grid::periodic_box([6, 5, 7]);
    // enough particles for parallel slabs, on and between nodes and next to the seam
    let pos: Vec<[f64; 3]> = (0..6000)
        .map(|p| {
            let t = p as f64;
            [(t * 1.37) % 6.0, (t * 2.71) % 5.0, (t * 0.913) % 7.0]
        })
        .collect();
    let particles = Particles::at_rest(&pos, [6.0, 5.0, 7.0]);
    let value = |p: usize| {
        let t = p as f64;
        [(t * 0.7).sin(), 1e-3 * (t * 1.3).cos(), -1.0 / (1.0 + t)]
    };
    let mut fast = FastParticles::default();
    fast.bucket(&grid, &particles);
    let zeroed = vec![0.0; grid.len()];
    let mut scalar = [zeroed.clone(), zeroed.clone(), zeroed.clone()];
    for (a, target) in scalar.iter_mut().enumerate() {
        fast.distribute_scalar(&grid, &particles, |p| value(p)[a], target);
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    // a scalar spread into an array holding other values (NaN, −0, ones) overwrites it too
    let held: Vec<f64> = (0..grid.len())
        .map(|i| [f64::NAN, -0.0, 1.0][i % 3])
        .collect();
    let mut again = held.clone();
    fast.distribute_scalar(&grid, &particles, |p| value(p)[0], &mut again);
    assert_eq!(bits(&again), bits(&scalar[0]), "scalar, into held values");
    let mut vector = [zeroed.clone(), held.clone(), held];
    for round in 0..2 {
        let [x, y, z] = &mut vector;
        fast.distribute_vector(&grid, &particles, value, [x, y, z]);
        for a in 0..3 {
            assert_eq!(
                bits(&vector[a]),
                bits(&scalar[a]),
                "round {round}, component {a}"
            );
        }
    }
}

/// The slab of a height equals the truncation to usize it replaced,
/// `(z as usize).min(nz − 1) / SLAB`, for positions in the box, at its edges and for broken
/// ones (NaN, negative, infinite, far beyond the top).
#[test]
fn the_slab_of_a_height_is_that_of_the_integer_truncation() {
    let nz = 9;
    let last = (nz - 1) as f64;
    let old = |z: f64| ((z as usize).min(nz - 1) / SLAB) as u32;
    let mut zs = vec![
        f64::NAN,
        -0.0,
        0.0,
        -5.0,
        -0.5,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    zs.extend([
        last + 0.999,
        nz as f64,
        nz as f64 - 1e-12,
        1e300,
        4.0,
        3.999_999_999,
    ]);
    zs.extend((0..900).map(|k| k as f64 * 0.01));
    for &z in &zs {
        assert_eq!(slab_of_height(z, 0.0, last), old(z), "z = {z}");
    }
    // a subdomain's origin
    assert_eq!(slab_of_height(13.5, 10.0, last), old(3.5));
    // the loop over particles, at each instruction-set level: the same slabs, and the flag
    // set exactly where one of them changed
    let want: Vec<u32> = zs.iter().map(|&z| old(z)).collect();
    for level in [SimdLevel::Baseline, SimdLevel::Avx2, SimdLevel::Avx512] {
        let level = level.supported_or_baseline();
        let mut slabs = want.clone();
        // SAFETY: a level this CPU supports (`supported_or_baseline`)
        let run =
            |z: &[f64], s: &mut [u32]| unsafe { find_slabs_variants::run(level, z, s, 0.0, last) };
        assert!(!run(&zs, &mut slabs), "{level:?}: nothing changed");
        assert_eq!(slabs, want, "{level:?}");
        slabs[5] += 1;
        assert!(run(&zs, &mut slabs), "{level:?}: one slab changed");
        assert_eq!(slabs, want, "{level:?}");
        let mut fresh = vec![0; zs.len()];
        run(&zs, &mut fresh);
        assert_eq!(fresh, want, "{level:?}");
    }
}

/// A slab spread puts each particle's value on its own stencil's corners, with its weights:
/// against particle-by-particle accumulation with `Stencil` into a zeroed array, allocated node
/// by allocated node (halo planes included, before any fold), equal to round-off (the sums run
/// in another order), for particles on and between nodes, in each slab's first and last cell
/// plane (whose upper corners are the shared plane's), at the box's faces, and with scalars
/// and vectors.
#[test]
fn a_slab_spread_puts_each_particle_on_its_stencil() {
    let grid = Grid::periodic_box([5, 6, 9]);
    let l = [5.0, 6.0, 9.0];
    let heights = [
        0.0,
        1e-12,
        0.5,
        1.0 - 1e-12,
        1.0,
        1.999_999,
        2.0,
        3.5,
        8.0,
        9.0 - 1e-9,
    ];
    let pos: Vec<[f64; 3]> = (0..5000)
        .map(|p| {
            let t = p as f64;
            let z = if p % 3 == 0 {
                heights[p % heights.len()] + 2.0 * ((p / 7) % 4) as f64
            } else {
                (t * 0.913) % 9.0
            };
            [(t * 1.37) % 5.0, (t * 2.71) % 6.0, z.min(9.0 - 1e-9)]
        })
        .collect();
    let particles = Particles::at_rest(&pos, l);
    let value = |p: usize| {
        [
            1.0 + (p % 7) as f64,
            0.5 + (p % 3) as f64,
            2.0 - 0.1 * (p % 5) as f64,
        ]
    };
    let map = StencilMap::new(&grid);
    let mut want = [
        vec![0.0; grid.len()],
        vec![0.0; grid.len()],
        vec![0.0; grid.len()],
    ];
    for (p, &x) in pos.iter().enumerate() {
        let st = map.stencil(x);
        for c in 0..8 {
            for a in 0..3 {
                want[a][st.idx[c]] += st.w[c] * value(p)[a];
            }
        }
    }
    let mut fast = FastParticles::default();
    fast.bucket(&grid, &particles);
    let mut scalar = vec![f64::NAN; grid.len()];
    fast.distribute_scalar(&grid, &particles, |p| value(p)[0], &mut scalar);
    let mut vector = [
        vec![1.0; grid.len()],
        vec![1.0; grid.len()],
        vec![1.0; grid.len()],
    ];
    let [x, y, z] = &mut vector;
    fast.distribute_vector(&grid, &particles, value, [x, y, z]);
    let total: f64 = want[0].iter().sum();
    assert!((total - (0..pos.len()).map(|p| value(p)[0]).sum::<f64>()).abs() < 1e-9);
    for i in 0..grid.len() {
        let near = |got: f64, want: f64| (got - want).abs() <= 1e-13 * (1.0 + want.abs());
        assert!(
            near(scalar[i], want[0][i]),
            "scalar, node {i}: {} against {}",
            scalar[i],
            want[0][i]
        );
        for a in 0..3 {
            assert!(
                near(vector[a][i], want[a][i]),
                "vector component {a}, node {i}: {} against {}",
                vector[a][i],
                want[a][i]
            );
        }
    }
}

/// The slab sums are each slab's sums over its particles in storage order, added one particle
/// at a time from zero, bit for bit (what makes them those of any rank count); for an odd and
/// an even number of slabs, on the serial and the parallel path, and with the non-finite flag
/// in the first slab only.
#[test]
fn slab_sums_are_each_slabs_sums_in_storage_order() {
    for (nz, n) in [(7, 300), (8, 300), (7, 6000), (10, 6000)] {
        let grid = Grid::periodic_box([4, 5, nz]);
        let pos: Vec<[f64; 3]> = (0..n)
            .map(|p| {
                let t = p as f64;
                // more particles low in the box: slabs of unequal sizes
                let z = (t * 0.913) % nz as f64;
                [(t * 1.37) % 4.0, (t * 2.71) % 5.0, z * z / nz as f64]
            })
            .collect();
        let mut particles = Particles::at_rest(&pos, [4.0, 5.0, nz as f64]);
        for p in 0..n {
            let t = p as f64;
            for a in 0..3 {
                particles.fluid_force[a][p] = (t * (1.1 + a as f64)).sin() * 10f64.powi(a as i32);
            }
        }
        let mut fast = FastParticles {
            weight: (0..n)
                .map(|p| {
                    let t = p as f64;
                    1e-3 * (t * 0.3).cos() - 1.0 / (1.0 + t)
                })
                .collect(),
            ..FastParticles::default()
        };
        fast.bucket(&grid, &particles);
        let slabs = nz.div_ceil(SLAB);
        // a tilted gravity: each component of F_G = w g formed and summed on its own
        let g = [0.3e-5, -0.7e-6, -1.5e-5];
        for non_finite in [false, true] {
            let got = fast.slab_sums(&particles, g, non_finite);
            assert_eq!(got.len(), slabs, "nz {nz}");
            for (k, sums) in got.iter().enumerate() {
                let mut want = [0.0; 7];
                for p in (0..n)
                    .filter(|&p| slab_of_height(pos[p][2], 0.0, (nz - 1) as f64) as usize == k)
                {
                    for a in 0..3 {
                        want[a] += fast.weight[p] * g[a];
                        want[3 + a] -= particles.fluid_force[a][p];
                    }
                }
                want[6] = if non_finite && k == 0 { 1.0 } else { 0.0 };
                assert_eq!(
                    sums.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "nz {nz}, {n} particles, slab {k}"
                );
            }
        }
    }
}
