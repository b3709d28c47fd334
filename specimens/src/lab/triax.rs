//! `triax` (docs/protocols.md §1.4): the periodic cell is the loading device. A servo brings it to
//! isotropic confinement p, then keeps σ_xx = σ_yy = p while ε̇_zz = −ε̇; strains are the cell's
//! `(L − L0)/L0` from the start of the axial stage, stresses the cell stress.
//!
//! Confinement tolerances: the gain of docs/protocols.md §1.4, 1e-5, tolerance 1e-5 (relative, every axis)
//! and average ratio 1e-5 are the defaults of [`LabParams`], and they are reachable: from a
//! bonded (stress-free) brick the servo meets them in about 460 cycles at resolution 5, for
//! every p from −10 kPa to −10 MPa (the bonded brick is linear elastic before anything breaks,
//! so the approach does not depend on p). They can be relaxed per run (scene keys
//! `servo_tolerance`, `servo_ratio`); a servo that does not get there within
//! [`LabParams::servo_max_cycles`] ends the run as "did not reach its stop condition".

use super::output::Snapshot;
use super::record::{LabRow, RunFacts};
use super::run::{BreakCount, Live, LiveStage, LiveStatus, PeakWatch, sample_every};
use super::{LabParams, LabSpec, LabTest, StopReason};
use crate::domain::Boundary;
use crate::error::{Result, SpecimenError, invalid};
use crate::measure::Servo;
use crate::solver::{RunOptions, Solver};
use contact_api::ContactModel;
use nalgebra::Vector3;
use std::ops::ControlFlow;
use std::path::Path;

type Staged = (Vec<LabRow>, RunFacts, Vec<Snapshot>);

/// Cycles between progress updates of the confinement stage (it samples nothing else).
const LIVE_EVERY: u64 = 100;

/// Runs both stages on `s` (a periodic bonded state). With `dir`, the confined state is saved
/// as `dir/confined.ckpt` and snapshots are kept.
pub(crate) fn run<M: ContactModel>(
    s: &mut Solver<M>,
    spec: &LabSpec,
    params: &LabParams,
    dir: Option<&Path>,
    live: Option<&Live>,
) -> Result<Staged> {
    if s.domain().condition() != [Boundary::Periodic; 3] {
        return Err(invalid(
            "triax boundary condition",
            format!("{:?}", s.domain().condition()),
            "a periodic state on all three axes",
        ));
    }
    let p = spec
        .confinement
        .expect("validated: triax has a confinement");
    let b0 = s.bond_counts();
    let bonds_total = b0[1] + b0[2];
    let balls = s.balls().len();
    let timestep = s.timestep();
    let timestep_safety = super::record::auto_safety(s);
    let timestep_interval = super::record::auto_interval(s);
    let mut snaps = Vec::new();
    if dir.is_some() {
        snaps.push(Snapshot::of("start", s));
    }
    if params.energies {
        s.set_energies(true);
    }
    // Stage 1: isotropic confinement.
    let iso = Servo::isotropic(
        p,
        params.servo_gain,
        params.servo_tolerance,
        params.servo_ratio,
    )?;
    let mut err: Option<SpecimenError> = None;
    let mut breaks = BreakCount::default();
    let start_iso = s.cycle_count();
    let r = s.run(
        &RunOptions {
            max_cycles: params.servo_max_cycles,
            ..Default::default()
        },
        |s| {
            breaks.add(s);
            if let Some(l) = live
                && s.cycle_count().is_multiple_of(LIVE_EVERY)
            {
                let c = s.cycle_count() - start_iso;
                l.update(|st| {
                    st.stage = LiveStage::Confining;
                    st.cycles = c;
                });
                if l.stop_requested() {
                    err = Some(SpecimenError::Stopped);
                    return ControlFlow::Break(());
                }
            }
            match iso.update(s) {
                Ok(st) if st.reached => ControlFlow::Break(()),
                Ok(_) => ControlFlow::Continue(()),
                Err(e) => {
                    err = Some(e);
                    ControlFlow::Break(())
                }
            }
        },
    )?;
    if let Some(e) = err {
        return Err(e);
    }
    let servo_cycles = r.cycles;
    let facts = |cycles: u64, stop: StopReason| RunFacts {
        bonds_total,
        cycles,
        servo_cycles: Some(servo_cycles),
        wall_seconds: 0.0,
        balls,
        stop,
        modulus_strain: params.modulus_strain,
        broken_zones: None,
        platen_friction: None,
        timestep_s: timestep,
        timestep_safety,
        timestep_interval,
        // Set by `run_test`, which knows the parameters.
        timestep_safety_overridden: false,
        timestep_interval_overridden: false,
        energy: None,
    };
    if r.reason != crate::solver::StopReason::Callback {
        s.domain_mut().set_strain_rate(Vector3::zeros())?;
        if dir.is_some() {
            snaps.push(Snapshot::of("end", s));
        }
        let stop = StopReason::NotReached(format!(
            "the confinement servo did not reach p within {:e} (ratio {:e}) in {servo_cycles} cycles (ratio {:.3e})",
            params.servo_tolerance, params.servo_ratio, r.ratio
        ));
        return Ok((Vec::new(), facts(servo_cycles, stop), snaps));
    }
    s.domain_mut().set_strain_rate(Vector3::zeros())?;
    if let Some(d) = dir {
        s.save(&d.join("confined.ckpt"))?;
    }
    // Stage 2: σ_xx = σ_yy = p by servo, ε̇_zz = −ε̇.
    let lateral = Servo {
        target: Vector3::repeat(p),
        controlled: [true, true, false],
        gain: params.servo_gain,
        tolerance: params.servo_tolerance,
        ratio_limit: params.servo_ratio,
    };
    lateral.validate()?;
    s.domain_mut()
        .set_strain_rate(Vector3::new(0.0, 0.0, -spec.rate))?;
    let l0 = s.domain().lengths();
    let every = sample_every(params.sample_strain, spec.rate, s.timestep());
    let measure = |s: &Solver<M>, cycle: u64, br: &BreakCount| -> LabRow {
        let st = s.cell_stress();
        let e = (s.domain().lengths() - l0).component_div(&l0);
        LabRow {
            cycle,
            strain: [e.x, e.y, e.z],
            stress: [st[(0, 0)], st[(1, 1)], st[(2, 2)]],
            broken_tension: br.tension,
            broken_shear: br.shear,
            broken_ends: 0,
        }
    };
    let mut rows = Vec::with_capacity(4096);
    rows.push(measure(s, 0, &breaks));
    let mut watch = PeakWatch::new(LabTest::Triax);
    // The watch tracks σ_zz, which starts at p: its extreme starts there too.
    watch.extreme = rows[0].stress[2].min(0.0);
    let mut peak: Option<Solver<M>> = None;
    let mut stop: Option<StopReason> = None;
    let start = s.cycle_count();
    let report = s.run(
        &RunOptions {
            max_cycles: params.max_cycles,
            ..Default::default()
        },
        |s| {
            breaks.add(s);
            if let Err(e) = lateral.update(s) {
                err = Some(e);
                return ControlFlow::Break(());
            }
            let c = s.cycle_count() - start;
            if !c.is_multiple_of(every) {
                return ControlFlow::Continue(());
            }
            let row = measure(s, c, &breaks);
            let (v, ez) = (row.stress[2], row.strain[2]);
            rows.push(row);
            if watch.sample(v) && dir.is_some() {
                peak = Some(s.clone());
            }
            if let Some(l) = live {
                l.update(|st| {
                    *st = LiveStatus {
                        stage: LiveStage::Loading,
                        cycles: servo_cycles + c,
                        strain_zz: ez,
                        stress_zz_pa: v,
                        peak_zz_pa: watch.extreme,
                        ..*st
                    }
                });
                if l.stop_requested() {
                    err = Some(SpecimenError::Stopped);
                    return ControlFlow::Break(());
                }
            }
            if ez.abs() >= params.arm_strain && watch.past_peak(v) {
                stop = Some(StopReason::PostPeak);
            } else if ez.abs() >= params.triax_strain {
                stop = Some(StopReason::AxialStrain);
            }
            if stop.is_some() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    )?;
    if let Some(e) = err {
        return Err(e);
    }
    s.domain_mut().set_strain_rate(Vector3::zeros())?;
    let stop = stop.unwrap_or_else(|| {
        StopReason::NotReached(format!(
            "{} cycles (the safety cap) done first",
            report.cycles
        ))
    });
    if dir.is_some() {
        if let Some(p) = &peak {
            snaps.push(Snapshot::of("peak", p));
        }
        snaps.push(Snapshot::of("end", s));
    }
    Ok((rows, facts(servo_cycles + report.cycles, stop), snaps))
}
