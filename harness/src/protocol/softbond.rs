//! Soft-bond protocols: `pull` (the three variants of the brick deck), `pull-unload`,
//! `shear-bond`, `bend`, `twist`, with closed-form checks.
//!
//! The protocols are generic (any model with the same property names and an area runs them),
//! but the checks are written for `softbond` (docs/models/softbond.md) and are empty for other models.
//! Default contact: two balls of radius 1.25e-3 m, deformability E* = 50e9 Pa, κ* = 2.5
//! (kn = 2e13 Pa/m), σc = 20e6 Pa, c = 100e6 Pa, fric 0.5, bonded at gap 0.
//!
//! ## Step sizes and exactness
//! Every protocol moves in steps of 1/1000 (pull) or 1/5000 (shear, bend, twist) of the elastic
//! displacement at failure, chosen so that the tensile peak falls exactly on a step end. Values
//! read on a straight segment of the response (peak force and opening, stresses along the
//! softening envelope, slopes, friction plateaus, energy balance) are then exact to round-off
//! and checked at 1e-9. Quantities decided at a step end (the step at which a bond breaks, the
//! last stress before a shear or bending failure, energies that end at the breakage step) can
//! only be exact to one step; their tolerance is that step (stated in the check name as
//! "step-limited").

use super::{BOND_AT_CONTACT, Prepared, ProtocolOutput, scalar_property};
use crate::driver::{ContactHistory, ContactSetup, DriverConfig, StopRule, run as drive};
use crate::error::HarnessError;
use crate::motion::Segment;
use crate::record::Record;
use crate::report::plot::PlotSpec;
use crate::verify::Check;
use contact_api::{BondStatus, ContactModel, PropertyValue};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// The soft-bond parameters the checks need (SI units).
#[derive(Debug, Clone, Copy)]
struct Sb {
    kn: f64,
    ks: f64,
    area: f64,
    radius: f64,
    ten: f64,
    coh: f64,
    tan_fa: f64,
    fric: f64,
    soft: f64,
    cut: f64,
    bmul: f64,
    tmul: f64,
}

impl Sb {
    fn of<M: ContactModel>(p: &Prepared<M>, m: &M) -> Result<Self, HarnessError> {
        let q = Prepared {
            model: m.clone(),
            ..p.clone()
        };
        let g = |n: &str| scalar_property(&q, n);
        Ok(Sb {
            kn: g("kn")?,
            ks: g("ks")?,
            area: g("sb_area")?,
            radius: g("sb_radius")?,
            ten: g("sb_ten")?,
            coh: g("sb_coh")?,
            tan_fa: g("sb_fa")?.to_radians().tan(),
            fric: g("fric")?,
            soft: g("sb_soft")?,
            cut: g("sb_cut")?,
            bmul: g("sb_bmul")?,
            tmul: g("sb_tmul")?,
        })
    }
    fn inertia(&self) -> f64 {
        PI * self.radius.powi(4) / 4.0
    }
    fn polar(&self) -> f64 {
        PI * self.radius.powi(4) / 2.0
    }
    /// Opening at the tensile peak `σc/kn` (m).
    fn u_peak(&self) -> f64 {
        self.ten / self.kn
    }
    fn brittle(&self) -> bool {
        self.soft <= 0.0 || self.cut >= 1.0
    }
    /// Opening at breakage `σc/kn·(1 + ζ(1 − γ))` (m).
    fn u_break(&self) -> f64 {
        if self.brittle() {
            self.u_peak()
        } else {
            self.u_peak() * (1.0 + self.soft * (1.0 - self.cut))
        }
    }
    /// Envelope stress at opening `u` past zero (Pa).
    fn envelope(&self, u: f64) -> f64 {
        self.ten - self.kn / self.soft * (u - self.u_peak())
    }
    /// `A·σc²/(2kn)` (J): the strain energy at the peak.
    fn e_peak(&self) -> f64 {
        self.area * self.ten * self.ten / (2.0 * self.kn)
    }
}

fn is_softbond<M: ContactModel>() -> bool {
    M::NAME == "softbond"
}

fn with_props<M: ContactModel>(m: &M, props: &[(&str, f64)]) -> Result<M, HarnessError> {
    let mut m = m.clone();
    for (n, v) in props {
        m.set_property(n, &PropertyValue::Scalar(*v))
            .map_err(|e| HarnessError::model("soft-bond protocol variant", e))?;
    }
    m.validate()
        .map_err(|e| HarnessError::model("soft-bond protocol variant", e))?;
    Ok(m)
}

fn overridden<M: ContactModel>(p: &Prepared<M>, names: &[&str]) -> bool {
    p.overrides.iter().any(|(n, _)| names.contains(&n.as_str()))
}

fn config<M: ContactModel>(p: &Prepared<M>, record_every: u64) -> DriverConfig {
    DriverConfig {
        dt: p.defaults.dt,
        inertial_mass: p.defaults.inertial_mass,
        record_every,
        ..DriverConfig::default()
    }
}

fn flag(name: &str, ok: bool) -> Check {
    Check::relative(name, 1.0, if ok { 1.0 } else { 0.0 }, 0.0)
}

fn records_before(h: &ContactHistory, step: Option<u64>) -> impl Iterator<Item = &Record> {
    let s = step.unwrap_or(u64::MAX);
    h.records.iter().filter(move |r| r.step < s)
}

fn breakage_step(h: &ContactHistory) -> Option<u64> {
    h.peaks.breakage.map(|b| b.step)
}

/// Trapezoidal work plus, on the breakage step, the part the driver's trapezoid misses: the
/// force path is elastic to the trial force `F_prev + kn·A·du` and drops at the step end, so the
/// work on that step is `½(F_prev + F_trial)·du`, not `½(F_prev + F_after)·du`.
fn work_with_break_kink(h: &ContactHistory, sb: &Sb, du: f64) -> Option<f64> {
    let last = h.records.last()?;
    let Some(b) = h.peaks.breakage else {
        return Some(last.work);
    };
    if b.mode != crate::driver::FailureMode::Tension {
        return None;
    }
    // The force just before the breakage step: on the envelope (or the elastic line) at the
    // opening one step earlier.
    let u_prev = b.normal_displacement - du;
    let f_prev = if sb.brittle() || u_prev <= sb.u_peak() {
        sb.kn * sb.area * u_prev
    } else {
        sb.envelope(u_prev) * sb.area
    };
    let f_trial = f_prev + sb.kn * sb.area * du;
    // The driver booked ½(f_prev + F_after)·du with F_after = 0 (tensile force dropped).
    Some(last.work + 0.5 * f_trial * du)
}

// ---------------------------------------------------------------------------------------------
// pull

/// `pull`: bonded contacts opened at constant velocity to breakage. Without `sb_soft`/`sb_cut`
/// overrides, the three variants ζ/γ = 0/1, 10/0, 20/0 run side by side
/// (`zeta0_gamma1`, `zeta10_gamma0`, `zeta20_gamma0`); with them, one contact `c1`.
pub fn pull<M: ContactModel>(p: &Prepared<M>) -> Result<ProtocolOutput, HarnessError> {
    let variants: Vec<(String, M)> = if overridden(p, &["sb_soft", "sb_cut"]) {
        vec![("c1".to_string(), p.model.clone())]
    } else {
        [(0.0, 1.0), (10.0, 0.0), (20.0, 0.0)]
            .iter()
            .map(|&(z, g)| {
                Ok((
                    format!("zeta{z}_gamma{g}"),
                    with_props(&p.model, &[("sb_soft", z), ("sb_cut", g)])?,
                ))
            })
            .collect::<Result<_, HarnessError>>()?
    };
    let sb0 = Sb::of(p, &p.model)?;
    let du = sb0.u_peak() / 1000.0;
    let mut setups = Vec::new();
    for (label, m) in &variants {
        let sb = Sb::of(p, m)?;
        let steps = ((1.02 * sb.u_break() / du).ceil() as u64 + 200).min(5_000_000);
        setups.push(
            ContactSetup::new(label.clone(), m.clone(), p.defaults.geometry)
                .with_methods([BOND_AT_CONTACT])
                .with_motion([Segment::open(steps, du / p.defaults.dt)]),
        );
    }
    let mut cfg = config(p, 10);
    cfg.stop = StopRule::AfterBondsBroken { extra_steps: 100 };
    let histories = drive(&cfg, setups)?.histories();
    let mut checks = Vec::new();
    if is_softbond::<M>() {
        for ((label, m), h) in variants.iter().zip(&histories) {
            checks.extend(pull_checks(label, &Sb::of(p, m)?, h, du));
        }
    }
    Ok(ProtocolOutput {
        histories,
        checks,
        plot: PlotSpec::new(
            "pull: soft-bond contact, normal stress vs opening",
            "normal_displacement",
            "normal_stress",
        ),
        wide: Some(("normal_displacement".into(), "normal_stress".into())),
        long_csv: true,
    })
}

fn pull_checks(label: &str, sb: &Sb, h: &ContactHistory, du: f64) -> Vec<Check> {
    let mut c = Vec::new();
    let name = |s: &str| format!("{label}: {s}");
    let peak = h.peaks.tension;
    c.push(Check::relative(
        name("peak force = sigma_c*A (N)"),
        sb.ten * sb.area,
        peak.map_or(0.0, |e| e.force),
        1e-9,
    ));
    c.push(Check::relative(
        name("opening at peak = sigma_c/kn (m)"),
        sb.u_peak(),
        peak.map_or(0.0, |e| e.normal_displacement),
        1e-9,
    ));
    let u_b = sb.u_break();
    let b = h.peaks.breakage;
    c.push(flag(
        &name("fails in tension (1 = yes)"),
        b.is_some_and(|b| b.mode == crate::driver::FailureMode::Tension),
    ));
    c.push(Check::relative(
        name("opening at breakage = sigma_c/kn*(1+zeta(1-gamma)) (m, step end; step-limited)"),
        u_b,
        b.map_or(0.0, |b| b.normal_displacement),
        1.01 * du / u_b,
    ));
    let brk = breakage_step(h);
    if !sb.brittle() {
        let soft: Vec<&Record> = records_before(h, brk)
            .filter(|r| r.bond_status == BondStatus::Softening)
            .collect();
        let dev = soft
            .iter()
            .map(|r| (r.normal_stress().unwrap_or(0.0) - sb.envelope(r.normal_displacement)).abs())
            .fold(0.0, f64::max);
        c.push(Check::scaled(
            name("max |sigma - sigma_env(u)| on the softening branch (Pa, rel. to sigma_c)"),
            0.0,
            dev,
            sb.ten,
            1e-9,
        ));
        // Breakage opening read off the recorded envelope: where it reaches gamma*sigma_c.
        if let [.., r1, r2] = soft.as_slice() {
            let (s1, s2) = (
                r1.normal_stress().unwrap_or(0.0),
                r2.normal_stress().unwrap_or(0.0),
            );
            let slope = (s2 - s1) / (r2.normal_displacement - r1.normal_displacement);
            let u = r2.normal_displacement + (sb.cut * sb.ten - s2) / slope;
            c.push(Check::relative(
                name("opening where the recorded envelope reaches gamma*sigma_c (m)"),
                u_b,
                u,
                1e-9,
            ));
        }
    }
    if let Some(last) = h.records.last() {
        let e = &last.energies;
        let (soft_e, brk_e) = if sb.brittle() {
            (0.0, sb.e_peak())
        } else {
            (
                (1.0 - sb.cut * sb.cut) * (1.0 + sb.soft) * sb.e_peak(),
                sb.cut * sb.cut * sb.e_peak(),
            )
        };
        let total = soft_e + brk_e;
        // One step decides where breakage cuts the curve. The breaking step's trial force lies
        // at most s = (1 + 1/ζ)·kn·A·du above γ·σc·A (brittle: above σc·A with s = kn·A·du), so
        // both energies are off by at most ≈ 2·(γ + s')·s'·A·σc²/(2kn), s' = s/(σc·A).
        let s1 = if sb.brittle() {
            1.0
        } else {
            1.0 + 1.0 / sb.soft
        } * du
            / sb.u_peak();
        let g = if sb.brittle() { 1.0 } else { sb.cut };
        let tol = 1.5 * 2.0 * (g + s1) * s1 * sb.e_peak() / total + 1e-12;
        c.push(Check::scaled(
            name("softening dissipation = (1-gamma^2)(1+zeta)*A*sigma_c^2/(2kn) (J; step-limited)"),
            soft_e,
            e.softening,
            total,
            tol,
        ));
        c.push(Check::scaled(
            name("breakage energy = gamma^2*A*sigma_c^2/(2kn), brittle A*sigma_c^2/(2kn) (J; step-limited)"),
            brk_e,
            e.breakage,
            total,
            tol,
        ));
        if let Some(w) = work_with_break_kink(h, sb, du) {
            c.push(Check::relative(
                name("energy balance: work (breakage step elastic to the trial) = strain + dissipated (J)"),
                e.strain + e.total_dissipated(),
                w,
                1e-9,
            ));
        }
        c.push(Check::scaled(
            name("normal force after breakage (N, rel. to sigma_c*A)"),
            0.0,
            last.normal_force,
            sb.ten * sb.area,
            0.0,
        ));
    }
    c
}

// ---------------------------------------------------------------------------------------------
// pull-unload

/// `pull-unload`: open into softening to halfway down the envelope, close back into
/// compression (opening −σc/kn), reopen to breakage. Defaults ζ = 10, γ = 0 unless
/// `sb_soft`/`sb_cut` are set.
pub fn pull_unload<M: ContactModel>(p: &Prepared<M>) -> Result<ProtocolOutput, HarnessError> {
    let m = if overridden(p, &["sb_soft", "sb_cut"]) || !is_softbond::<M>() {
        p.model.clone()
    } else {
        with_props(&p.model, &[("sb_soft", 10.0), ("sb_cut", 0.0)])?
    };
    let sb = Sb::of(p, &m)?;
    let du = sb.u_peak() / 1000.0;
    let u_turn = if sb.brittle() {
        0.5 * sb.u_peak()
    } else {
        0.5 * (sb.u_peak() + sb.u_break())
    };
    let n1 = (u_turn / du).round() as u64;
    let n2 = ((u_turn + sb.u_peak()) / du).round() as u64;
    let n3 = ((1.02 * sb.u_break() + sb.u_peak()) / du).ceil() as u64 + 200;
    let v = du / p.defaults.dt;
    let setup = ContactSetup::new("c1", m.clone(), p.defaults.geometry)
        .with_methods([BOND_AT_CONTACT])
        .with_motion([
            Segment::open(n1, v),
            Segment::close(n2, v),
            Segment::open(n3, v),
        ]);
    let mut cfg = config(p, 10);
    cfg.stop = StopRule::AfterBondsBroken { extra_steps: 100 };
    let histories = drive(&cfg, vec![setup])?.histories();
    let mut checks = Vec::new();
    if is_softbond::<M>() && !sb.brittle() {
        let h = &histories[0];
        let at = |step: u64| h.records.iter().find(|r| r.step == step);
        let fa = sb.ten * sb.area;
        let k = sb.kn * sb.area;
        if let (Some(turn), Some(bottom), Some(back)) = (at(n1), at(n1 + n2), at(n1 + 2 * n2)) {
            checks.push(Check::scaled(
                "force at the turning point = sigma_env(u_turn)*A (N, rel. to sigma_c*A)",
                sb.envelope(u_turn) * sb.area,
                turn.normal_force,
                fa,
                1e-9,
            ));
            let slope_dev = h
                .records
                .windows(2)
                .filter(|w| w[0].step >= n1 && w[1].step <= n1 + n2)
                .map(|w| {
                    let du = w[1].normal_displacement - w[0].normal_displacement;
                    ((w[1].normal_force - w[0].normal_force) - k * du).abs() / (k * du.abs())
                })
                .fold(0.0, f64::max);
            checks.push(Check::scaled(
                "unloading slope = kn*A (max relative deviation between records)",
                0.0,
                slope_dev,
                1.0,
                1e-9,
            ));
            checks.push(Check::scaled(
                "force at the bottom = F_turn - kn*A*(u_turn + sigma_c/kn) (N, compression)",
                turn.normal_force - k * (u_turn + sb.u_peak()),
                bottom.normal_force,
                fa,
                1e-9,
            ));
            checks.push(Check::scaled(
                "reload meets the envelope where it left: F(u_turn) again (N)",
                turn.normal_force,
                back.normal_force,
                fa,
                1e-9,
            ));
            checks.push(Check::scaled(
                "no softening dissipation while unloading and reloading (J)",
                turn.energies.softening,
                back.energies.softening,
                sb.e_peak(),
                1e-12,
            ));
            let brk = breakage_step(h);
            let dev = records_before(h, brk)
                .filter(|r| r.step > n1 + 2 * n2 && r.bond_status == BondStatus::Softening)
                .map(|r| {
                    (r.normal_stress().unwrap_or(0.0) - sb.envelope(r.normal_displacement)).abs()
                })
                .fold(0.0, f64::max);
            checks.push(Check::scaled(
                "on the envelope after reloading: max |sigma - sigma_env| (Pa, rel. to sigma_c)",
                0.0,
                dev,
                sb.ten,
                1e-9,
            ));
            checks.push(Check::relative(
                "opening at breakage = sigma_c/kn*(1+zeta(1-gamma)) (m, step end; step-limited)",
                sb.u_break(),
                h.peaks.breakage.map_or(0.0, |b| b.normal_displacement),
                1.01 * du / sb.u_break(),
            ));
        }
    }
    Ok(ProtocolOutput {
        histories,
        checks,
        plot: PlotSpec::new(
            "pull-unload: softening envelope and elastic unload/reload",
            "normal_displacement",
            "normal_stress",
        ),
        wide: None,
        long_csv: true,
    })
}

// ---------------------------------------------------------------------------------------------
// shear-bond

/// Normal stresses of `shear-bond` (Pa, tension positive).
pub const SHEAR_BOND_STRESSES: [f64; 3] = [-10e6, 0.0, 5e6];

/// `shear-bond`: three bonded contacts held at σn = −10e6, 0, +5e6 Pa by the driver's
/// normal-stress feedback, sheared along t1 to failure, then sliding.
pub fn shear_bond<M: ContactModel>(p: &Prepared<M>) -> Result<ProtocolOutput, HarnessError> {
    let sb = Sb::of(p, &p.model)?;
    let tau_max = SHEAR_BOND_STRESSES
        .iter()
        .map(|&s| sb.coh - s.min(sb.ten) * sb.tan_fa)
        .fold(0.0, f64::max);
    let dus = sb.coh / sb.ks / 5000.0;
    let n_fail = (1.05 * tau_max / sb.ks / dus).ceil() as u64;
    let v = Vector3::new(0.0, dus / p.defaults.dt, 0.0);
    let setups: Vec<_> = SHEAR_BOND_STRESSES
        .iter()
        .map(|&s| {
            ContactSetup::new(format!("sn_{s:e}"), p.model.clone(), p.defaults.geometry)
                .with_methods([BOND_AT_CONTACT])
                .with_motion([
                    Segment::normal_stress(100, s),
                    Segment::normal_stress(n_fail + 2000, s).with_velocity(v),
                ])
        })
        .collect();
    let histories = drive(&config(p, 10), setups)?.histories();
    let mut checks = Vec::new();
    if is_softbond::<M>() {
        for (&s, h) in SHEAR_BOND_STRESSES.iter().zip(&histories) {
            let label = &h.label;
            let tau_c = sb.coh - s.min(sb.ten) * sb.tan_fa;
            let b = h.peaks.breakage;
            checks.push(flag(
                &format!("{label}: fails in shear (1 = yes)"),
                b.is_some_and(|b| b.mode == crate::driver::FailureMode::Shear),
            ));
            let before = records_before(h, breakage_step(h)).last();
            checks.push(Check::scaled(
                format!("{label}: normal stress held by feedback at failure (Pa, rel. to sigma_c)"),
                s,
                before.and_then(|r| r.normal_stress()).unwrap_or(f64::NAN),
                sb.ten,
                1e-9,
            ));
            let peak = h.peaks.shear.map_or(0.0, |x| x.0) / sb.area;
            checks.push(Check::relative(
                format!("{label}: peak shear stress = c - sigma_n*tan(phi) (Pa; step-limited)"),
                tau_c,
                peak,
                1.01 * sb.ks * dus / tau_c,
            ));
            if let Some(last) = h.records.last() {
                let expect = sb.fric * (-s).max(0.0);
                checks.push(Check::scaled(
                    format!("{label}: sliding shear stress = fric*|sigma_n| after failure (Pa, rel. to c)"),
                    expect,
                    last.shear_stress().unwrap_or(f64::NAN).abs(),
                    sb.coh,
                    1e-9,
                ));
            }
        }
    }
    Ok(ProtocolOutput {
        histories,
        checks,
        plot: PlotSpec::new(
            "shear-bond: shear stress vs shear displacement at three normal stresses",
            "shear_displacement",
            "shear_stress",
        ),
        wide: Some(("shear_displacement".into(), "shear_stress".into())),
        long_csv: true,
    })
}

// ---------------------------------------------------------------------------------------------
// bend and twist

/// Normal stress of the unbonded contacts of `bend` and `twist` (Pa).
pub const ROTATION_NORMAL_STRESS: f64 = -10e6;

#[derive(Clone, Copy, PartialEq)]
enum Rotation {
    Bend,
    Twist,
}

/// `bend`: a bonded contact bent about t1 to failure (σ = |Mb|·R/I reaches σc), and an unbonded
/// one under −10e6 Pa bent to its rolling limit λb·|Fn|·R/4.
pub fn bend<M: ContactModel>(p: &Prepared<M>) -> Result<ProtocolOutput, HarnessError> {
    rotate(p, Rotation::Bend)
}

/// `twist`: a bonded contact twisted to failure (τ = |Mt|·R/J reaches c), and an unbonded one
/// under −10e6 Pa twisted to its limit λt·(2/3)·μ·|Fn|·R.
pub fn twist<M: ContactModel>(p: &Prepared<M>) -> Result<ProtocolOutput, HarnessError> {
    rotate(p, Rotation::Twist)
}

fn rotate<M: ContactModel>(
    p: &Prepared<M>,
    kind: Rotation,
) -> Result<ProtocolOutput, HarnessError> {
    let sb = Sb::of(p, &p.model)?;
    // Bonded failure moment and the rotation stiffness.
    let (m_fail, k_rot) = match kind {
        Rotation::Bend => (sb.ten * sb.inertia() / sb.radius, sb.kn * sb.inertia()),
        Rotation::Twist => (sb.coh * sb.polar() / sb.radius, sb.ks * sb.polar()),
    };
    let dth = m_fail / k_rot / 5000.0;
    let rate = dth / p.defaults.dt;
    let seg = |n: u64| match kind {
        Rotation::Bend => Segment::bend(n, rate, [1.0, 0.0]),
        Rotation::Twist => Segment::twist(n, rate),
    };
    let fn_abs = -ROTATION_NORMAL_STRESS * sb.area;
    let m_lim = match kind {
        Rotation::Bend => sb.bmul * fn_abs * sb.radius / 4.0,
        Rotation::Twist => sb.tmul * 2.0 / 3.0 * sb.fric * fn_abs * sb.radius,
    };
    let n_lim = ((m_lim / k_rot / dth).ceil() as u64).clamp(10, 1_000_000);
    let bonded = ContactSetup::new("bonded", p.model.clone(), p.defaults.geometry)
        .with_methods([BOND_AT_CONTACT])
        .with_motion([seg(5600)]);
    let s = seg(2 * n_lim + 500);
    let unbonded = ContactSetup::new(
        "unbonded",
        p.model.clone(),
        p.defaults.geometry.with_gap(0.0),
    )
    .with_motion([
        Segment::normal_stress(100, ROTATION_NORMAL_STRESS),
        Segment::normal_stress(s.steps, ROTATION_NORMAL_STRESS).with_spin(s.spin),
    ]);
    let histories = drive(&config(p, 5), vec![bonded, unbonded])?.histories();
    let moment = |r: &Record| match kind {
        Rotation::Bend => r.bending_moment_magnitude(),
        Rotation::Twist => r.twist_moment.abs(),
    };
    let name = match kind {
        Rotation::Bend => "bend",
        Rotation::Twist => "twist",
    };
    let mut checks = Vec::new();
    if is_softbond::<M>() {
        let h = &histories[0];
        let b = h.peaks.breakage;
        let expected_mode = match kind {
            Rotation::Bend => crate::driver::FailureMode::Tension,
            Rotation::Twist => crate::driver::FailureMode::Shear,
        };
        checks.push(flag(
            &format!("bonded: fails in {} (1 = yes)", expected_mode.label()),
            b.is_some_and(|b| b.mode == expected_mode),
        ));
        let peak = records_before(h, breakage_step(h))
            .map(moment)
            .fold(0.0, f64::max);
        let formula = match kind {
            Rotation::Bend => "bonded: failure moment = sigma_c*I/R (N*m; step-limited)",
            Rotation::Twist => "bonded: failure moment = c*J/R (N*m; step-limited)",
        };
        // Records every 5 steps: the last recorded moment is within 5 rotation steps.
        checks.push(Check::relative(
            formula,
            m_fail,
            peak,
            5.05 * k_rot * dth / m_fail,
        ));
        let u = &histories[1];
        if let Some(last) = u.records.last() {
            let expect = match kind {
                Rotation::Bend => sb.bmul * last.normal_force.abs() * sb.radius / 4.0,
                Rotation::Twist => {
                    sb.tmul * 2.0 / 3.0 * sb.fric * last.normal_force.abs() * sb.radius
                }
            };
            let formula = match kind {
                Rotation::Bend => "unbonded: rolling limit = bmul*|Fn|*R/4 (N*m)",
                Rotation::Twist => "unbonded: twisting limit = tmul*(2/3)*fric*|Fn|*R (N*m)",
            };
            checks.push(Check::relative(formula, expect, moment(last), 1e-9));
            checks.push(Check::scaled(
                "unbonded: normal stress held by feedback (Pa, rel. to |sigma_n|)",
                ROTATION_NORMAL_STRESS,
                last.normal_stress().unwrap_or(f64::NAN),
                -ROTATION_NORMAL_STRESS,
                1e-9,
            ));
        }
    }
    let (x, y) = match kind {
        Rotation::Bend => ("bending_rotation", "bending_moment"),
        Rotation::Twist => ("twist_rotation", "twist_moment"),
    };
    Ok(ProtocolOutput {
        histories,
        checks,
        plot: PlotSpec::new(
            format!("{name}: moment vs rotation, bonded and unbonded"),
            x,
            y,
        ),
        wide: Some((x.into(), y.into())),
        long_csv: true,
    })
}
