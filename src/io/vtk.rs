//! VTK XML output for ParaView (through `vtkio`): the fluid as image data (`.vti`: ρ, u, φ_p,
//! vorticity on the nodes, spacing h = 1, and the particle velocity mapped on the cells for
//! Fig. 2-like slices), the particles as poly data (`.vtp`: positions with
//! velocity, |V|/V_t, the interphase force on the particle and the id), and `.pvd` collections
//! that ParaView opens as time series (time in Stokes times). Velocities are in the lattice
//! frame, the frame of the fluid's u (the statistics and the mid-plane plot use the
//! zero-volume-flux frame instead).

use super::atomic;
use crate::coupling::grid_ops::vorticity;
use crate::coupling::mapping::fill_halo;
use crate::coupling::CoupledSystem;
use crate::fluid::{Grid, VectorField};
use crate::statistics::correlation::cell_means;
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataArray, DataSet, Extent, ImageDataPiece, Piece,
    PolyDataPiece, Version, VertexNumbers, Vtk,
};

fn interior<T: Copy>(grid: &Grid, data: &[T]) -> Vec<T> {
    let n = grid.n();
    let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
    for z in 0..n[2] {
        for y in 0..n[1] {
            for x in 0..n[0] {
                out.push(data[grid.interior_index(x, y, z)]);
            }
        }
    }
    out
}

fn interleaved(grid: &Grid, v: &VectorField) -> Vec<f64> {
    let comps: Vec<Vec<f64>> = v.comp.iter().map(|c| interior(grid, c)).collect();
    (0..comps[0].len())
        .flat_map(|i| [comps[0][i], comps[1][i], comps[2][i]])
        .collect()
}

fn export(vtk: Vtk, path: &Path) -> std::io::Result<()> {
    atomic::write_with(path, |w| {
        vtk.write_xml(w)
            .map_err(|e| std::io::Error::other(format!("VTK: {e:?}")))
    })
}

/// The fluid fields a `.vti` holds, on the interior nodes of the whole box (x fastest, then
/// y, then z). On a decomposed run they are gathered from every rank's slab in rank order,
/// which is z order, so that rank 0 writes the file of a one-process run.
#[derive(Clone, Debug, PartialEq)]
pub struct FluidPicture {
    /// Nodes of the whole box per axis.
    pub n: [usize; 3],
    /// Completed steps.
    pub step: u64,
    /// Density at the current time ([`CoupledSystem::node_values_now`]: the current
    /// populations, whether or not the last step stored its node values).
    pub rho: Vec<f64>,
    /// Fluid velocity at the current time ([`CoupledSystem::node_values_now`]).
    pub u: [Vec<f64>; 3],
    /// Particle volume fraction.
    pub phi_p: Vec<f64>,
}

impl FluidPicture {
    /// The fields of `system` now (collective on a decomposed run).
    pub fn of(system: &CoupledSystem) -> Self {
        let grid = system.fluid.grid();
        let (rho, u) = system.node_values_now();
        let whole = |data: &[f64]| system.gather(&interior(grid, data));
        Self {
            n: grid.global(),
            step: system.fluid.time(),
            rho: whole(&rho.data),
            u: [0, 1, 2].map(|a| whole(&u.comp[a])),
            phi_p: whole(&system.volume_fraction().data),
        }
    }
}

/// Writes `fluid` as `.vti`, with the velocity of `system`'s particles (all of them) mapped
/// on the cells.
pub fn write_fluid(
    fluid: &FluidPicture,
    system: &CoupledSystem,
    path: &Path,
) -> std::io::Result<()> {
    let n = fluid.n;
    let grid = Grid::periodic_box(n);
    let mut u = VectorField::filled(&grid, [0.0; 3]);
    let mut k = 0;
    for z in 0..n[2] {
        for y in 0..n[1] {
            for x in 0..n[0] {
                let i = grid.interior_index(x, y, z);
                for a in 0..3 {
                    u.comp[a][i] = fluid.u[a][k];
                }
                k += 1;
            }
        }
    }
    let pairs = grid.periodic_halo_pairs();
    for c in &mut u.comp {
        fill_halo(c, &pairs);
    }
    let mut omega = VectorField::filled(&grid, [0.0; 3]);
    vorticity(&grid, &u, &mut omega);
    // the particle velocity mapped on the cells [i, i+1)³, stored at their corner node i (the
    // paper's Fig. 2: a slice of it through the middle of the box), zero where a cell holds no
    // particle
    let p = &system.particles;
    let positions: Vec<[f64; 3]> = (0..p.len()).map(|k| p.position(k)).collect();
    let cells: Vec<Vec<f64>> = (0..3)
        .map(|a| cell_means(&positions, &p.v[a], n).0)
        .collect();
    let particle_velocity: Vec<f64> = (0..cells[0].len())
        .flat_map(|i| [cells[0][i], cells[1][i], cells[2][i]])
        .collect();
    let point = vec![
        Attribute::DataArray(DataArray::scalars("rho", 1).with_data(fluid.rho.clone())),
        Attribute::DataArray(DataArray::vectors("u").with_data(interleaved(&grid, &u))),
        Attribute::DataArray(DataArray::scalars("phi_p", 1).with_data(fluid.phi_p.clone())),
        Attribute::DataArray(DataArray::vectors("vorticity").with_data(interleaved(&grid, &omega))),
        Attribute::DataArray(DataArray::vectors("particle_velocity").with_data(particle_velocity)),
    ];
    let last = n.map(|k| k as i32 - 1);
    let extent = Extent::Ranges([0..=last[0], 0..=last[1], 0..=last[2]]);
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: format!("sedlbm fluid, step {}", fluid.step),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::ImageData {
            extent: extent.clone(),
            origin: [0.0; 3],
            spacing: [1.0; 3],
            meta: None,
            pieces: vec![Piece::Inline(Box::new(ImageDataPiece {
                extent,
                data: Attributes {
                    point,
                    cell: vec![],
                },
            }))],
        },
    };
    export(vtk, path)
}

/// Writes the particles at the current time as `.vtp` (`v_t` scales `|V|/V_t`).
pub fn write_particles(system: &CoupledSystem, v_t: f64, path: &Path) -> std::io::Result<()> {
    let p = &system.particles;
    let n = p.len();
    let triple = |a: &[crate::memory::PlacedArray; 3], sign: f64| -> Vec<f64> {
        (0..n)
            .flat_map(|i| [sign * a[0][i], sign * a[1][i], sign * a[2][i]])
            .collect()
    };
    let speed: Vec<f64> = (0..n)
        .map(|i| (p.v[0][i].powi(2) + p.v[1][i].powi(2) + p.v[2][i].powi(2)).sqrt() / v_t)
        .collect();
    let point = vec![
        Attribute::DataArray(DataArray::vectors("velocity").with_data(triple(&p.v, 1.0))),
        Attribute::DataArray(DataArray::scalars("speed_over_vt", 1).with_data(speed)),
        // the particle received the opposite of what it gave the fluid
        Attribute::DataArray(DataArray::vectors("force").with_data(triple(&p.fluid_force, -1.0))),
        Attribute::DataArray(DataArray::scalars("id", 1).with_data(p.id.clone())),
    ];
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: format!("sedlbm particles, step {}", system.fluid.time()),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(PolyDataPiece {
            points: triple(&p.x, 1.0).into(),
            verts: Some(VertexNumbers::XML {
                connectivity: (0..n as u64).collect(),
                offsets: (1..=n as u64).collect(),
            }),
            lines: None,
            polys: None,
            strips: None,
            data: Attributes {
                point,
                cell: vec![],
            },
        }),
    };
    export(vtk, path)
}

/// Writes a `.pvd` collection of `(time, file name)` entries.
pub fn write_collection(entries: &[(f64, String)], path: &Path) -> std::io::Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, file) in entries {
        s.push_str(&format!(
            "    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{file}\"/>\n"
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    atomic::write(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::setup::{build_system, initial_positions};
    use crate::cases::{derive, CaseInputs};
    use crate::fluid::FastKernel;

    fn point_array(data: &Attributes, name: &str) -> Vec<f64> {
        data.point
            .iter()
            .find_map(|a| match a {
                Attribute::DataArray(d) if d.name == name => d.data.clone().into_vec::<f64>(),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no array {name}"))
    }

    /// A paper-like system of box `l_over_dp` (φ_p = 0.02, 20 steps per τ_s) before its first
    /// step, and its case.
    fn small_system(l_over_dp: f64) -> (CoupledSystem, crate::cases::LatticeCase) {
        let inputs = CaseInputs {
            l_over_dp,
            phi: 0.02,
            steps_per_stokes: 20.0,
            ..CaseInputs::paper_base()
        };
        let case = derive(&inputs).unwrap();
        let system = build_system(&inputs, &case, &initial_positions(&inputs, &case));
        (system, case)
    }

    /// The picture is of the current populations: the same whether or not the last steps
    /// stored the collision's node values (the run loop stores them only where read).
    #[test]
    fn a_picture_does_not_depend_on_the_stored_node_values() {
        let (mut stored, mut skipped) = (small_system(16.0).0, small_system(16.0).0);
        skipped.fluid.write_node_values = false;
        for _ in 0..3 {
            stored.step(&FastKernel::default()).unwrap();
            skipped.step(&FastKernel::default()).unwrap();
        }
        assert!(stored.fluid.node_values_are_current());
        assert!(!skipped.fluid.node_values_are_current());
        let picture = FluidPicture::of(&stored);
        assert!(picture.rho.iter().any(|&r| r != 1.0));
        assert_eq!(picture, FluidPicture::of(&skipped));
    }

    /// What is written reads back (vtkio's XML reader) with the values of the system.
    #[test]
    fn written_files_read_back_with_their_values() {
        let (mut system, case) = small_system(24.0);
        for _ in 0..5 {
            system.step(&FastKernel::default()).unwrap();
        }
        let dir = std::env::temp_dir().join(format!("sedlbm-vtk-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (fluid, particles) = (dir.join("f.vti"), dir.join("p.vtp"));
        write_fluid(&FluidPicture::of(&system), &system, &fluid).unwrap();
        write_particles(&system, case.v_t, &particles).unwrap();
        let grid = system.fluid.grid().clone();
        let n = grid.n();
        match Vtk::import(&fluid).unwrap().data {
            DataSet::ImageData { pieces, .. } => {
                let piece = pieces[0].load_piece_data(None).unwrap();
                let rho = point_array(&piece.data, "rho");
                let (rho_now, u_now) = system.node_values_now();
                assert_eq!(rho, interior(&grid, &rho_now.data));
                let u = point_array(&piece.data, "u");
                assert_eq!(u, interleaved(&grid, &u_now));
                assert!(u.iter().any(|&v| v != 0.0));
                let phi = point_array(&piece.data, "phi_p");
                assert_eq!(phi, interior(&grid, &system.volume_fraction().data));
                assert_eq!(point_array(&piece.data, "vorticity").len(), 3 * phi.len());
                // each particle alone in its cell: the cell carries its velocity
                let mapped = point_array(&piece.data, "particle_velocity");
                let p = &system.particles;
                let cell = |k: usize| {
                    let c: [usize; 3] = std::array::from_fn(|a| p.x[a][k] as usize);
                    (c[2] * n[1] + c[1]) * n[0] + c[0]
                };
                let cells: Vec<usize> = (0..p.len()).map(cell).collect();
                let alone = (0..p.len())
                    .find(|&k| cells.iter().filter(|&&c| c == cells[k]).count() == 1)
                    .expect("a particle alone in its cell");
                for a in 0..3 {
                    assert_eq!(mapped[3 * cells[alone] + a], p.v[a][alone]);
                }
                let empty = (0..phi.len()).find(|c| !cells.contains(c)).unwrap();
                assert_eq!(mapped[3 * empty..3 * empty + 3], [0.0; 3]);
            }
            other => panic!("not image data: {other:?}"),
        }
        match Vtk::import(&particles).unwrap().data {
            DataSet::PolyData { pieces, .. } => {
                let piece = pieces[0].load_piece_data(None).unwrap();
                let v = point_array(&piece.data, "velocity");
                assert_eq!(v[3], system.particles.v[0][1]);
                assert_eq!(
                    piece.points.into_vec::<f64>().unwrap()[5],
                    system.particles.x[2][1]
                );
            }
            other => panic!("not poly data: {other:?}"),
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
