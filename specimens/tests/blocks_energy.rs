//! The block engine's energy balance and divergence guard (crate::blocks::energy) on a small
//! Laguerre spring-network cylinder squeeze: `W = ΔU + ΔK + D` within the tolerance of
//! docs/stability.md §4.2, the same results with and without bookkeeping, and a timestep far
//! past the stable one stopped by the guard, naming the cycle and a block.

use contact_api::Method;
use nalgebra::Point3;
use specimens::blocks::lab::{SqueezeOptions, cylinder_squeeze, cylinder_squeeze_with};
use specimens::blocks::{BlockError, BlockTimestep};
use specimens::geometry::packing::PackingOptions;
use specimens::geometry::specimen::{CylinderSpecimenOptions, Specimen, cylinder_laguerre};

fn small_laguerre() -> (Specimen, CylinderSpecimenOptions) {
    let opts = CylinderSpecimenOptions {
        min: Point3::new(-3.6, -3.6, -4.6),
        max: Point3::new(3.6, 3.6, 4.6),
        cylinder: specimens::geometry::trim::Cylinder {
            facets: 32,
            ..specimens::geometry::trim::Cylinder::along_z(Point3::origin(), 3.2, 8.0)
        },
        replica: None,
        ..CylinderSpecimenOptions::protocol()
    };
    let spec = cylinder_laguerre(&opts, &PackingOptions::protocol(opts.min, opts.max, 3)).unwrap();
    (spec, opts)
}

const METHOD: Method = Method::ComputeStiffness {
    emod: 80e9,
    poisson: 0.25,
};

/// The network without its Poisson forces: every contact force then derives from a spring
/// energy, which the balance needs (the Poisson force follows the blocks' stresses and has no
/// potential: docs/stability.md §4.3).
const SPRINGS: Method = Method::ComputeStiffness {
    emod: 80e9,
    poisson: 0.0,
};

#[test]
fn the_cylinder_squeeze_balances_elastic_and_breaking() {
    let (spec, opts) = small_laguerre();
    let so = SqueezeOptions {
        cylinder: opts.cylinder,
        group: None,
        ..SqueezeOptions::protocol()
    };
    let elastic = models::SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let weak = models::SpringNetwork {
        ten: 5e6,
        coh: 20e6,
        ..Default::default()
    };
    let nu = cylinder_squeeze_with(&spec, &elastic, &METHOD, &so, true).unwrap();
    println!("elastic, nu = 0.25: {:?}", nu.energy.unwrap());
    for (name, m, breaks) in [("elastic", elastic, false), ("breaking", weak, true)] {
        let r = cylinder_squeeze_with(&spec, &m, &SPRINGS, &so, true).unwrap();
        let plain = cylinder_squeeze(&spec, &m, &SPRINGS, &so).unwrap();
        assert_eq!(
            r.history, plain.history,
            "{name}: bookkeeping changed the motion"
        );
        assert!(plain.energy.is_none());
        let e = r.energy.unwrap();
        println!("{name}: {e:?}, {} steps", so.steps);
        assert!(e.boundary_work > 0.0 && e.strain_change > 0.0 && e.damping > 0.0);
        // The telescoping end terms (2·|W|/N) and, where contacts change branch, what they
        // booked (docs/stability.md §4.2).
        let allowed = 2.0 * e.boundary_work / so.steps as f64 + e.contacts;
        assert!(
            e.residual.abs() <= allowed,
            "{name}: {e:?}, allowed {allowed:e}"
        );
        assert_eq!(e.contacts > 0.0, breaks, "{name}: {e:?}");
    }
}

#[test]
fn a_timestep_past_the_stable_one_is_stopped_by_the_guard() {
    let (spec, opts) = small_laguerre();
    let m = models::SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    // The automatic step at safety 1 is a conservative stable estimate; 30 times it
    // diverges.
    let mut so = SqueezeOptions {
        cylinder: opts.cylinder,
        group: None,
        steps: 2000,
        ..SqueezeOptions::protocol()
    };
    let (set, list) = specimens::blocks::lab::select_group(&spec, None);
    let params = specimens::blocks::BlockParams {
        timestep: BlockTimestep::Auto(1.0),
        ..so.params
    };
    let stable =
        specimens::blocks::BlockAssembly::new(&set, &list, &m, Some(&METHOD), true, params)
            .unwrap()
            .dt;
    so.params.timestep = BlockTimestep::Fixed(30.0 * stable);
    so.platen_velocity = 1e-9;
    let e = cylinder_squeeze(&spec, &m, &METHOD, &so).unwrap_err();
    let text = e.to_string();
    println!("{text}");
    match e {
        BlockError::Diverged { cycle, .. } | BlockError::NonFinite { cycle, .. } => {
            assert!(cycle <= 200, "{text}")
        }
        other => panic!("not the guard: {other}"),
    }
    assert!(text.contains("cycle") && text.contains("block"), "{text}");
    // At the stable step the same run is not stopped.
    so.params.timestep = BlockTimestep::Fixed(0.5 * stable);
    so.steps = 400;
    cylinder_squeeze(&spec, &m, &METHOD, &so).expect("stable run");
}
