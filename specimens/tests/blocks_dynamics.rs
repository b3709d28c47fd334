//! Rigid-block dynamics: free rotation, bonded pairs, a compressed column.

use contact_api::{ContactModel, Method};
use nalgebra::{Point3, Vector3};
use specimens::Fixity;
use specimens::blocks::{BlockAssembly, BlockParams, BlockTimestep};
use specimens::geometry::{Block, BlockContact, BlockSet, ConvexPolyhedron, FaceTag};

fn set_of(shapes: Vec<ConvexPolyhedron>) -> BlockSet {
    BlockSet {
        blocks: shapes
            .into_iter()
            .enumerate()
            .map(|(id, shape)| Block {
                id,
                group: 0,
                shape,
                seed: None,
                seed_radius: None,
            })
            .collect(),
    }
}

fn cuboid(min: [f64; 3], max: [f64; 3]) -> ConvexPolyhedron {
    ConvexPolyhedron::cuboid(Point3::from(min), Point3::from(max)).unwrap()
}

fn free_params(dt: f64) -> BlockParams {
    BlockParams {
        density: 1000.0,
        damping: 0.0,
        timestep: BlockTimestep::Fixed(dt),
        elastic_only: false,
    }
}

fn lone(shape: ConvexPolyhedron, omega: Vector3<f64>) -> BlockAssembly<models::SpringNetwork> {
    let set = set_of(vec![shape]);
    let mut a = BlockAssembly::new(
        &set,
        &[],
        &models::SpringNetwork::default(),
        None,
        false,
        free_params(1e-3),
    )
    .unwrap();
    a.blocks
        .set_velocity(0, Vector3::new(0.1, -0.2, 0.3), omega);
    a
}

#[test]
fn torque_free_symmetric_top_conserves_angular_momentum_and_its_body_spin() {
    // 1 × 1 × 3 box: I1 = I2 ≠ I3; spin off the symmetry axis, so it precesses.
    let mut a = lone(
        cuboid([0.0; 3], [1.0, 1.0, 3.0]),
        Vector3::new(2.0, 0.5, 7.0),
    );
    let l0 = a.blocks.total_angular_momentum();
    let e0 = a.blocks.kinetic_energy();
    let axis = |a: &BlockAssembly<models::SpringNetwork>| a.blocks.orient[0] * Vector3::z();
    let w3_0 = a.blocks.omega[0].dot(&axis(&a));
    let mut turned = 0.0f64;
    for _ in 0..20 {
        a.cycle(500).unwrap();
        let l = a.blocks.total_angular_momentum();
        assert!(
            (l - l0).norm() <= 1e-12 * l0.norm(),
            "L drifted: {l} vs {l0}"
        );
        let e = a.blocks.kinetic_energy();
        assert!((e - e0).abs() <= 1e-5 * e0, "energy {e} vs {e0}");
        // Euler: the spin about the symmetry axis is constant for a symmetric top.
        let w3 = a.blocks.omega[0].dot(&axis(&a));
        assert!((w3 - w3_0).abs() <= 1e-4 * w3_0.abs(), "ω3 {w3} vs {w3_0}");
        turned = turned.max((axis(&a) - Vector3::z()).norm());
    }
    assert!(turned > 0.1, "the symmetry axis precesses (moved {turned})");
}

#[test]
fn an_asymmetric_tetrahedron_tumbles_with_constant_angular_momentum() {
    let tags = [FaceTag::Boundary(0); 4];
    let tet = ConvexPolyhedron::tetrahedron(
        [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(2.0, 0.1, 0.0),
            Point3::new(0.3, 1.0, 0.2),
            Point3::new(0.1, 0.4, 0.7),
        ],
        tags,
    )
    .unwrap();
    let mut a = lone(tet, Vector3::new(3.0, -1.0, 2.0));
    let l0 = a.blocks.total_angular_momentum();
    let e0 = a.blocks.kinetic_energy();
    a.cycle(10_000).unwrap();
    let l = a.blocks.total_angular_momentum();
    assert!((l - l0).norm() <= 1e-12 * l0.norm());
    let e = a.blocks.kinetic_energy();
    assert!((e - e0).abs() <= 1e-4 * e0, "energy {e} vs {e0}");
}

#[test]
fn a_spun_cube_keeps_its_kinetic_energy_without_damping() {
    let mut a = lone(cuboid([0.0; 3], [1.0; 3]), Vector3::new(4.0, -3.0, 1.0));
    let e0 = a.blocks.kinetic_energy();
    let w0 = a.blocks.omega[0];
    a.cycle(10_000).unwrap();
    assert!((a.blocks.kinetic_energy() - e0).abs() <= 1e-12 * e0);
    assert!((a.blocks.omega[0] - w0).norm() <= 1e-12 * w0.norm());
    let q = a.blocks.orient[0];
    assert!((q.into_inner().norm() - 1.0).abs() < 1e-14);
}

fn strong_sn() -> models::SpringNetwork {
    models::SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    }
}

fn pair_contact() -> BlockContact {
    BlockContact {
        i: 0,
        j: 1,
        area: 1.0,
        centroid: Point3::new(0.0, 0.5, 0.5),
        normal: Vector3::x(),
        h: 1.0,
        area_mismatch: 0.0,
    }
}

fn pair<M: specimens::blocks::BlockModel>(model: &M, method: &Method) -> BlockAssembly<M> {
    let set = set_of(vec![
        cuboid([-1.0, 0.0, 0.0], [0.0, 1.0, 1.0]),
        cuboid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
    ]);
    let mut a = BlockAssembly::new(
        &set,
        &[pair_contact()],
        model,
        Some(method),
        true,
        free_params(1.0),
    )
    .unwrap();
    a.blocks.fix(0, Fixity::ALL);
    a.blocks.fix(1, Fixity::ALL);
    a
}

#[test]
fn a_bonded_pair_under_imposed_opening_and_shear_gives_the_models_force() {
    let e = 1e9;
    let d = 1e-6;
    let mut a = pair(
        &strong_sn(),
        &Method::ComputeStiffness {
            emod: e,
            poisson: 0.0,
        },
    );
    // Opening: kn = E/h = E, F = kn·A·δ on block 0 along +n (tension pulls it toward block 1).
    a.blocks
        .set_velocity(1, Vector3::new(d, 0.0, 0.0), Vector3::zeros());
    a.cycle(1).unwrap();
    let f = e * d;
    assert!((a.blocks.force[0] - Vector3::new(f, 0.0, 0.0)).norm() < 1e-9 * f);
    assert!((a.blocks.force[1] + Vector3::new(f, 0.0, 0.0)).norm() < 1e-9 * f);
    // Block stress of block 0: (1/V)·r ⊗ F = (0.5 + δ/2)·F in xx (the contact point sits
    // midway between the two material points), tension positive.
    let r = a.contacts.load[0].point.x - a.blocks.pos[0].x;
    assert!((r - 0.5 - 0.5 * d).abs() < 1e-15);
    assert!((a.blocks.stress[0][(0, 0)] - r * f).abs() < 1e-9 * f);
    // Then a shear slide along y: ks = E/h, moments from the lever arm (±0.5 along x).
    a.blocks
        .set_velocity(1, Vector3::new(0.0, d, 0.0), Vector3::zeros());
    a.cycle(1).unwrap();
    let f0 = a.blocks.force[0];
    assert!((f0 - Vector3::new(f, f, 0.0)).norm() < 1e-9 * f, "{f0}");
    // r × F about each centroid: (±0.5, 0, 0) × ±(f, f, 0) = (0, 0, f/2) for both.
    let m0 = a.blocks.moment[0];
    assert!(
        (m0 - Vector3::new(0.0, 0.0, 0.5 * f)).norm() < 1e-5 * f,
        "{m0}"
    );
    let m1 = a.blocks.moment[1];
    assert!(
        (m1 - Vector3::new(0.0, 0.0, 0.5 * f)).norm() < 1e-5 * f,
        "{m1}"
    );
}

#[test]
fn a_soft_bonded_pair_gives_deformability_stiffness_and_a_twist_moment() {
    let (e, kratio, d) = (2e9, 2.0, 1e-6);
    let mut a = pair(
        &models::SoftBond {
            ten: 1e100,
            coh: 1e100,
            ..Default::default()
        },
        &Method::Deformability { emod: e, kratio },
    );
    a.blocks
        .set_velocity(1, Vector3::new(-d, 0.0, d), Vector3::zeros());
    a.cycle(1).unwrap();
    let kn = e / 1.0; // E*/L with L = h = 1, per unit area, A = 1
    let want = Vector3::new(-kn * d, 0.0, kn / kratio * d);
    assert!(
        (a.blocks.force[0] - want).norm() < 1e-9 * kn * d,
        "{}",
        a.blocks.force[0]
    );
    // A twist about the normal: M = ks·J·Δθ on block 1 opposite to the imposed spin.
    a.blocks
        .set_velocity(1, Vector3::zeros(), Vector3::new(1e-6, 0.0, 0.0));
    a.cycle(1).unwrap();
    let r = (1.0 / std::f64::consts::PI).sqrt();
    let j = std::f64::consts::PI * r.powi(4) / 2.0;
    let mt = kn / kratio * j * 1e-6;
    // The twist moment is about x; lever-arm moments of the stored force are about y/z.
    assert!(
        (a.blocks.moment[1].x + mt).abs() < 1e-4 * mt,
        "{}",
        a.blocks.moment[1]
    );
}

#[test]
fn a_compressed_column_relaxes_to_uniform_contact_forces() {
    let n = 6;
    let shapes = (0..n)
        .map(|k| cuboid([0.0, 0.0, k as f64], [1.0, 1.0, k as f64 + 1.0]))
        .collect();
    let set = set_of(shapes);
    let list: Vec<BlockContact> = (0..n - 1)
        .map(|k| BlockContact {
            i: k,
            j: k + 1,
            area: 1.0,
            centroid: Point3::new(0.5, 0.5, k as f64 + 1.0),
            normal: Vector3::z(),
            h: 1.0,
            area_mismatch: 0.0,
        })
        .collect();
    let e = 1e9;
    let mut a = BlockAssembly::new(
        &set,
        &list,
        &strong_sn(),
        Some(&Method::ComputeStiffness {
            emod: e,
            poisson: 0.25,
        }),
        true,
        BlockParams::default(),
    )
    .unwrap();
    assert_eq!(a.dt, 1.0);
    let top = n - 1;
    a.blocks.fix(0, Fixity::ALL);
    a.blocks.fix(top, Fixity::ALL);
    let (steps, v) = (100u64, 1e-6);
    a.blocks
        .set_velocity(top, Vector3::new(0.0, 0.0, -v), Vector3::zeros());
    a.cycle(steps).unwrap();
    a.blocks
        .set_velocity(top, Vector3::zeros(), Vector3::zeros());
    a.cycle(3000).unwrap();
    let shortening = v * steps as f64;
    let f = e * shortening / (n - 1) as f64;
    for k in 0..a.contacts.len() {
        let fz = a.contacts.load[k].force.z;
        assert!((fz + f).abs() < 1e-6 * f, "contact {k}: {fz} vs {}", -f);
    }
    for b in 1..top {
        assert!(a.blocks.force[b].norm() < 1e-6 * f);
        // σ_zz = −F·(z_top − z_bottom)/V from the block's two contact points.
        let arm = a.contacts.load[b].point.z - a.contacts.load[b - 1].point.z;
        let want = -f * arm;
        assert!((a.blocks.stress[b][(2, 2)] - want).abs() < 1e-6 * f);
        assert!((arm - 1.0).abs() < 1e-4);
        assert!(a.blocks.omega[b].norm() < 1e-12);
    }
    assert!(a.mechanical_ratio() < 1e-6);
}

#[test]
fn automatic_timestep_and_density_scaling_follow_the_documented_formulas() {
    let e = 1e9;
    let method = Method::ComputeStiffness {
        emod: e,
        poisson: 0.0,
    };
    let set = set_of(vec![
        cuboid([-1.0, 0.0, 0.0], [0.0, 1.0, 1.0]),
        cuboid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
    ]);
    let params = |timestep| BlockParams {
        timestep,
        ..free_params(1.0)
    };
    let auto = BlockAssembly::new(
        &set,
        &[pair_contact()],
        &strong_sn(),
        Some(&method),
        true,
        params(BlockTimestep::Auto(0.5)),
    )
    .unwrap();
    // kn·A = ks·A = E (A = h = 1): K_t = 2E; lever arm 0.5: K_r = 2E·0.25 + k_twist + k_bend.
    let st = auto.contacts.model[0]
        .effective_stiffness(&auto.contacts.state[0], &auto.contacts.geometry[0]);
    assert!((st.normal - e).abs() < 1e-6 * e && (st.shear - e).abs() < 1e-6 * e);
    let kt = st.normal + st.shear;
    let kr = kt * 0.25 + st.twist + st.bend;
    let m: f64 = 1000.0;
    let i_min = m / 6.0; // unit cube: m·(1 + 1)/12
    let want = 0.5 * (m / kt).sqrt().min((i_min / kr).sqrt());
    assert!(
        (auto.dt - want).abs() < 1e-12 * want,
        "{} vs {want}",
        auto.dt
    );
    let scaled = BlockAssembly::new(
        &set,
        &[pair_contact()],
        &strong_sn(),
        Some(&method),
        true,
        params(BlockTimestep::Scaled(0.5)),
    )
    .unwrap();
    assert_eq!(scaled.dt, 1.0);
    assert!((scaled.blocks.inertial_mass[0] - kt / 0.25).abs() < 1e-9 * kt);
    assert!((scaled.blocks.inertial_inertia[1][(2, 2)] - kr / 0.25).abs() < 1e-9 * kr);
    assert_eq!(scaled.blocks.mass[0], m);
}
