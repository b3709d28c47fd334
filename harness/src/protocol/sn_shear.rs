//! `sn-shear`: docs/protocols.md §2.2, step for step (slide – hold – slide).
//!
//! Six bonded spring-network contacts (kn = ks = 1e11 Pa/m, A = 0.25 m², bond friction angle
//! 15°, residual friction tan 10°) under a normal stress of −1e6 Pa, applied by feedback over
//! 100 steps and then held by fixing the normal motion: `c1` nothing more (breaks at the peak),
//! `c2` linear slip weakening sn_cohdc = 1e-5 m, `c3` as c2 with healing, `c4` as c3 with the
//! cohesion table (0.64, 2e-6), (0.36, 4e-6), (0.16, 6e-6), (0.04, 8e-6), `c5` as c4 with
//! cohesion 1e5 Pa, `c6` as c5 with residual cohesion 5e4 Pa. Motion: 2000 steps sliding at
//! 1e-4 m/s, 200 held, 2000 sliding, dt = 1.5e-4 s; recorded every 10 steps into one wide CSV
//! (`shear_stress_<contact>` against `shear_displacement`) and one SVG.
//!
//! Closed form (checked on a second run recorded at every step): `S_peak = c + |σn|·tan φ`,
//! `S_res = c_res + |σn|·μ`, `S(s) = S_res + m(s)·(S_peak − S_res)`; from a reference
//! `(u₀, τ₀, s₀)` the trial is `τ₀ + ks·(u − u₀)`, elastic below `S(s₀)`, otherwise `τ` solves
//! `τ = S(s₀ + (trial − τ)/ks)` (bisection on an independent evaluation of the table). Healing
//! moves the reference to the end of the hold with `s₀ = 0`.

use super::sn_deck::{self, DeckContact, RECORD_EVERY, max_of, multiplier};
use super::{Prepared, ProtocolOutput};
use crate::driver::ContactHistory;
use crate::error::HarnessError;
use crate::motion::Segment;
use crate::record::Record;
use crate::report::plot::PlotSpec;
use crate::verify::Check;
use contact_api::{ContactModel, PropertyValue};

const SPEED: f64 = 1e-4;
const NORMAL_STRESS: f64 = -1e6;
const LOAD: u64 = 100;
const SLIDE: u64 = 2000;
const HOLD: u64 = 200;

fn contacts() -> Vec<DeckContact> {
    let s = PropertyValue::Scalar;
    let mut out = Vec::new();
    let labels = ["c1", "c2", "c3", "c4", "c5", "c6"];
    for (i, label) in labels.into_iter().enumerate() {
        let n = i + 1;
        let mut properties = vec![
            ("sn_coh", s(if n >= 5 { 1e5 } else { 0.0 })),
            ("sn_cohres", s(if n >= 6 { 5e4 } else { 0.0 })),
        ];
        if n >= 2 {
            properties.push(("sn_cohdc", s(1e-5)));
        }
        if n >= 3 {
            properties.push(("sn_heal", s(1.0)));
        }
        if n >= 4 {
            properties.push(("sn_cohtab", sn_deck::table()));
        }
        out.push(DeckContact { label, properties });
    }
    out
}

/// Runs the deck on a prepared model.
pub fn run<M: ContactModel>(p: &Prepared<M>) -> Result<ProtocolOutput, HarnessError> {
    let contacts = contacts();
    let models = sn_deck::models(p, &[], &contacts)?;
    let slide = Segment::slide(SLIDE, SPEED, [1.0, 0.0]);
    let motion = [
        Segment::normal_stress(LOAD, NORMAL_STRESS),
        slide,
        Segment::hold(HOLD),
        slide,
    ];
    let histories = sn_deck::run_deck(p, &models, &contacts, &motion, RECORD_EVERY)?;
    let every = sn_deck::run_deck(p, &models, &contacts, &motion, 1)?;
    let mut checks = Vec::new();
    for (m, h) in models.iter().zip(&every) {
        checks.extend(contact_checks(p, m, h)?);
    }
    Ok(ProtocolOutput {
        histories,
        checks,
        plot: PlotSpec::new(
            "sn-shear (docs/protocols.md §2.2): shear stress vs shear displacement",
            "shear_displacement",
            "shear_stress",
        ),
        wide: Some(("shear_displacement".into(), "shear_stress".into())),
        long_csv: false,
    })
}

/// Shear law of one contact, for the closed form.
struct Law {
    peak: f64,
    residual: f64,
    ks: f64,
    rows: Vec<[f64; 2]>,
    dc: f64,
}

impl Law {
    fn strength(&self, s: f64) -> f64 {
        let m = if self.rows.is_empty() && self.dc == 0.0 {
            0.0
        } else {
            multiplier(&self.rows, self.dc, s)
        };
        self.residual + m * (self.peak - self.residual)
    }

    /// `(τ, s)` at displacement `u` from the reference `(u0, τ0, s0)`.
    fn at(&self, u0: f64, tau0: f64, s0: f64, u: f64) -> (f64, f64) {
        let trial = tau0 + self.ks * (u - u0);
        if trial <= self.strength(s0) {
            return (trial, s0);
        }
        let (mut lo, mut hi) = (self.residual.min(self.peak) - 1.0, trial);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid - self.strength(s0 + (trial - mid) / self.ks) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let tau = 0.5 * (lo + hi);
        (tau, s0 + (trial - tau) / self.ks)
    }
}

fn tau(r: &Record) -> f64 {
    r.shear_stress().unwrap_or(f64::NAN)
}

fn contact_checks<M: ContactModel>(
    p: &Prepared<M>,
    m: &M,
    h: &ContactHistory,
) -> Result<Vec<Check>, HarnessError> {
    let l = &h.label;
    let get = |n: &str| sn_deck::scalar(p, m, n);
    let phi = get("sn_fa")?.to_radians().tan();
    let fric = get("fric")?;
    let mu = if fric > 0.0 { fric } else { phi };
    let sn = NORMAL_STRESS.abs();
    let law = Law {
        peak: get("sn_coh")? + sn * phi,
        residual: get("sn_cohres")? + sn * mu,
        ks: get("ks")?,
        rows: sn_deck::rows(p, m, "sn_cohtab")?,
        dc: get("sn_cohdc")?,
    };
    let heal = get("sn_heal")? == 1.0;
    let brittle = law.rows.is_empty() && law.dc == 0.0 && get("sn_cohres")? == 0.0;
    let du = SPEED * p.defaults.dt;
    let slide1 = LOAD + 1..=LOAD + SLIDE;
    let slide2 = LOAD + SLIDE + HOLD + 1..=LOAD + 2 * SLIDE + HOLD;
    let broke = h.peaks.breakage;
    let bonded_at = |r: &Record| broke.is_none_or(|b| r.step < b.step);

    let mut out = Vec::new();
    let held = max_of(
        h.records
            .iter()
            .filter(|r| r.step >= LOAD && bonded_at(r))
            .map(|r| (r.normal_stress().unwrap_or(f64::NAN) - NORMAL_STRESS).abs()),
    );
    out.push(Check::scaled(
        format!("{l}: normal stress held at -1e6 while bonded (Pa)"),
        0.0,
        held,
        sn,
        1e-9,
    ));
    let max_in = |range: &std::ops::RangeInclusive<u64>| {
        max_of(
            h.records
                .iter()
                .filter(|r| range.contains(&r.step))
                .map(tau),
        )
    };
    out.push(Check::scaled(
        format!("{l}: peak = c + |sn|*tan(15 deg), within one step ks*v*dt (Pa)"),
        law.peak,
        max_in(&slide1),
        law.peak,
        law.ks * du / law.peak,
    ));
    if brittle {
        let after = broke.map_or(f64::NAN, |b| {
            max_of(h.records.iter().filter(|r| r.step >= b.step).map(tau))
        });
        out.push(Check::scaled(
            format!("{l}: shear stress after breakage = 0 (Pa)"),
            0.0,
            after,
            law.peak,
            0.0,
        ));
    } else {
        // Closed form along the whole history.
        let (mut u0, mut tau0, mut s0) = (0.0, 0.0, 0.0);
        let (mut last_tau, mut last_s) = (0.0, 0.0);
        let mut dev = 0.0f64;
        for r in h.records.iter().filter(|r| r.step > LOAD) {
            let u = r.shear_displacement_magnitude();
            if r.step == LOAD + SLIDE + 1 && heal {
                // First step of the hold: healing resets the slip.
                (u0, tau0, s0) = (u, last_tau, 0.0);
            }
            let (t, s) = law.at(u0, tau0, s0, u);
            (last_tau, last_s) = (t, s);
            dev = dev.max((tau(r) - t).abs());
        }
        let _ = last_s;
        out.push(Check::scaled(
            format!("{l}: max |tau - closed form| over every step (Pa, rel. S_peak)"),
            0.0,
            dev,
            law.peak,
            1e-9,
        ));
        let end1 = h
            .records
            .iter()
            .find(|r| r.step == LOAD + SLIDE)
            .map_or(f64::NAN, tau);
        out.push(Check::relative(
            format!("{l}: end of slide 1 on the residual c_res + |sn|*tan(10 deg) (Pa)"),
            law.residual,
            end1,
            1e-9,
        ));
        if heal {
            out.push(Check::scaled(
                format!("{l}: healed: slide 2 restarts at the peak, within one step (Pa)"),
                law.peak,
                max_in(&slide2),
                law.peak,
                law.ks * du / law.peak,
            ));
        } else {
            out.push(Check::relative(
                format!("{l}: not healed: slide 2 stays on the residual (Pa)"),
                law.residual,
                max_in(&slide2),
                1e-9,
            ));
        }
    }
    let last = h.records.last().expect("records");
    out.push(crate::verify::energy_balance(l, last));
    Ok(out)
}
