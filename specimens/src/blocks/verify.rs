//! The rigid-block rows of `bondlab verify`: the docs/protocols.md §3 cylinder squeeze on both
//! geometries with both models, and the §4 hole, as [`BlockRow`]s.
//!
//! The scenes are the ones in `specimens/scenes/` (`cylinder-tet.toml`,
//! `cylinder-voronoi.toml`, `hole.toml`), built here in code ([`verify_scenes`]) so that
//! verify does not depend on the working directory; a test checks that the files parse to
//! the same scenes. Measures and pass rules: [`super::scene_run`].

use crate::geometry::tetmesh::TetLattice;
use std::path::{Path, PathBuf};

use super::error::BlockResult;
use super::scene::{BlockScene, GeometryKind, ModelSpec, SpecimenSize, SpecimenSpec, TestSpec};
use super::scene_run::{BlockRow, run_block_scene};

const SPRING_NETWORK: ModelSpec = ModelSpec::SpringNetwork {
    emod: 80e9,
    poisson: 0.25,
};
const SOFT_BOND: ModelSpec = ModelSpec::SoftBond {
    emod: 80e9,
    kratio: 2.0,
};

/// The three verify scenes at `size`: cylinder-tet and cylinder-voronoi (group 0 spring
/// network E = 80e9, ν = 0.25; group 1 soft-bond E* = 80e9, κ* = 2; 1600 steps) and hole
/// (spring network E = 80e9, ν = 0.25 / 0).
pub fn verify_scenes(size: SpecimenSize) -> Vec<BlockScene> {
    let squeeze = TestSpec::Squeeze {
        steps: 1600,
        platen_velocity: 1e-5,
        tension: false,
        smooth_platens: false,
        platens: crate::blocks::scene::Platens::AtCap,
        history_every: 10,
    };
    let specimen = |geometry| SpecimenSpec {
        geometry,
        size,
        // The protocol tet edge is written out in the scene file.
        edge: (geometry == GeometryKind::CylinderTet && size == SpecimenSize::Protocol)
            .then_some(3.0),
        // cylinder-tet: the unstructured Delaunay mesh (specimens/scenes/cylinder-tet.toml;
        // the jitter, the default 0.2, does not apply); the hole plate keeps the Kuhn lattice
        // of hole.toml.
        jitter: 0.2,
        lattice: if geometry == GeometryKind::CylinderTet {
            TetLattice::Delaunay
        } else {
            TetLattice::Kuhn
        },
        seed: 1,
    };
    let scene = |name: &str, geometry, models, test| BlockScene {
        name: name.to_string(),
        path: PathBuf::from(format!("specimens/scenes/{name}.toml")),
        specimen: specimen(geometry),
        models,
        test,
        energies: false,
    };
    vec![
        scene(
            "cylinder-tet",
            GeometryKind::CylinderTet,
            vec![(0, SPRING_NETWORK), (1, SOFT_BOND)],
            squeeze,
        ),
        scene(
            "cylinder-voronoi",
            GeometryKind::CylinderVoronoi,
            vec![(0, SPRING_NETWORK), (1, SOFT_BOND)],
            squeeze,
        ),
        scene(
            "hole",
            GeometryKind::PlateHole,
            vec![
                (0, SPRING_NETWORK),
                (
                    1,
                    ModelSpec::SpringNetwork {
                        emod: 80e9,
                        poisson: 0.0,
                    },
                ),
            ],
            TestSpec::Hole {
                stress: [-10e6, -10e6, 10e6],
                ratio_limit: 1e-6,
                settle_tol: if size == SpecimenSize::Quick {
                    1e-3
                } else {
                    1e-4
                },
                max_steps: 40_000,
                check_every: 200,
            },
        ),
    ]
}

/// Runs the verify scenes (`quick`: the small specimens) with their files under
/// `out/blocks/<scene>/`; returns every row, in scene order.
pub fn run(quick: bool, out: &Path) -> BlockResult<Vec<BlockRow>> {
    let size = if quick {
        SpecimenSize::Quick
    } else {
        SpecimenSize::Protocol
    };
    let mut rows = Vec::new();
    for scene in verify_scenes(size) {
        rows.extend(run_block_scene(
            &scene,
            &out.join("blocks").join(&scene.name),
        )?);
    }
    Ok(rows)
}
