//! The properties of the suite. Each check returns `(cases run, outcome)`.
//!
//! ## Tolerances, and where they come from
//! * **Exact** (`open_contact_is_force_free`, `save_restore`, `extreme_inputs`, the no-tension
//!   half of `coulomb_envelope`, zero moments of point-contact laws): nothing is computed that
//!   could round, so any deviation is a defect.
//! * **Coulomb, `1 + 1e-12`**: a model limits the shear force by one rescaling
//!   `Fs ← Fs·(μ|Fn|/|Fs|)`, which rounds to a few ulp (≈ 1e-15) above the limit; 1e-12 leaves three
//!   orders of margin while a wrong limit (e.g. 1.001μ) is caught.
//! * **Frame checks, `frame_tol` (1e-12) × the largest |F| (|M|) seen so far in the run**: the
//!   two runs differ only by rounding in rotated components. An incremental update
//!   `F ← F + k·du` carries an *absolute* error proportional to the stored magnitude, not to the
//!   current value (which may have been unloaded to nearly zero), and adds a few ulp per step:
//!   over at most a few dozen steps this stays near 1e-14 of the peak.
//! * **Energy, `energy_tol` (1e-9) × Σ(|F̄|·|du| + |M̄|·|dθ|) + 1e-12 × Σ k·|du|²**: the
//!   trapezoidal rule `½(F₀+F₁)·du` is *exact* for an incremental linear spring,
//!   `½(F₀ + F₀ + k·du)·du = ½k(u₁² − u₀²)`, and for the absolute update `F = k·(gap − g_r)`
//!   while the contact stays closed (it is the same parabola). With a Coulomb limit the identity
//!   `W − ΔE_strain = F̄·(du − ΔF/k)` is the slip dissipation the model has to book, so the balance is
//!   an identity in exact arithmetic and only rounding remains: each step's work and energy are
//!   products of rounded numbers of size |F|·|du|, and the second term covers rounding of the
//!   stored gap (k·du² per step). 1e-9 of the work scale is far above accumulated rounding
//!   (N·ε ≈ 1e-14) and far below any wrong bookkeeping, which errs by a finite fraction of one
//!   step's work. The unbonded history keeps the contact closed (a step that crosses the touch
//!   gap is not trapezoidal: the force path has a kink inside the step), and a bonded history runs
//!   with `elastic_only` (a breakage inside a step is not trapezoidal either).
//! * **Non-negative dissipation** is asserted only where it is a theorem of the discrete update:
//!   on histories whose normal compression never decreases (and on bonded elastic ones). A Coulomb
//!   step turns the trial force `F_t = F0 + k*du` into `F1 = s*F_t` (`0 <= s < 1`); the booked slip
//!   `(F0+F1)/2 . (F_t - F1)/k = (1-s)/(2k) * (F0 . F_t + s|F_t|^2)` is >= 0 because
//!   `|F0| <= mu|Fn0| <= mu|Fn1| = s|F_t|`. When the cone shrinks inside a step *and* the shear
//!   reverses by more than the elastic shear displacement, the trapezoidal identity books a
//!   negative slip increment, so the two halves of the `Energies` contract (trapezoidal balance,
//!   totals never negative) cannot both hold for such a step; the suite asserts the balance there.
//! * **Dashpot, `energy_tol` × (|F_total| + |F_spring|)·|du|**: at constant velocity the dashpot force
//!   is constant, so each step dissipates `F_d·du` exactly; `F_d` is the difference of two runs and
//!   carries the rounding of the larger force.

use super::drive::{Case, GeometryKind, Run, V3, cases, dist, rot_yz, show};
use super::{Outcome, Subject, SuiteConfig};
use contact_api::{
    Access, ContactEnds, ContactError, ContactFrame, ContactModel, ContactResponse, Energies,
    Method, PropertyValue, Requirements,
};
use nalgebra::Rotation3;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner};
use std::cell::Cell;
use std::fmt::Debug;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// A check: subject, configuration, index (to derive its seed) → (cases run, outcome).
pub(crate) type Check<M> = fn(&Subject<M>, &SuiteConfig, u8) -> (u32, Outcome);

/// Names of every property, in run order.
pub(crate) const NAMES: [&str; 12] = [
    "static_contract",
    "open_contact_is_force_free",
    "coulomb_envelope",
    "objectivity_shear_axes",
    "objectivity_rigid_rotation",
    "action_reaction",
    "energy_balance",
    "dashpot_energy",
    "save_restore",
    "extreme_inputs",
    "declared_requirements",
    "subject_matches_model",
];

/// Every check, in the order of [`NAMES`].
pub(crate) fn all<M: ContactModel>() -> [Check<M>; 12] {
    [
        static_contract::<M>,
        open_contact::<M>,
        coulomb::<M>,
        objectivity_local::<M>,
        objectivity_global::<M>,
        action_reaction::<M>,
        energy_balance::<M>,
        dashpot_energy::<M>,
        save_restore::<M>,
        extreme_inputs::<M>,
        declared_requirements::<M>,
        subject_matches_model::<M>,
    ]
}

type R = Result<(), String>;

/// Runs `test` on `config.cases` values of `strategy` with a fixed ChaCha seed.
fn run_cases<S>(
    config: &SuiteConfig,
    index: u8,
    strategy: S,
    test: impl Fn(&S::Value) -> R,
) -> (u32, Outcome)
where
    S: Strategy,
    S::Value: Debug,
{
    let mut seed = config.seed;
    seed[31] ^= index;
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &seed);
    let cfg = Config {
        cases: config.cases,
        max_shrink_iters: config.max_shrink_iters,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(cfg, rng);
    let count = Cell::new(0u32);
    let result = runner.run(&strategy, |v| {
        count.set(count.get() + 1);
        test(&v).map_err(|m| TestCaseError::fail(format!("{m}\ninput: {v:?}")))
    });
    let outcome = match result {
        Ok(()) => Outcome::Passed,
        Err(TestError::Fail(reason, _)) => Outcome::Failed(reason.to_string()),
        Err(TestError::Abort(reason)) => Outcome::Failed(format!("aborted: {reason}")),
    };
    (count.get(), outcome)
}

fn ensure(cond: bool, msg: impl FnOnce() -> String) -> R {
    if cond { Ok(()) } else { Err(msg()) }
}

fn is_zero(r: &ContactResponse) -> bool {
    r.force.iter().chain(r.moment.iter()).all(|x| *x == 0.0)
}

fn all_finite(v: &V3) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn energies_finite(e: &Energies) -> bool {
    e.named().iter().all(|(_, x)| x.is_finite())
}

fn pv_finite(v: &PropertyValue) -> bool {
    match v {
        PropertyValue::Scalar(x) => x.is_finite(),
        PropertyValue::Vector(v) => v.iter().all(|x| x.is_finite()),
        PropertyValue::Table(t) => t.iter().flatten().all(|x| x.is_finite()),
    }
}

// ---------------------------------------------------------------------------------------------
// static_contract

/// Parses the `[lo, hi)`-style range text of a property row: `(lo, lo closed, hi, hi closed)`.
pub(crate) fn parse_range(text: &str) -> Option<(f64, bool, f64, bool)> {
    let start = text.find(['[', '('])?;
    let end = start + text[start..].find([']', ')'])?;
    let (a, b) = text[start + 1..end].split_once(',')?;
    let bound = |s: &str| -> Option<f64> {
        match s.trim() {
            "inf" | "+inf" | "∞" | "+∞" => Some(f64::INFINITY),
            "-inf" | "-∞" => Some(f64::NEG_INFINITY),
            t => t.parse().ok(),
        }
    };
    Some((
        bound(a)?,
        text[start..].starts_with('['),
        bound(b)?,
        text[end..].starts_with(']'),
    ))
}

/// Values a writable property with this current value and range must reject.
fn invalid_values(current: &PropertyValue, range: &str) -> Vec<PropertyValue> {
    match current {
        PropertyValue::Scalar(_) => {
            let mut v = vec![f64::NAN];
            if let Some((lo, lo_closed, hi, hi_closed)) = parse_range(range) {
                if lo.is_finite() {
                    v.push(lo - (1.0 + lo.abs()));
                    if !lo_closed {
                        v.push(lo);
                    }
                } else if !lo_closed {
                    v.push(f64::NEG_INFINITY);
                }
                if hi.is_finite() {
                    v.push(hi + (1.0 + hi.abs()));
                    if !hi_closed {
                        v.push(hi);
                    }
                } else if !hi_closed {
                    v.push(f64::INFINITY);
                }
            }
            v.into_iter().map(PropertyValue::Scalar).collect()
        }
        PropertyValue::Vector(_) => vec![
            PropertyValue::Vector([f64::NAN, 0.0, 0.0]),
            PropertyValue::Vector([0.0, 0.0, f64::INFINITY]),
        ],
        PropertyValue::Table(_) => vec![PropertyValue::Table(vec![[f64::NAN, 1.0]])],
    }
}

fn static_contract<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let strategy = cases(&s.params, s.geometries.clone(), 1, s.can_bond);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let model = &case.model;
        model
            .validate()
            .map_err(|e| format!("the subject's strategy drew an invalid parameter set: {e}"))?;
        let run = Run::at_touch(s, model.clone(), case.ends);
        let (state, geometry) = (&run.state, &run.geometry);
        let specs = M::properties();
        for (k, a) in specs.iter().enumerate() {
            ensure(!specs[..k].iter().any(|b| b.name == a.name), || {
                format!("property `{}` appears twice in the table", a.name)
            })?;
        }
        // Unknown names.
        let unknown = "no_such_property_zz";
        let mut m = model.clone();
        match m.set_property(unknown, &PropertyValue::Scalar(1.0)) {
            Err(ContactError::UnknownProperty { name, known, .. }) => {
                ensure(name == unknown, || {
                    format!("UnknownProperty names `{name}`")
                })?;
                for spec in specs {
                    ensure(known.split(", ").any(|k| k == spec.name), || {
                        format!(
                            "UnknownProperty's known list `{known}` lacks `{}`",
                            spec.name
                        )
                    })?;
                }
            }
            other => {
                return Err(format!(
                    "set_property(`{unknown}`) gave {other:?}, not UnknownProperty"
                ));
            }
        }
        match model.property(state, geometry, unknown) {
            Err(ContactError::UnknownProperty { .. }) => {}
            other => {
                return Err(format!(
                    "property(`{unknown}`) gave {other:?}, not UnknownProperty"
                ));
            }
        }
        for spec in specs {
            let name = spec.name;
            let value = model.property(state, geometry, name).map_err(|e| {
                format!("property `{name}` is in the table but cannot be read: {e}")
            })?;
            ensure(pv_finite(&value), || {
                format!("property `{name}` reads non-finite {value}")
            })?;
            match spec.access {
                Access::ReadOnly => {
                    let mut m = model.clone();
                    match m.set_property(name, &value) {
                        Err(ContactError::ReadOnly { name: n, .. }) if n == name => {}
                        other => {
                            return Err(format!(
                                "set_property on read-only `{name}` gave {other:?}, not ReadOnly"
                            ));
                        }
                    }
                    ensure(&m == model, || {
                        format!("rejected write to `{name}` changed the model")
                    })?;
                }
                Access::ReadWrite => {
                    let mut m = model.clone();
                    m.set_property(name, &value).map_err(|e| {
                        format!(
                            "writing back the value {value} just read from `{name}` failed: {e}"
                        )
                    })?;
                    let again = m
                        .property(state, geometry, name)
                        .map_err(|e| e.to_string())?;
                    ensure(again == value, || {
                        format!("`{name}`: wrote {value}, read back {again}")
                    })?;
                    for bad in invalid_values(&value, spec.range) {
                        let mut m = model.clone();
                        let res = catch_unwind(AssertUnwindSafe(|| m.set_property(name, &bad)))
                            .map_err(|_| format!("set_property(`{name}`, {bad}) panicked"))?;
                        match &res {
                            Err(e @ ContactError::InvalidValue { name: n, .. }) if n == name => {
                                ensure(e.to_string().contains(name), || {
                                    format!("error `{e}` does not name `{name}`")
                                })?;
                            }
                            other => {
                                return Err(format!(
                                    "set_property(`{name}`, {bad}) with range `{}` gave {other:?}, \
                                     not InvalidValue",
                                    spec.range
                                ));
                            }
                        }
                        ensure(&m == model, || {
                            format!("rejected set_property(`{name}`, {bad}) changed the model")
                        })?;
                    }
                }
            }
        }
        // Methods with invalid arguments must fail cleanly and change nothing.
        let bad_methods = [
            Method::Deformability {
                emod: f64::NAN,
                kratio: 1.0,
            },
            Method::Deformability {
                emod: -1e9,
                kratio: 1.0,
            },
            Method::Deformability {
                emod: f64::INFINITY,
                kratio: 1.0,
            },
            Method::Deformability {
                emod: 1e9,
                kratio: f64::NAN,
            },
            Method::Deformability {
                emod: 1e9,
                kratio: -1.0,
            },
            Method::ComputeStiffness {
                emod: f64::NAN,
                poisson: 0.2,
            },
            Method::ComputeStiffness {
                emod: 1e9,
                poisson: f64::NAN,
            },
            Method::AssignStiffness {
                kn: f64::NAN,
                kratio: 1.0,
            },
            Method::AssignStiffness {
                kn: -1.0,
                kratio: 1.0,
            },
        ];
        for method in bad_methods {
            let mut m = model.clone();
            let mut st = state.clone();
            let res = catch_unwind(AssertUnwindSafe(|| {
                m.apply_method(&mut st, geometry, &method)
            }))
            .map_err(|_| format!("apply_method({method:?}) panicked"))?;
            ensure(res.is_err(), || {
                format!("apply_method({method:?}) accepted invalid arguments")
            })?;
            ensure(&m == model && &st == state, || {
                format!("rejected apply_method({method:?}) changed the model or the state")
            })?;
        }
        if s.has_area {
            let a = model.area(geometry);
            ensure(a.is_some_and(|a| a.is_finite() && a > 0.0), || {
                format!("subject declares has_area but area({geometry:?}) = {a:?}")
            })?;
        }
        if s.can_bond {
            let mut run = Run::at_touch(s, model.clone(), case.ends);
            run.bond()?;
            run.elastic_only = true;
            let k = model.effective_stiffness(&run.state, &run.geometry).normal;
            let r = run.step(V3::new(case.scale, 0.0, 0.0), V3::zeros());
            if s.has_tension_when_bonded && k > 0.0 {
                ensure(r.force.x > 0.0, || {
                    format!(
                        "bonded contact opened by {:e} gave {} (no tension)",
                        case.scale,
                        show(&r)
                    )
                })?;
            } else if !s.has_tension_when_bonded {
                ensure(r.force.x <= 0.0, || {
                    format!("subject declares no bonded tension but got {}", show(&r))
                })?;
            }
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// open_contact_is_force_free

fn open_contact<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let strategy = cases(&s.params, s.geometries.clone(), c.max_steps, false);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let mut run = Run::at_touch(s, case.model.clone(), case.ends);
        let touch = run.touch();
        let n = case.steps.len();
        let preload = if case.aux[0] < 0.5 { n / 2 } else { 0 };
        for k in 0..preload {
            let (du, dth) = case.motion(k, -1.2);
            run.step(du, dth);
        }
        let floor = touch + case.scale * (0.01 + case.aux[1]);
        for k in preload..n {
            let (mut du, dth) = case.motion(k, 0.0);
            if k == preload || run.geometry.gap + du.x < floor {
                du.x = floor - run.geometry.gap;
            }
            let r = run.step(du, dth);
            ensure(run.geometry.gap > touch, || "driver: gap not open".into())?;
            ensure(is_zero(&r) && !r.active, || {
                format!(
                    "step {k}: open contact (gap {:e} > touch gap {touch:e}) returned {}",
                    run.geometry.gap,
                    show(&r)
                )
            })?;
            ensure(!run.model.is_active(&run.state, &run.geometry), || {
                format!("step {k}: is_active true at gap {:e}", run.geometry.gap)
            })?;
            let cr = run.model.current_response(&run.state);
            ensure(is_zero(&cr), || {
                format!("step {k}: current_response {}", show(&cr))
            })?;
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// coulomb_envelope

fn coulomb<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let strategy = cases(&s.params, s.geometries.clone(), c.max_steps, s.can_bond);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let mut run = Run::at_touch(s, case.model.clone(), case.ends);
        if case.bonded {
            run.bond()?;
        }
        let mu = (s.friction)(&run.model);
        let touch = run.touch();
        for k in 0..case.steps.len() {
            let (du, dth) = case.motion(k, -0.35);
            let r = run.step(du, dth);
            if !s.carries_moments {
                ensure(r.moment.iter().all(|x| *x == 0.0), || {
                    format!(
                        "step {k}: point-contact model returned a moment: {}",
                        show(&r)
                    )
                })?;
            }
            if run.model.bond_status(&run.state).is_bonded() {
                continue;
            }
            let fs = r.force.y.hypot(r.force.z);
            ensure(r.force.x <= 0.0, || {
                format!("step {k}: unbonded tension: {}", show(&r))
            })?;
            ensure(fs <= mu * (-r.force.x) * (1.0 + 1e-12), || {
                format!(
                    "step {k}: |Fs| = {fs:e} > μ|Fn| = {:e} (μ = {mu}): {}",
                    mu * -r.force.x,
                    show(&r)
                )
            })?;
            if run.geometry.gap > touch {
                ensure(is_zero(&r), || {
                    format!("step {k}: open unbonded contact carries {}", show(&r))
                })?;
            }
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// frame checks

/// Compares `got` with `want` relative to the running peaks; updates the peaks first.
fn frame_cmp(
    step: usize,
    got: &ContactResponse,
    want_f: &V3,
    want_m: &V3,
    peaks: &mut (f64, f64),
    tol: f64,
) -> R {
    peaks.0 = peaks.0.max(want_f.norm()).max(got.force.norm());
    peaks.1 = peaks.1.max(want_m.norm()).max(got.moment.norm());
    let (ef, em) = (dist(&got.force, want_f), dist(&got.moment, want_m));
    ensure(ef <= tol * peaks.0 && em <= tol * peaks.1, || {
        format!(
            "step {step}: force {:?} vs expected {:?} (error {ef:e}, peak {:e}); moment {:?} vs \
             expected {:?} (error {em:e}, peak {:e})",
            got.force.as_slice(),
            want_f.as_slice(),
            peaks.0,
            got.moment.as_slice(),
            want_m.as_slice(),
            peaks.1
        )
    })
}

fn frame_from(u: f64, v: f64, w: f64) -> ContactFrame {
    let z = 2.0 * u - 1.0;
    let phi = 2.0 * std::f64::consts::PI * v;
    let rho = (1.0 - z * z).max(0.0).sqrt();
    let n = V3::new(rho * phi.cos(), rho * phi.sin(), z);
    // `from_normal` picks the least-aligned axis, so the basis is orthonormal to round-off;
    // then turn the shear axes by a random angle in the plane.
    spin(
        &ContactFrame::from_normal(n),
        2.0 * std::f64::consts::PI * w,
    )
}

/// The same normal with the shear axes turned by `alpha` about it.
fn spin(f: &ContactFrame, alpha: f64) -> ContactFrame {
    let (sn, cs) = alpha.sin_cos();
    ContactFrame {
        normal: f.normal,
        t1: f.t1 * cs - f.t2 * sn,
        t2: f.t1 * sn + f.t2 * cs,
    }
}

fn objectivity_local<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let strategy = cases(&s.params, s.geometries.clone(), c.max_steps, s.can_bond);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let alpha = 2.0 * std::f64::consts::PI * case.aux[0];
        let mut a = Run::at_touch(s, case.model.clone(), case.ends);
        let mut b = Run::at_touch(s, case.model.clone(), case.ends);
        a.frame = frame_from(case.aux[1], case.aux[2], case.aux[3]);
        b.frame = spin(&a.frame, alpha);
        if case.bonded {
            a.bond()?;
            b.bond()?;
        }
        let mut peaks = (0.0, 0.0);
        for k in 0..case.steps.len() {
            let (du, dth) = case.motion(k, -0.35);
            let ra = a.step(du, dth);
            let rb = b.step(rot_yz(&du, alpha), rot_yz(&dth, alpha));
            ensure(ra.active == rb.active, || {
                format!("step {k}: active differs")
            })?;
            let (sa, sb) = (a.model.bond_status(&a.state), b.model.bond_status(&b.state));
            ensure(sa == sb, || {
                format!("step {k}: bond status {sa:?} vs {sb:?}")
            })?;
            frame_cmp(
                k,
                &rb,
                &rot_yz(&ra.force, alpha),
                &rot_yz(&ra.moment, alpha),
                &mut peaks,
                c.frame_tol,
            )
            .map_err(|e| format!("shear axes turned by α = {alpha}: {e}"))?;
        }
        let (ea, eb) = (a.model.energies(&a.state), b.model.energies(&b.state));
        let scale: f64 = ea.named().iter().map(|(_, x)| x.abs()).sum();
        let de: f64 = ea
            .named()
            .iter()
            .zip(eb.named())
            .map(|((_, x), (_, y))| (x - y).abs())
            .sum();
        ensure(de <= c.energy_tol * scale, || {
            format!("energies differ: {ea:?} vs {eb:?}")
        })
    })
}

/// The twist that makes `ContactFrame::transport` carry `frame` exactly as the rotation `q` does.
fn exact_twist(frame: &ContactFrame, q: &Rotation3<f64>) -> f64 {
    let n_new = q * frame.normal;
    let mut minimal = *frame;
    minimal.transport(n_new, 0.0);
    let target = q * frame.t1;
    let t = minimal.t1;
    t.cross(&target).dot(&n_new).atan2(t.dot(&target))
}

fn objectivity_global<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let strategy = cases(&s.params, s.geometries.clone(), c.max_steps, s.can_bond);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let mut a = Run::at_touch(s, case.model.clone(), case.ends);
        let mut b = Run::at_touch(s, case.model.clone(), case.ends);
        a.frame = frame_from(case.aux[0], case.aux[1], case.aux[2]);
        b.frame = a.frame;
        if case.bonded {
            a.bond()?;
            b.bond()?;
        }
        let mut q = Rotation3::identity();
        let mut peaks = (0.0, 0.0);
        for k in 0..case.steps.len() {
            let st = &case.steps[k];
            let w = V3::new(st[6], st[7], st[8]) * std::f64::consts::PI;
            let dq = Rotation3::new(w);
            let twist = exact_twist(&b.frame, &dq);
            b.frame.transport(dq * b.frame.normal, twist);
            q = dq * q;
            let fa = a.frame;
            let drift = dist(&b.frame.t1, &(q * fa.t1)) + dist(&b.frame.normal, &(q * fa.normal));
            ensure(drift < 1e-12, || {
                format!("step {k}: frame transport drifted by {drift:e}")
            })?;
            let (du, dth) = case.motion(k, -0.35);
            let mut du_b = b.frame.to_local(&(q * fa.to_global(&du)));
            let mut dth_b = b.frame.to_local(&(q * fa.to_global(&dth)));
            du_b.x = du.x;
            dth_b.x = dth.x;
            let ra = a.step(du, dth);
            let rb = b.step(du_b, dth_b);
            ensure(ra.active == rb.active, || {
                format!("step {k}: active differs")
            })?;
            let mut global = rb;
            global.force = b.frame.to_global(&rb.force);
            global.moment = b.frame.to_global(&rb.moment);
            let want_f = q * fa.to_global(&ra.force);
            let want_m = q * fa.to_global(&ra.moment);
            frame_cmp(k, &global, &want_f, &want_m, &mut peaks, c.frame_tol)
                .map_err(|e| format!("global components, pair rotated by {q:?}: {e}"))?;
        }
        Ok(())
    })
}

fn action_reaction<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let kinds: Vec<_> = s
        .geometries
        .iter()
        .copied()
        .filter(|k| *k != GeometryKind::BallFacet)
        .collect();
    if kinds.is_empty() {
        return (
            0,
            Outcome::Skipped("only ball–facet geometry: the facet is always end 2".into()),
        );
    }
    let strategy = cases(&s.params, kinds, c.max_steps, s.can_bond);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let swapped = match case.ends {
            ContactEnds::BallBall { r1, r2 } => ContactEnds::BallBall { r1: r2, r2: r1 },
            e => e,
        };
        let mut a = Run::at_touch(s, case.model.clone(), case.ends);
        let mut b = Run::at_touch(s, case.model.clone(), swapped);
        a.frame = frame_from(case.aux[0], case.aux[1], case.aux[2]);
        // End 1 and 2 swapped: normal reversed, shear axes at a random angle.
        let f = a.frame;
        let flipped = ContactFrame {
            normal: -f.normal,
            t1: f.t1,
            t2: -f.t2,
        };
        b.frame = spin(&flipped, 2.0 * std::f64::consts::PI * case.aux[3]);
        if case.bonded {
            a.bond()?;
            b.bond()?;
        }
        let mut peaks = (0.0, 0.0);
        for k in 0..case.steps.len() {
            let (du, dth) = case.motion(k, -0.35);
            // Run B: motion of the old end 1 relative to the old end 2.
            let mut du_b = b.frame.to_local(&-a.frame.to_global(&du));
            let mut dth_b = b.frame.to_local(&-a.frame.to_global(&dth));
            du_b.x = du.x;
            dth_b.x = dth.x;
            let ra = a.step(du, dth);
            let rb = b.step(du_b, dth_b);
            ensure(ra.active == rb.active, || {
                format!("step {k}: active differs")
            })?;
            // Body P is end 1 in A and end 2 in B: the force on it must be the same.
            let mut on_p = rb;
            on_p.force = -b.frame.to_global(&rb.force);
            on_p.moment = -b.frame.to_global(&rb.moment);
            let want_f = a.frame.to_global(&ra.force);
            let want_m = a.frame.to_global(&ra.moment);
            frame_cmp(k, &on_p, &want_f, &want_m, &mut peaks, c.frame_tol)
                .map_err(|e| format!("global force on end 1 of A vs end 2 of B: {e}"))?;
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// energies

fn energy_balance<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let strategy = cases(&s.params, s.geometries.clone(), c.max_steps, s.can_bond);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let mut run = Run::at_touch(s, case.model.clone(), case.ends);
        if case.bonded {
            run.bond()?;
            run.elastic_only = true;
        }
        let touch = run.touch();
        // Half the unbonded histories only ever close the contact (see the module docs: then
        // every trapezoidal slip increment is provably >= 0, so the running totals must be too).
        let monotone = !case.bonded && case.aux[0] < 0.5;
        let (mut work, mut scale, mut kfloor) = (0.0, 0.0, 0.0);
        let mut prev = ContactResponse::default();
        for k in 0..case.steps.len() {
            let (mut du, dth) = case.motion(k, -0.35);
            if monotone {
                du.x = -du.x.abs();
            } else if !case.bonded {
                du.x = du.x.min(touch - run.geometry.gap);
            }
            let r = run.step(du, dth);
            let du = run.last_du;
            let (fa, ma) = ((prev.force + r.force) * 0.5, (prev.moment + r.moment) * 0.5);
            work += fa.dot(&du) + ma.dot(&dth);
            scale += fa.norm() * du.norm() + ma.norm() * dth.norm();
            let ks = run.model.effective_stiffness(&run.state, &run.geometry);
            kfloor += ks.normal * du.x * du.x
                + ks.shear * (du.y * du.y + du.z * du.z)
                + ks.twist * dth.x * dth.x
                + ks.bend * (dth.y * dth.y + dth.z * dth.z);
            prev = r;
            let e = run.model.energies(&run.state);
            let stored = e.strain + e.total_dissipated();
            let tol = c.energy_tol * scale + 1e-12 * kfloor + 1e-300;
            ensure((work - stored).abs() <= tol, || {
                format!(
                    "step {k}: trapezoidal work {work:e} != strain + dissipated {stored:e} \
                     (difference {:e}, tolerance {tol:e}); energies {e:?}; last {}",
                    work - stored,
                    show(&r)
                )
            })?;
            ensure(e.strain >= 0.0, || {
                format!("step {k}: strain = {:e} < 0", e.strain)
            })?;
            if monotone || case.bonded {
                for (name, x) in e.named() {
                    ensure(x >= -tol, || {
                        format!("step {k}: {name} = {x:e} < 0 under monotone normal loading")
                    })?;
                }
            }
        }
        Ok(())
    })
}

fn dashpot_energy<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let Some(damp) = s.with_dashpots.clone() else {
        return (0, Outcome::Skipped("no with_dashpots hook".into()));
    };
    let strategy = cases(&s.params, s.geometries.clone(), c.max_steps, false);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let beta = 0.05 + 1.95 * case.aux[0];
        let damped = damp(&case.model, beta);
        damped
            .validate()
            .map_err(|e| format!("with_dashpots(β = {beta}) gave an invalid model: {e}"))?;
        let mut plain = Run::at_touch(s, case.model.clone(), case.ends);
        let mut d = Run::at_touch(s, damped, case.ends);
        for r in [&mut plain, &mut d] {
            r.dt = 10f64.powf(-6.0 + 5.0 * case.aux[1]);
            r.mass = 10f64.powf(-3.0 + 6.0 * case.aux[2]);
        }
        let (mut du, dth) = case.motion(0, 0.0);
        du.x = -case.scale * (0.2 + 0.8 * case.steps[0][0].abs());
        let mut before = 0.0;
        let mut any_force = false;
        for k in 0..case.steps.len() {
            let rp = plain.step(du, dth);
            let rd = d.step(du, dth);
            let du = d.last_du;
            ensure(du == plain.last_du, || "driver: runs diverged".into())?;
            let (fd, md) = (rd.force - rp.force, rd.moment - rp.moment);
            any_force |= fd.norm() > 0.0;
            let expected = fd.dot(&du) + md.dot(&dth);
            let e = d.model.energies(&d.state);
            let got = e.dashpot - before;
            before = e.dashpot;
            let tol = c.energy_tol
                * ((rd.force.norm() + rp.force.norm()) * du.norm()
                    + (rd.moment.norm() + rp.moment.norm()) * dth.norm())
                + 1e-300;
            ensure((got - expected).abs() <= tol, || {
                format!(
                    "step {k} (β = {beta}): dashpot energy grew by {got:e}, F_d·du = {expected:e} \
                     (tolerance {tol:e}); F_d = {:?}",
                    fd.as_slice()
                )
            })?;
            ensure(expected >= -tol, || {
                format!("step {k}: dashpot does work {expected:e} > 0")
            })?;
            let ep = plain.model.energies(&plain.state).dashpot;
            ensure(ep == 0.0, || {
                format!("step {k}: dashpot energy {ep:e} without dashpots")
            })?;
        }
        let ks = plain
            .model
            .effective_stiffness(&plain.state, &plain.geometry);
        ensure(any_force || (ks.normal == 0.0 && ks.shear == 0.0), || {
            format!("with_dashpots(β = {beta}) produced no dashpot force (stiffness {ks:?})")
        })
    })
}

// ---------------------------------------------------------------------------------------------
// save_restore

fn bits(r: &ContactResponse) -> ([u64; 6], bool, u8) {
    let mut b = [0u64; 6];
    for (k, x) in r.force.iter().chain(r.moment.iter()).enumerate() {
        b[k] = x.to_bits();
    }
    (b, r.active, r.events.0)
}

fn energy_bits(e: &Energies) -> Vec<u64> {
    e.named().iter().map(|(_, x)| x.to_bits()).collect()
}

fn save_restore<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let strategy = cases(&s.params, s.geometries.clone(), c.max_steps, s.can_bond);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let n = case.steps.len();
        let split = ((case.aux[0] * (n + 1) as f64) as usize).min(n);
        let fresh = || -> Result<Run<'_, M>, String> {
            let mut r = Run::at_touch(s, case.model.clone(), case.ends);
            if case.bonded {
                r.bond()?;
            }
            Ok(r)
        };
        let mut whole = fresh()?;
        let reference: Vec<_> = (0..n)
            .map(|k| {
                let (du, dth) = case.motion(k, -0.35);
                whole.step(du, dth)
            })
            .collect();
        let mut first = fresh()?;
        for k in 0..split {
            let (du, dth) = case.motion(k, -0.35);
            first.step(du, dth);
        }
        let saved = (first.model.clone(), first.state.clone());
        let bytes = postcard::to_allocvec(&saved).map_err(|e| format!("postcard: {e}"))?;
        let from_postcard: (M, M::State) =
            postcard::from_bytes(&bytes).map_err(|e| format!("postcard restore: {e}"))?;
        let text = serde_json::to_string(&saved).map_err(|e| format!("serde_json: {e}"))?;
        let from_json: (M, M::State) =
            serde_json::from_str(&text).map_err(|e| format!("serde_json restore: {e}"))?;
        ensure(from_postcard == saved, || {
            "postcard round trip changed (model, state)".into()
        })?;
        ensure(from_json == saved, || {
            format!("serde_json round trip changed (model, state): {text}")
        })?;
        let again = postcard::to_allocvec(&from_postcard).map_err(|e| e.to_string())?;
        ensure(again == bytes, || {
            "postcard bytes differ after a round trip".into()
        })?;
        let again = serde_json::to_string(&from_json).map_err(|e| e.to_string())?;
        ensure(again == text, || {
            format!("serde_json text differs after a round trip: {again}")
        })?;
        let final_bytes = postcard::to_allocvec(&whole.state).map_err(|e| e.to_string())?;
        for (label, (model, state)) in [("postcard", from_postcard), ("serde_json", from_json)] {
            let mut cont = Run::at_touch(s, model, case.ends);
            cont.state = state;
            cont.geometry = first.geometry;
            cont.frame = first.frame;
            if split > 0 {
                let cr = cont.model.current_response(&cont.state);
                let last = &reference[split - 1];
                ensure(bits(&cr).0 == bits(last).0, || {
                    format!(
                        "{label}: current_response after restore {} != last response {}",
                        show(&cr),
                        show(last)
                    )
                })?;
            }
            for (k, want) in reference.iter().enumerate().skip(split) {
                let (du, dth) = case.motion(k, -0.35);
                let got = cont.step(du, dth);
                ensure(bits(&got) == bits(want), || {
                    format!(
                        "{label} restore at step {split}: step {k} gave {} ({:?}), uninterrupted {} ({:?})",
                        show(&got),
                        got.events,
                        show(want),
                        want.events
                    )
                })?;
            }
            let (eg, ew) = (
                cont.model.energies(&cont.state),
                whole.model.energies(&whole.state),
            );
            ensure(energy_bits(&eg) == energy_bits(&ew), || {
                format!("{label}: final energies {eg:?} != uninterrupted {ew:?}")
            })?;
            let b = postcard::to_allocvec(&cont.state).map_err(|e| e.to_string())?;
            ensure(b == final_bytes, || {
                format!("{label}: final state differs from uninterrupted")
            })?;
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// extreme_inputs

/// Draws for `extreme_inputs`: the case plus timestep, mass and force-scale uniforms.
#[derive(Debug, Clone)]
struct Extreme<M> {
    case: Case<M>,
    dt: f64,
    mass: f64,
    force_exp: f64,
    elastic_only: bool,
}

fn extreme_inputs<M: ContactModel>(s: &Subject<M>, c: &SuiteConfig, i: u8) -> (u32, Outcome) {
    let params = s.extreme_params.clone().unwrap_or_else(|| s.params.clone());
    let kinds = s.geometries.clone();
    let strategy = (
        cases(&params, kinds.clone(), c.max_steps, s.can_bond),
        0..kinds.len(),
        prop::array::uniform2(0.0..1.0f64),
        0.0..1.0f64,
        0.0..1.0f64,
        0.0..1.0f64,
        any::<bool>(),
    )
        .prop_map(move |(mut case, k, g, t, m, f, el)| {
            case.ends = kinds[k].ends(g[0], g[1], 1e3, 9.0);
            Extreme {
                case,
                dt: 10f64.powf(-12.0 * t),
                mass: 10f64.powf(-6.0 + 12.0 * m),
                force_exp: f,
                elastic_only: el,
            }
        });
    run_cases(c, i, strategy, |x: &Extreme<M>| {
        let case = &x.case;
        let guarded = |what: &str, f: &mut dyn FnMut() -> R| -> R {
            catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                format!("{what} panicked: {msg}")
            })?
        };
        let mut run = Run::at_touch(s, case.model.clone(), case.ends);
        run.dt = x.dt;
        run.mass = x.mass;
        run.elastic_only = x.elastic_only;
        if case.bonded {
            guarded("bond", &mut || run.bond())?;
        }
        let ks = run.model.effective_stiffness(&run.state, &run.geometry);
        let r = case.ends.min_radius();
        let k = ks.normal.max(ks.shear);
        let kr = ks.twist.max(ks.bend);
        // Force scale: from 1e-20 N up to where the strain energy F²/k reaches ~1e250 J.
        let top = if k > 0.0 && k.is_finite() {
            0.5 * (250.0 + k.log10())
        } else {
            0.0
        };
        let top = top.min(200.0);
        let force = 10f64.powf(-20.0 + (top + 20.0) * x.force_exp);
        let du_scale = if k > 0.0 && k.is_finite() {
            force / k
        } else {
            1e-3 * r
        };
        let dth_scale = if kr > 0.0 && kr.is_finite() {
            (force * r / kr).min(1.0)
        } else {
            1e-3
        };
        for step in 0..case.steps.len() {
            let st = &case.steps[step];
            let du = V3::new(st[0] - 0.2, st[1], st[2]) * du_scale;
            let dth = V3::new(st[3], st[4], st[5]) * dth_scale;
            guarded(&format!("step {step}"), &mut || {
                let out = run.step(du, dth);
                ensure(all_finite(&out.force) && all_finite(&out.moment), || {
                    format!("step {step}: non-finite response {}", show(&out))
                })?;
                let e = run.model.energies(&run.state);
                ensure(energies_finite(&e), || {
                    format!("step {step}: non-finite energies {e:?}")
                })?;
                let k = run.model.effective_stiffness(&run.state, &run.geometry);
                let kv = [k.normal, k.shear, k.twist, k.bend];
                ensure(kv.iter().all(|x| x.is_finite() && *x >= 0.0), || {
                    format!("step {step}: effective stiffness {k:?}")
                })?;
                let cr = run.model.current_response(&run.state);
                ensure(all_finite(&cr.force) && all_finite(&cr.moment), || {
                    format!("step {step}: non-finite current_response {}", show(&cr))
                })?;
                let _ = run.model.is_active(&run.state, &run.geometry);
                let _ = run.model.bond_status(&run.state);
                if let Some(a) = run.model.area(&run.geometry) {
                    ensure(a.is_finite() && a >= 0.0, || {
                        format!("step {step}: area {a}")
                    })?;
                }
                Ok(())
            })?;
        }
        Ok(())
    })
}

/// `declared_requirements`: a law that declares it does not read an input gives the same bits
/// with that input poisoned (NaN), a law that declares no moments returns exactly zero
/// moments, and `StepInput::energies = false` changes no response and no effective stiffness.
/// Half the cases switch dashpots on (when the subject has the hook), since a dashpot adds the
/// inertial mass to what the law reads.
fn declared_requirements<M: ContactModel>(
    s: &Subject<M>,
    c: &SuiteConfig,
    i: u8,
) -> (u32, Outcome) {
    let strategy = cases(&s.params, s.geometries.clone(), c.max_steps, s.can_bond);
    let damp = s.with_dashpots.clone();
    run_cases(c, i, strategy, |case: &Case<M>| {
        let model = match &damp {
            Some(d) if case.aux[1] < 0.5 => d(&case.model, 0.05 + 0.9 * case.aux[2]),
            _ => case.model.clone(),
        };
        let req: Requirements = model.requirements();
        let fresh = || -> Result<Run<'_, M>, String> {
            let mut r = Run::at_touch(s, model.clone(), case.ends);
            if case.bonded {
                r.bond()?;
            }
            Ok(r)
        };
        let (mut full, mut lean) = (fresh()?, fresh()?);
        for r in [&mut full, &mut lean] {
            r.mass = 10f64.powf(-3.0 + 6.0 * case.aux[0]);
        }
        let nan = V3::repeat(f64::NAN);
        for k in 0..case.steps.len() {
            let (du, dth) = case.motion(k, -0.35);
            let want = full.step(du, dth);
            let mut input = lean.input(du, if req.rotation { dth } else { nan });
            if !req.inertial_mass {
                input.inertial_mass = f64::NAN;
            }
            input.energies = false;
            let ctx = (s.context)(&lean.frame, &input);
            let got = lean.model.step(&mut lean.state, &input, &ctx);
            lean.last = got;
            ensure(bits(&got) == bits(&want), || {
                format!(
                    "step {k}: declared {:?}; with the undeclared inputs NaN and energies off the \
                     law gave {} ({:?}), with every input {} ({:?})",
                    req.names(),
                    show(&got),
                    got.events,
                    show(&want),
                    want.events
                )
            })?;
            ensure(req.moments || want.moment.iter().all(|m| *m == 0.0), || {
                format!(
                    "step {k}: declares no moments but returned moment {:?}",
                    want.moment.as_slice()
                )
            })?;
            let (kf, kl) = (
                full.model.effective_stiffness(&full.state, &full.geometry),
                lean.model.effective_stiffness(&lean.state, &lean.geometry),
            );
            ensure(format!("{kf:?}") == format!("{kl:?}"), || {
                format!("step {k}: effective stiffness {kl:?} with energies off, {kf:?} with")
            })?;
        }
        Ok(())
    })
}

/// `subject_matches_model`: the subject's switches agree with what the model does, so that no
/// property is weakened or skipped without anyone noticing. A subject that says
/// `.with_moments()` for a model whose [`ContactModel::requirements`] declare no moments would
/// waive the zero-moment check; a model that bonds (`Method::Bond` succeeds at the touch gap)
/// under a subject without `.bonding(..)` never gets its bonded histories checked. Any area the
/// model reports, with or without `.with_area()`, must be finite and positive.
fn subject_matches_model<M: ContactModel>(
    s: &Subject<M>,
    c: &SuiteConfig,
    i: u8,
) -> (u32, Outcome) {
    let strategy = cases(&s.params, s.geometries.clone(), 1, false);
    run_cases(c, i, strategy, |case: &Case<M>| {
        let req = case.model.requirements();
        ensure(!s.carries_moments || req.moments, || {
            "the subject says .with_moments() but the model's requirements() declare no \
             moments: declare them, or drop the switch so the suite checks they are zero"
                .into()
        })?;
        let mut r = Run::at_touch(s, case.model.clone(), case.ends);
        // `.with_area()` promises an area on every contact; a model that reports one only for
        // some parameter sets (linear's `user_area`) still gets each area it reports checked.
        if let Some(area) = r.model.area(&r.geometry) {
            ensure(area.is_finite() && area > 0.0, || {
                format!("the model reports an area of {area:e} m² (must be finite and > 0)")
            })?;
        }
        if !s.can_bond {
            let method = Method::Bond {
                gap: contact_api::GapInterval::up_to(r.geometry.gap.max(r.touch())),
            };
            let bonded = r
                .model
                .apply_method(&mut r.state, &r.geometry, &method)
                .is_ok()
                && r.model.bond_status(&r.state).is_bonded();
            ensure(!bonded, || {
                "Method::Bond bonds this model but the subject lacks .bonding(..): its bonded \
                 histories would never be checked"
                    .into()
            })?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse() {
        assert_eq!(
            parse_range("[0, inf)"),
            Some((0.0, true, f64::INFINITY, false))
        );
        assert_eq!(
            parse_range("(-inf, inf)"),
            Some((f64::NEG_INFINITY, false, f64::INFINITY, false))
        );
        assert_eq!(
            parse_range("an integer in [0, 3]"),
            Some((0.0, true, 3.0, true))
        );
        assert_eq!(parse_range("(0, 1]"), Some((0.0, false, 1.0, true)));
        assert_eq!(parse_range("{0, 1}"), None);
        assert_eq!(parse_range("any"), None);
    }

    #[test]
    fn invalid_values_follow_the_range() {
        let v = invalid_values(&PropertyValue::Scalar(1.0), "[0, inf)");
        let xs: Vec<f64> = v.iter().filter_map(|p| p.as_scalar()).collect();
        assert!(xs[0].is_nan());
        assert_eq!(&xs[1..], &[-1.0, f64::INFINITY]);
        let v = invalid_values(&PropertyValue::Scalar(1.0), "[0, inf]");
        assert_eq!(v.len(), 2);
    }

    #[test]
    fn exact_twist_reproduces_the_rotation() {
        let f = frame_from(0.3, 0.7, 0.1);
        let q = Rotation3::new(V3::new(0.4, -2.0, 1.1));
        let mut g = f;
        g.transport(q * f.normal, exact_twist(&f, &q));
        assert!(dist(&g.t1, &(q * f.t1)) < 1e-14);
        assert!(dist(&g.t2, &(q * f.t2)) < 1e-14);
    }
}
