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
