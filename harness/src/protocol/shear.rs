//! `shear`: slide one contact under a compressive normal load.
//!
//! * Models with an area: the normal stress `shear_normal_stress` of the model's defaults is
//!   reached by feedback in 500 steps and held by feedback while the contact slides.
//! * Models without area (linear): closed for 500 steps to the overlap `scale`, then held at that
//!   overlap while sliding.
//!
//! Sliding: 3000 steps along `t1` at `scale/1000` per step (shear displacement `3·scale`).
//! Models that bond are bonded at gap 0 first. Plot: shear stress (or force) against shear
//! displacement.

use super::{BOND_AT_CONTACT, Prepared, ProtocolOutput, scalar_property};
use crate::driver::{ContactHistory, ContactSetup, DriverConfig, run as drive};
use crate::error::HarnessError;
use crate::motion::Segment;
use crate::report::plot::PlotSpec;
use crate::verify::Check;
use contact_api::ContactModel;
use nalgebra::Vector3;

/// Runs the protocol on a prepared model.
pub fn run<M: ContactModel>(p: &Prepared<M>) -> Result<ProtocolOutput, HarnessError> {
    let d = &p.defaults;
    let speed = d.displacement_scale / (1000.0 * d.dt);
    let slide = Vector3::new(0.0, speed, 0.0);
    let has_area = p.model.area(&d.geometry).is_some();
    let motion = if has_area {
        vec![
            Segment::normal_stress(500, d.shear_normal_stress),
            Segment::normal_stress(3000, d.shear_normal_stress).with_velocity(slide),
        ]
    } else {
        vec![
            Segment::close(500, 2.0 * speed),
            Segment::slide(3000, speed, [1.0, 0.0]),
        ]
    };
    let mut setup = ContactSetup::new("c1", p.model.clone(), d.geometry).with_motion(motion);
    if p.bondable {
        setup = setup.with_methods([BOND_AT_CONTACT]);
    }
    let config = DriverConfig {
        dt: d.dt,
        inertial_mass: d.inertial_mass,
        record_every: 5,
        ..DriverConfig::default()
    };
    let histories = drive(&config, vec![setup])?.histories();
    let checks = match M::NAME {
        "linear" => linear_checks(p, &histories[0])?,
        _ => Vec::new(),
    };
    let y = if has_area {
        "shear_stress"
    } else {
        "shear_force"
    };
    Ok(ProtocolOutput {
        histories,
        checks,
        plot: PlotSpec::new(
            format!(
                "shear: {} contact, {} vs shear displacement",
                M::NAME,
                y.replace('_', " ")
            ),
            "shear_displacement",
            y,
        ),
        wide: None,
        long_csv: true,
    })
}

/// Closed-form checks of the linear law: `Fn = kn·overlap` while sliding, `|Fs| = ks·us` before
/// slip, `|Fs| = fric·|Fn|` once sliding.
fn linear_checks<M: ContactModel>(
    p: &Prepared<M>,
    h: &ContactHistory,
) -> Result<Vec<Check>, HarnessError> {
    let kn = scalar_property(p, "kn")?;
    let ks = scalar_property(p, "ks")?;
    let fric = scalar_property(p, "fric")?;
    let last = h
        .records
        .last()
        .ok_or_else(|| HarnessError::Empty("shear recorded nothing".into()))?;
    let overlap = -last.gap;
    let fn_abs = kn * overlap;
    let limit = fric * fn_abs;
    let elastic_dev = h
        .records
        .iter()
        .filter(|r| r.shear_displacement_magnitude() > 0.0)
        .filter(|r| ks * r.shear_displacement_magnitude() < 0.99 * limit)
        .map(|r| (r.shear_force_magnitude() - ks * r.shear_displacement_magnitude()).abs())
        .fold(0.0, f64::max);
    Ok(vec![
        Check::relative(
            "normal force while sliding = -kn*overlap (N)",
            -fn_abs,
            last.normal_force,
            1e-9,
        ),
        Check::scaled(
            "max ||Fs| - ks*us| before slip (N, rel. to fric*|Fn|)",
            0.0,
            elastic_dev,
            limit,
            1e-9,
        ),
        Check::relative(
            "sliding shear force = fric*|Fn| (N)",
            fric * last.normal_force.abs(),
            last.shear_force_magnitude(),
            1e-12,
        ),
        Check::relative(
            "energy balance at end: work = strain + dissipated (J)",
            last.energies.strain + last.energies.total_dissipated(),
            last.work,
            1e-9,
        ),
    ])
}
