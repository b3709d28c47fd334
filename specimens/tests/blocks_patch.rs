//! The lattice patch test (issue 7 item 6) on Laguerre blocks.

use contact_api::Method;
use nalgebra::{Matrix3, Point3};
use specimens::blocks::patch::{PatchOptions, patch_test};
use specimens::geometry::laguerre::{GridPowerCells, laguerre_blocks};
use specimens::geometry::packing::{PackingOptions, random_packing};
use specimens::geometry::{ContactOptions, LengthRule, face_contacts};

#[test]
fn a_zero_poisson_laguerre_lattice_carries_e_eps_n_and_relaxes_to_e() {
    let (min, max) = (Point3::new(0.0, 0.0, 0.0), Point3::new(6.5, 6.5, 6.5));
    let sites = random_packing(&PackingOptions {
        max_attempts: 200_000,
        max_consecutive_failures: 20_000,
        ..PackingOptions::protocol(min, max, 7)
    })
    .unwrap();
    let (set, _) = laguerre_blocks(&sites, min, max, &GridPowerCells).unwrap();
    // No area filter: a dropped face breaks ∮n dA = 0 and with it the exact equilibrium.
    let (list, _) = face_contacts(
        &set,
        &ContactOptions {
            min_area_fraction: 0.0,
            length_rule: LengthRule::Seed,
        },
    )
    .unwrap();
    let e = 80e9;
    // Small, so that the O(ε) change of the lever arms in the block stress stays below the
    // tolerances (the springs are incremental and exact at any size).
    let strain = Matrix3::new(1e-4, 2e-5, 0.0, 2e-5, -3e-5, 1e-5, 0.0, 1e-5, 5e-5) * 1e-3;
    let sn = models::SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let r = patch_test(
        &set,
        &list,
        &sn,
        &Method::ComputeStiffness {
            emod: e,
            poisson: 0.0,
        },
        &PatchOptions {
            e,
            strain,
            relax_steps: 20_000,
            ratio_limit: 1e-10,
        },
    )
    .unwrap();
    eprintln!("{r:?}");
    assert!(r.free_blocks >= 20, "interior blocks: {}", r.free_blocks);
    assert!(
        r.max_traction_error < 1e-9,
        "traction error {}",
        r.max_traction_error
    );
    assert!(
        r.max_displacement_error < 1e-6,
        "displacement error {}",
        r.max_displacement_error
    );
    assert!(
        r.max_stress_error < 1e-5,
        "stress error {}",
        r.max_stress_error
    );
    assert!((r.e_measured / e - 1.0).abs() < 1e-5, "E {}", r.e_measured);
}

/// The same patch test on tetrahedra: exact on the unjittered BCC lattice (every face a mirror
/// plane of its two blocks, so node lines are normal to faces), and far from exact on the Kuhn
/// lattice with the centroid rule of docs/models/springnetwork.md §1 (neighbour centroid lines oblique to faces).
mod tetrahedra {
    use super::*;
    use specimens::geometry::BlockSet;
    use specimens::geometry::tetmesh::{TetLattice, TetMesh, TetMeshOptions};

    fn mesh_blocks(lattice: TetLattice) -> BlockSet {
        let mesh = TetMesh::generate(&TetMeshOptions {
            jitter: 0.0,
            lattice,
            ..TetMeshOptions::new(Point3::origin(), Point3::new(4.0, 4.0, 4.0), 1.0, 3)
        })
        .unwrap();
        let mut set = mesh.blocks().unwrap();
        if lattice == TetLattice::Kuhn {
            // The rule of docs/models/springnetwork.md §1 for seedless blocks is the projected centroid distance:
            // seeds at the centroids make the patch test use exactly that rule.
            for b in &mut set.blocks {
                let c = b
                    .shape
                    .vertices()
                    .iter()
                    .fold(Point3::origin(), |s, v| s + v.coords / 4.0);
                b.seed = Some(c);
            }
        }
        set
    }

    fn run(lattice: TetLattice) -> specimens::blocks::patch::PatchReport {
        let set = mesh_blocks(lattice);
        let (list, stats) = face_contacts(
            &set,
            &ContactOptions {
                min_area_fraction: 0.0,
                length_rule: LengthRule::Seed,
            },
        )
        .unwrap();
        assert_eq!(stats.non_positive_length, 0);
        let e = 80e9;
        let strain = Matrix3::new(1e-4, 2e-5, 0.0, 2e-5, -3e-5, 1e-5, 0.0, 1e-5, 5e-5) * 1e-3;
        let sn = models::SpringNetwork {
            ten: 1e100,
            coh: 1e100,
            ..Default::default()
        };
        patch_test(
            &set,
            &list,
            &sn,
            &Method::ComputeStiffness {
                emod: e,
                poisson: 0.0,
            },
            &PatchOptions {
                e,
                strain,
                relax_steps: 40_000,
                ratio_limit: 1e-10,
            },
        )
        .unwrap()
    }

    #[test]
    fn the_bcc_lattice_passes_the_patch_test_exactly() {
        let r = run(TetLattice::Bcc);
        eprintln!("{r:?}");
        assert!(r.free_blocks >= 200, "interior blocks: {}", r.free_blocks);
        // Round-off only: the node line of every contact is parallel to its normal.
        assert!(
            r.max_traction_error < 1e-9,
            "traction error {}",
            r.max_traction_error
        );
        assert!(
            r.max_stress_error < 1e-5,
            "stress error {}",
            r.max_stress_error
        );
        assert!(
            (r.e_measured / 80e9 - 1.0).abs() < 1e-5,
            "E {}",
            r.e_measured
        );
    }

    #[test]
    fn the_kuhn_lattice_with_centroid_lengths_does_not() {
        let r = run(TetLattice::Kuhn);
        eprintln!("{r:?}");
        // Oblique centroid lines: the imposed strain gives tractions off by tens of percent.
        assert!(
            r.max_traction_error > 0.1,
            "traction error {}",
            r.max_traction_error
        );
        // And the relaxed lattice is much too stiff (measured 1.20 on this 4³ box).
        assert!(r.e_measured / 80e9 > 1.05, "E {}", r.e_measured);
    }
}

/// On the protocol cylinder cut from the unjittered BCC lattice (trimmed blocks, deleted
/// slivers, free surface and all), a uniform uniaxial strain with ν = 0 is an exact
/// equilibrium: the tractions are `E·ε·n` at every contact and every block off the caps has
/// zero unbalanced force and moment. What the squeeze then measures beyond E is the boundary.
#[test]
fn a_uniform_uniaxial_strain_balances_every_block_of_the_bcc_cylinder() {
    use contact_api::ContactEnds;
    use nalgebra::Vector3;
    use specimens::geometry::FaceTag;
    use specimens::geometry::specimen::{CylinderSpecimenOptions, cylinder_tet};
    use specimens::geometry::tetmesh::TetLattice;

    let opts = CylinderSpecimenOptions {
        replica: None,
        ..CylinderSpecimenOptions::protocol()
    };
    let spec = cylinder_tet(&opts, 3.0, 0.0, TetLattice::Bcc, 1).unwrap();
    let e = 80e9;
    let eps_zz = -1e-7;
    let eps = Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, eps_zz));
    let a = impose_once(&spec.blocks, &spec.contacts, |k| {
        eps * spec.blocks.blocks[k].seed.unwrap().coords
    });
    for k in 0..a.contacts.len() {
        let ContactEnds::Faces { area, .. } = a.contacts.geometry[k].ends else {
            panic!("block contacts have faces")
        };
        let err = (a.contacts.load[k].force / area - eps * a.contacts.normal0[k] * e).norm();
        assert!(err < 1e-9 * e * eps_zz.abs(), "contact {k}: {err}");
    }
    let nf = opts.cylinder.facets;
    let mut free = 0;
    for (k, b) in spec.blocks.blocks.iter().enumerate() {
        let on_cap = b
            .shape
            .faces()
            .iter()
            .any(|f| f.tag == FaceTag::Clip(nf) || f.tag == FaceTag::Clip(nf + 1));
        if on_cap {
            continue;
        }
        free += 1;
        let scale = e * eps_zz.abs() * a.blocks.volume[k].powf(2.0 / 3.0);
        assert!(a.blocks.force[k].norm() < 1e-9 * scale, "block {k} force");
        assert!(
            a.blocks.moment[k].norm() < 1e-9 * scale * a.blocks.volume[k].cbrt(),
            "block {k} moment"
        );
    }
    assert!(free > 3000, "{free} free blocks");
}

/// The unstructured Delaunay cylinder with circumcentre seeds: every node line is normal to
/// its face, so a uniform uniaxial strain with ν = 0 gives the traction `E·ε·n` at every
/// contact and balances every uncut block exactly, whatever the tetrahedra's shapes. The
/// spring law is exact on this mesh; what the squeeze measures beyond E is the boundary and
/// the settling (docs/fidelity.md §2). Only blocks cut by the trim (and their neighbours of
/// deleted slivers) are out of balance.
#[test]
fn a_uniform_uniaxial_strain_balances_every_uncut_block_of_the_delaunay_cylinder() {
    use contact_api::ContactEnds;
    use nalgebra::Vector3;
    use specimens::geometry::FaceTag;
    use specimens::geometry::specimen::{CylinderSpecimenOptions, cylinder_tet};
    use specimens::geometry::tetmesh::TetLattice;

    let opts = CylinderSpecimenOptions {
        replica: None,
        ..CylinderSpecimenOptions::protocol()
    };
    let spec = cylinder_tet(&opts, 3.0, 0.0, TetLattice::Delaunay, 1).unwrap();
    let (e, eps_zz) = (80e9, -1e-7);
    let eps = Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, eps_zz));
    let a = impose_once(&spec.blocks, &spec.contacts, |k| {
        eps * spec.blocks.blocks[k].seed.unwrap().coords
    });
    let mut h_min = f64::INFINITY;
    for k in 0..a.contacts.len() {
        let ContactEnds::Faces { area, length } = a.contacts.geometry[k].ends else {
            panic!("block contacts have faces")
        };
        h_min = h_min.min(length);
        let err = (a.contacts.load[k].force / area - eps * a.contacts.normal0[k] * e).norm();
        assert!(err < 1e-9 * e * eps_zz.abs(), "contact {k}: {err}");
    }
    // Exact even across the shortest dual edges (h of a few thousandths of the edge).
    assert!(h_min < 0.05, "shortest h {h_min}");
    let (mut uncut, mut cut_unbalanced) = (0, 0);
    for (k, b) in spec.blocks.blocks.iter().enumerate() {
        let scale = e * eps_zz.abs() * a.blocks.volume[k].powf(2.0 / 3.0);
        let balanced = a.blocks.force[k].norm() < 1e-9 * scale
            && a.blocks.moment[k].norm() < 1e-9 * scale * a.blocks.volume[k].cbrt();
        if b.shape
            .faces()
            .iter()
            .any(|f| matches!(f.tag, FaceTag::Clip(_)))
        {
            cut_unbalanced += usize::from(!balanced);
            continue;
        }
        uncut += 1;
        assert!(balanced, "uncut block {k} out of balance");
    }
    assert!(uncut > 1500, "{uncut} uncut blocks");
    // The cut ones are not all balanced: a face of a deleted sliver carries no traction.
    assert!(cut_unbalanced > 0);
}

/// One cycle of the spring network (ν = 0, E = 80e9) on `set` with `contacts`, every block held
/// at the velocity `velocity(k)` (a displacement per unit step): the contact forces of that
/// imposed field.
fn impose_once(
    set: &specimens::geometry::BlockSet,
    contacts: &[specimens::geometry::BlockContact],
    velocity: impl Fn(usize) -> nalgebra::Vector3<f64>,
) -> specimens::blocks::assembly::BlockAssembly<models::SpringNetwork> {
    use nalgebra::Vector3;
    use specimens::blocks::assembly::{BlockAssembly, BlockParams};
    use specimens::blocks::scaling::BlockTimestep;
    use specimens::body::Fixity;
    let sn = models::SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let method = Method::ComputeStiffness {
        emod: 80e9,
        poisson: 0.0,
    };
    let params = BlockParams {
        timestep: BlockTimestep::Fixed(1.0),
        damping: 0.0,
        ..BlockParams::default()
    };
    let mut a = BlockAssembly::new(set, contacts, &sn, Some(&method), true, params).unwrap();
    for k in 0..set.len() {
        a.blocks.set_velocity(k, velocity(k), Vector3::zeros());
        a.blocks.fix(k, Fixity::ALL);
    }
    a.cycle(1).unwrap();
    a
}

/// `PlatenSprings::FromCap` (docs/fidelity.md §2.2): the springs from the platen pieces to the
/// free blocks span from the cap plane. Under a uniform uniaxial strain (ν = 0) with each
/// platen moving as its cap plane, every such spring whose normal line reaches the cap carries
/// the exact traction `E·ε·n`, on the unstructured cylinder; the built springs (from the cut
/// pieces' own seeds) miss it by order one, which is why the deck's platen strain reads the
/// specimen about one length unit short at each end.
#[test]
fn from_cap_platen_springs_carry_the_exact_traction_of_a_uniform_strain() {
    use contact_api::ContactEnds;
    use nalgebra::Vector3;
    use specimens::blocks::lab::{platen_blocks, springs_from_cap};
    use specimens::geometry::specimen::{CylinderSpecimenOptions, cylinder_tet};
    use specimens::geometry::tetmesh::TetLattice;

    let opts = CylinderSpecimenOptions {
        replica: None,
        ..CylinderSpecimenOptions::protocol()
    };
    let spec = cylinder_tet(&opts, 3.0, 0.0, TetLattice::Delaunay, 1).unwrap();
    let (bottom, top) = platen_blocks(&spec.blocks, &opts.cylinder);
    let mut side = vec![0.0; spec.blocks.len()];
    let half = 0.5 * opts.cylinder.height;
    for &k in &bottom {
        side[k] = opts.cylinder.centre.z - half;
    }
    for &k in &top {
        side[k] = opts.cylinder.centre.z + half;
    }
    let mut from_cap = spec.contacts.clone();
    let fallbacks = springs_from_cap(&spec.blocks, &mut from_cap, &bottom, &top, &opts.cylinder);
    let (e, eps_zz) = (80e9, -1e-7);
    let eps = Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, eps_zz));
    // Free blocks at the field at their seeds, platens at the field at their cap plane.
    let field = |k: usize| {
        if side[k] != 0.0 {
            Vector3::new(0.0, 0.0, eps_zz * side[k])
        } else {
            eps * spec.blocks.blocks[k].seed.unwrap().coords
        }
    };
    let rel_err = |a: &specimens::blocks::assembly::BlockAssembly<models::SpringNetwork>,
                   k: usize| {
        let ContactEnds::Faces { area, .. } = a.contacts.geometry[k].ends else {
            panic!("block contacts have faces")
        };
        (a.contacts.load[k].force / area - eps * a.contacts.normal0[k] * e).norm()
            / (e * eps_zz.abs())
    };
    let cap = impose_once(&spec.blocks, &from_cap, field);
    let built = impose_once(&spec.blocks, &spec.contacts, field);
    let (mut exact, mut built_worst) = (0, 0.0f64);
    assert_eq!(cap.contacts.len(), from_cap.len());
    for (k, (c, c0)) in from_cap.iter().zip(&spec.contacts).enumerate() {
        let (i, j) = (cap.contacts.i[k], cap.contacts.j[k]);
        assert_eq!((i, j), (c.i, c.j), "contacts keep the list order");
        let platen_free = (side[i] != 0.0) != (side[j] != 0.0);
        if !platen_free {
            continue;
        }
        built_worst = built_worst.max(rel_err(&built, k));
        let changed = c.h != c0.h;
        if changed {
            let err = rel_err(&cap, k);
            assert!(
                err < 1e-9,
                "contact {k} ({i}, {j}): relative traction error {err}"
            );
            exact += 1;
        }
    }
    assert!(exact > 150, "{exact} platen–free contacts from the cap");
    // A handful of free seeds lie beyond the cap: they keep the built h.
    assert!(fallbacks * 10 < exact, "{fallbacks} fallbacks");
    assert!(
        built_worst > 0.1,
        "built springs: worst error {built_worst}"
    );
}
