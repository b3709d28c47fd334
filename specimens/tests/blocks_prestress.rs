//! Initial stress and stress boundary conditions on block specimens: a specimen preloaded with a
//! uniform σ (contact forces + facet tractions) is at rest; the spring part excludes the Poisson
//! part; rollers, block removal, errors.

use contact_api::{ContactEnds, Method};
use nalgebra::{Matrix3, Point3, Vector3};
use specimens::blocks::boundary::{apply_facet_traction, fix_rollers};
use specimens::blocks::{BlockAssembly, BlockParams};
use specimens::geometry::tetmesh::{TetMesh, TetMeshOptions};
use specimens::geometry::{BlockContact, BlockSet, ContactOptions, FaceTag, face_contacts};

const E: f64 = 80e9;

fn box_blocks() -> (BlockSet, Vec<BlockContact>) {
    let mesh = TetMesh::generate(&TetMeshOptions::new(
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(4.0, 3.0, 5.0),
        1.0,
        7,
    ))
    .unwrap();
    let set = mesh.blocks().unwrap();
    let opts = ContactOptions {
        min_area_fraction: 0.0,
        ..ContactOptions::default()
    };
    let (list, _) = face_contacts(&set, &opts).unwrap();
    (set, list)
}

fn sigma() -> Matrix3<f64> {
    Matrix3::new(
        -10e6, 2e6, -1e6, //
        2e6, -4e6, 3e6, //
        -1e6, 3e6, 10e6,
    )
}

fn sn() -> models::SpringNetwork {
    models::SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    }
}

fn preloaded(nu: f64) -> (BlockSet, BlockAssembly<models::SpringNetwork>) {
    let (set, list) = box_blocks();
    let m = Method::ComputeStiffness {
        emod: E,
        poisson: nu,
    };
    let mut a =
        BlockAssembly::new(&set, &list, &sn(), Some(&m), true, BlockParams::default()).unwrap();
    let rep = apply_facet_traction(&set, &mut a.blocks, &sigma(), |t| {
        matches!(t, FaceTag::Boundary(_))
    })
    .unwrap();
    // The box surface: 2·(4·3 + 4·5 + 3·5) = 94, closed, so the tractions sum to zero.
    assert!((rep.area - 94.0).abs() < 1e-9, "area {}", rep.area);
    assert!(rep.total_force.norm() < 1e-6 * 10e6 * 94.0);
    a.install_stress(&sigma()).unwrap();
    (set, a)
}

fn area(a: &BlockAssembly<models::SpringNetwork>, k: usize) -> f64 {
    match a.contacts.geometry[k].ends {
        ContactEnds::Faces { area, .. } => area,
        _ => unreachable!(),
    }
}

/// Largest displacement (m) relative to the strain scale `|σ|/E · L`.
fn max_rel_displacement(a: &BlockAssembly<models::SpringNetwork>) -> f64 {
    let scale = sigma().amax() / E * 5.0;
    (0..a.blocks.len())
        .map(|k| a.blocks.displacement(k).norm() / scale)
        .fold(0.0, f64::max)
}

#[test]
fn a_preloaded_specimen_under_uniform_stress_is_at_rest_with_block_stress_sigma() {
    for nu in [0.0, 0.25] {
        let (_, mut a) = preloaded(nu);
        let s = sigma();
        // Block stress is σ and every block is balanced right after installation (Gauss).
        for k in 0..a.blocks.len() {
            assert!(
                (a.blocks.stress[k] - s).amax() < 1e-9 * s.amax(),
                "ν {nu}: block {k} stress {:?}",
                a.blocks.stress[k]
            );
            assert!(a.blocks.force[k].norm() < 1e-9 * s.amax());
        }
        a.cycle(300).unwrap();
        let ratio = a.mechanical_ratio();
        assert!(ratio < 1e-12, "ν {nu}: mechanical ratio {ratio}");
        assert!(max_rel_displacement(&a) < 1e-12);
        // Each contact's total traction is σ·n (springs + Poisson).
        let mut pois_max: f64 = 0.0;
        for k in 0..a.contacts.len() {
            let want = s * a.contacts.normal0[k];
            let got = a.contacts.load[k].force / area(&a, k);
            assert!((got - want).norm() < 1e-9 * s.amax(), "contact {k}");
            let fp = a.contacts.state[k].pois_force.norm() / area(&a, k);
            pois_max = pois_max.max(fp);
        }
        if nu > 0.0 {
            // The Poisson part is a real share of the traction, not a vanishing term.
            assert!(pois_max > 0.1 * s.amax(), "Poisson part {pois_max}");
        } else {
            assert_eq!(pois_max, 0.0);
        }
        for k in 0..a.blocks.len() {
            assert!((a.blocks.stress[k] - s).amax() < 1e-9 * s.amax());
        }
    }
}

#[test]
fn installing_sigma_as_spring_force_with_poisson_on_top_is_not_at_rest() {
    // The alternative the prestress docs reject: spring force = σ·n·A, Poisson force added.
    let (_, mut a) = preloaded(0.25);
    for k in 0..a.contacts.len() {
        let st = &mut a.contacts.state[k];
        st.force += st.pois_force;
    }
    a.cycle(300).unwrap();
    assert!(
        max_rel_displacement(&a) > 1e-3,
        "{}",
        max_rel_displacement(&a)
    );
}

#[test]
fn soft_bond_preloads_too_and_linear_is_refused() {
    let (set, list) = box_blocks();
    let sb = models::SoftBond {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let m = Method::Deformability {
        emod: E,
        kratio: 2.0,
    };
    let mut a =
        BlockAssembly::new(&set, &list, &sb, Some(&m), true, BlockParams::default()).unwrap();
    apply_facet_traction(&set, &mut a.blocks, &sigma(), |t| {
        matches!(t, FaceTag::Boundary(_))
    })
    .unwrap();
    a.install_stress(&sigma()).unwrap();
    a.cycle(200).unwrap();
    assert!(a.mechanical_ratio() < 1e-12);

    let lin = models::Linear {
        kn: 1e9,
        ks: 1e9,
        ..Default::default()
    };
    let mut l = BlockAssembly::new(&set, &list, &lin, None, false, BlockParams::default()).unwrap();
    let err = l.install_stress(&sigma()).unwrap_err().to_string();
    assert!(
        err.contains("initial stress at contact") && err.contains("linear"),
        "{err}"
    );
}

#[test]
fn a_non_symmetric_or_non_finite_stress_is_an_error() {
    let (set, mut a) = preloaded(0.25);
    let mut bad = sigma();
    bad[(0, 1)] += 1e6;
    let e = a.install_stress(&bad).unwrap_err().to_string();
    assert!(
        e.contains("initial stress") && e.contains("symmetric"),
        "{e}"
    );
    let e = apply_facet_traction(&set, &mut a.blocks, &(sigma() * f64::NAN), |_| true)
        .unwrap_err()
        .to_string();
    assert!(e.contains("finite"), "{e}");
    let e = fix_rollers(&set, &mut a.blocks, &[6])
        .unwrap_err()
        .to_string();
    assert!(e.contains("roller wall") && e.contains("0..=5"), "{e}");
}

#[test]
fn rollers_fix_the_normal_velocity_and_the_tilting_spins() {
    let (set, mut a) = preloaded(0.0);
    let n = fix_rollers(&set, &mut a.blocks, &[0, 1]).unwrap();
    let on_x = set.ids_where_any_face(|t| matches!(t, FaceTag::Boundary(0 | 1)));
    assert_eq!(n, on_x.len());
    for k in 0..set.len() {
        let f = a.blocks.fixity[k];
        let roller = on_x.contains(&set.blocks[k].id);
        assert_eq!(f.velocity(0), roller);
        assert!(!f.velocity(1) && !f.velocity(2) && !f.spin(0));
        assert_eq!(f.spin(1), roller);
        assert_eq!(f.spin(2), roller);
    }
    // Pulling the x faces (traction removed from the −x face) leaves the x-rollers in place.
    for k in 0..a.blocks.len() {
        a.blocks.applied[k].clear();
    }
    a.refresh_resultants();
    a.cycle(200).unwrap();
    for &id in &on_x {
        let k = set.blocks.iter().position(|b| b.id == id).unwrap();
        assert_eq!(a.blocks.displacement(k).x, 0.0);
    }
}

#[test]
fn removing_blocks_drops_their_contacts_and_frees_the_faces() {
    let (set, mut a) = preloaded(0.25);
    let nc = a.contacts.len();
    // Remove the block nearest to the centre: an interior tetrahedron with 4 contacts.
    let c = Vector3::new(2.0, 1.5, 2.5);
    let k0 = (0..a.blocks.len())
        .min_by(|&p, &q| {
            (a.blocks.pos[p] - c)
                .norm()
                .total_cmp(&(a.blocks.pos[q] - c).norm())
        })
        .unwrap();
    let mut mask = vec![false; a.blocks.len()];
    mask[k0] = true;
    let removed = a.remove_blocks(&mask).unwrap();
    assert_eq!(removed, 4);
    assert_eq!(a.contacts.len(), nc - 4);
    assert_eq!(a.blocks.len(), set.len() - 1);
    assert!(!a.blocks.id.contains(&set.blocks[k0].id));
    // The four neighbours lost a loaded face: each is unbalanced by σ·n·A of that face.
    let unbalanced = (0..a.blocks.len())
        .filter(|&k| a.blocks.force[k].norm() > 1e-6 * sigma().amax())
        .count();
    assert_eq!(unbalanced, 4);
    assert!(a.remove_blocks(&[true]).is_err());
}

#[test]
fn a_restored_block_assembly_continues_bit_identically() {
    let (_, mut a) = preloaded(0.25);
    // Something moving: remove a block so the neighbours relax, then save mid-run.
    let mut mask = vec![false; a.blocks.len()];
    mask[a.blocks.len() / 2] = true;
    a.remove_blocks(&mask).unwrap();
    a.cycle(50).unwrap();
    let dir = std::env::temp_dir().join(format!("bondlab-bck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("a.bck");
    a.save(&path).unwrap();
    let mut b = BlockAssembly::<models::SpringNetwork>::load(&path).unwrap();
    assert_eq!(a, b);
    a.cycle(100).unwrap();
    b.cycle(100).unwrap();
    assert!(a.blocks.displacement(0).norm() > 0.0 || a.blocks.vel.iter().any(|v| v.norm() > 0.0));
    for k in 0..a.blocks.len() {
        for d in 0..3 {
            assert_eq!(a.blocks.pos[k][d].to_bits(), b.blocks.pos[k][d].to_bits());
            assert_eq!(
                a.blocks.stress[k][(d, d)].to_bits(),
                b.blocks.stress[k][(d, d)].to_bits()
            );
        }
    }
    assert_eq!(a, b);
    // Wrong model, corrupt bytes and a wrong magic are clear errors.
    let e = BlockAssembly::<models::SoftBond>::load(&path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("springnetwork") && e.contains("softbond"), "{e}");
    let mut bytes = std::fs::read(&path).unwrap();
    bytes.truncate(bytes.len() / 2);
    let e = BlockAssembly::<models::SpringNetwork>::from_checkpoint_bytes(&bytes, &path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("checkpoint") && e.contains("body"), "{e}");
    bytes[0] = b'X';
    let e = BlockAssembly::<models::SpringNetwork>::from_checkpoint_bytes(&bytes, &path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad magic"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
