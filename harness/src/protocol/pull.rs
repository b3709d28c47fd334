//! `pull`: normal loading of one ball–ball contact.
//!
//! * Models that bond: bonded at gap 0, opened at `scale/1000` per step until the bond breaks
//!   (then 100 more steps) or for at most 5000 steps.
//! * Models that cannot bond (linear): closed for 1000 steps to the overlap `scale`, then opened
//!   for 2000 steps through separation to the gap `+scale`: the CSV shows the loading and
//!   unloading line and zero force once open.
//!
//! `scale` is [`super::defaults::ModelDefaults::displacement_scale`]. Plot: normal stress (or
//! force, for models without area) against normal displacement.

use super::{BOND_AT_CONTACT, Prepared, ProtocolOutput, scalar_property};
use crate::driver::{ContactHistory, ContactSetup, DriverConfig, StopRule, run as drive};
use crate::error::HarnessError;
use crate::motion::Segment;
use crate::report::plot::PlotSpec;
use crate::verify::Check;
use contact_api::ContactModel;

/// Runs the protocol on a prepared model.
pub fn run<M: ContactModel>(p: &Prepared<M>) -> Result<ProtocolOutput, HarnessError> {
    let d = &p.defaults;
    let speed = d.displacement_scale / (1000.0 * d.dt);
    let mut setup = ContactSetup::new("c1", p.model.clone(), d.geometry);
    let mut config = DriverConfig {
        dt: d.dt,
        inertial_mass: d.inertial_mass,
        record_every: 5,
        ..DriverConfig::default()
    };
    if p.bondable {
        setup = setup
            .with_methods([BOND_AT_CONTACT])
            .with_motion([Segment::open(5000, speed)]);
        config.stop = StopRule::AfterBondsBroken { extra_steps: 100 };
    } else {
        setup = setup.with_motion([Segment::close(1000, speed), Segment::open(2000, speed)]);
    }
    let histories = drive(&config, vec![setup])?.histories();
    let checks = match M::NAME {
        "linear" => linear_checks(p, &histories[0])?,
        _ => Vec::new(),
    };
    let has_area = histories[0].records[0].area.is_some();
    let y = if has_area {
        "normal_stress"
    } else {
        "normal_force"
    };
    Ok(ProtocolOutput {
        histories,
        checks,
        plot: PlotSpec::new(
            format!(
                "pull: {} contact, {} vs normal displacement",
                M::NAME,
                y.replace('_', " ")
            ),
            "normal_displacement",
            y,
        ),
        wide: None,
        long_csv: true,
    })
}

/// Closed-form checks of the linear law on the close–open history (absolute normal update):
/// `Fn = kn·gap` while overlapping, `Fn = 0` once open, never tension.
fn linear_checks<M: ContactModel>(
    p: &Prepared<M>,
    h: &ContactHistory,
) -> Result<Vec<Check>, HarnessError> {
    let kn = scalar_property(p, "kn")?;
    let recs = &h.records;
    let overlap = -recs.iter().map(|r| r.gap).fold(f64::INFINITY, f64::min);
    let peak = kn * overlap;
    let peak_rec = recs
        .iter()
        .min_by(|a, b| a.gap.total_cmp(&b.gap))
        .ok_or_else(|| HarnessError::Empty("pull recorded nothing".into()))?;
    let last = recs
        .last()
        .ok_or_else(|| HarnessError::Empty("pull recorded nothing".into()))?;
    let measured_peak = h.peaks.compression.map_or(0.0, |e| -e.force);
    let line_dev = recs
        .iter()
        .filter(|r| r.gap < 0.0)
        .map(|r| (r.normal_force - kn * r.gap).abs())
        .fold(0.0, f64::max);
    let open_force = recs
        .iter()
        .filter(|r| r.gap > 0.0)
        .map(|r| r.normal_force.abs())
        .fold(0.0, f64::max);
    let max_tension = recs.iter().map(|r| r.normal_force).fold(0.0, f64::max);
    Ok(vec![
        Check::relative(
            "peak compressive force = kn*overlap (N)",
            peak,
            measured_peak,
            1e-9,
        ),
        Check::scaled(
            "max |Fn - kn*gap| while overlapping (N, rel. to peak)",
            0.0,
            line_dev,
            peak,
            1e-9,
        ),
        Check::scaled(
            "max |Fn| once open (N, rel. to peak)",
            0.0,
            open_force,
            peak,
            1e-12,
        ),
        Check::scaled(
            "max tensile force (N, rel. to peak)",
            0.0,
            max_tension,
            peak,
            1e-12,
        ),
        Check::relative(
            "work to peak overlap = kn*overlap^2/2 (J)",
            0.5 * kn * overlap * overlap,
            peak_rec.work,
            1e-9,
        ),
        Check::relative(
            "strain energy at peak overlap = kn*overlap^2/2 (J)",
            0.5 * kn * overlap * overlap,
            peak_rec.energies.strain,
            1e-9,
        ),
        Check::scaled(
            "energy balance at end: work = strain + dissipated (J, rel. to peak work)",
            last.energies.strain + last.energies.total_dissipated(),
            last.work,
            0.5 * kn * overlap * overlap,
            1e-9,
        ),
    ])
}
