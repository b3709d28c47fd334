//! `sn-tension`: docs/protocols.md §2.1, step for step.
//!
//! Three bonded spring-network contacts (kn = 1e11 Pa/m, κ = 1, A = 0.25 m², σt = 1e6 Pa,
//! cohesion 1e100): `brittle` (no softening), `tendc` (linear softening over sn_tendc = 1e-5 m)
//! and `table` (sn_tentab rows (0.64, 2e-6), (0.36, 4e-6), (0.16, 6e-6), (0.04, 8e-6) with
//! sn_tendc = 1e-5). Motion: 1000 steps opening at 1e-4 m/s, 200 closing, 2500 opening, dt =
//! 1.5e-4 s; recorded every 10 steps into one wide CSV (`normal_stress_<contact>` against
//! `normal_displacement`) and one SVG with the three curves.
//!
//! Checks (evaluated on a second run recorded at every step), with δ the opening, δ_p = σt/kn:
//! the whole curve against the closed form `σ = kn·δ` before the peak, then
//! `σ = m(δ_max − δ_p)·σt − kn·(δ_max − δ)` (envelope while loading, bond-stiffness line while
//! closing and reopening), 0 once `m = 0` (brittle: once past δ_p); the peak σt; the breaking
//! opening δ_p + sn_tendc; zero stress after breakage; the reloading line meeting the envelope
//! where it left it; the closing slope kn; the table's rows; the fracture energy of the linear
//! contact `A·σt·(δ_p + sn_tendc)/2`; and the energy balance.

use super::sn_deck::{self, DeckContact, RECORD_EVERY, max_of, multiplier};
use super::{Prepared, ProtocolOutput};
use crate::driver::ContactHistory;
use crate::error::HarnessError;
use crate::motion::Segment;
use crate::report::plot::PlotSpec;
use crate::verify::Check;
use contact_api::{ContactModel, PropertyValue};

/// Opening speed (m/s) and step counts of the deck.
const SPEED: f64 = 1e-4;
const OPEN: u64 = 1000;
const CLOSE: u64 = 200;
const REOPEN: u64 = 2500;

fn contacts() -> Vec<DeckContact> {
    vec![
        DeckContact {
            label: "brittle",
            properties: vec![],
        },
        DeckContact {
            label: "tendc",
            properties: vec![("sn_tendc", PropertyValue::Scalar(1e-5))],
        },
        DeckContact {
            label: "table",
            properties: vec![
                ("sn_tentab", sn_deck::table()),
                ("sn_tendc", PropertyValue::Scalar(1e-5)),
            ],
        },
    ]
}

/// Runs the deck on a prepared model.
pub fn run<M: ContactModel>(p: &Prepared<M>) -> Result<ProtocolOutput, HarnessError> {
    let contacts = contacts();
    let common = [("sn_coh", PropertyValue::Scalar(1e100))];
    let models = sn_deck::models(p, &common, &contacts)?;
    let motion = [
        Segment::open(OPEN, SPEED),
        Segment::close(CLOSE, SPEED),
        Segment::open(REOPEN, SPEED),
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
            "sn-tension (docs/protocols.md §2.1): normal stress vs opening",
            "normal_displacement",
            "normal_stress",
        ),
        wide: Some(("normal_displacement".into(), "normal_stress".into())),
        long_csv: false,
    })
}

fn stress(r: &crate::record::Record) -> f64 {
    r.normal_stress().unwrap_or(f64::NAN)
}

fn contact_checks<M: ContactModel>(
    p: &Prepared<M>,
    m: &M,
    h: &ContactHistory,
) -> Result<Vec<Check>, HarnessError> {
    let l = &h.label;
    let ten = sn_deck::scalar(p, m, "sn_ten")?;
    let kn = sn_deck::scalar(p, m, "kn")?;
    let tendc = sn_deck::scalar(p, m, "sn_tendc")?;
    let rows = sn_deck::rows(p, m, "sn_tentab")?;
    let area = h.records[0]
        .area
        .ok_or_else(|| HarnessError::Empty(format!("{l}: the model reports no area")))?;
    let dp = ten / kn;
    let du = SPEED * p.defaults.dt;
    let brittle = rows.is_empty() && tendc == 0.0;
    let closed = |delta: f64, delta_max: f64| {
        if delta_max <= dp {
            return kn * delta;
        }
        let mult = if brittle {
            0.0
        } else {
            multiplier(&rows, tendc, delta_max - dp)
        };
        if mult <= 0.0 {
            0.0
        } else {
            mult * ten - kn * (delta_max - delta)
        }
    };
    let mut delta_max = f64::NEG_INFINITY;
    let curve_dev = max_of(h.records.iter().map(|r| {
        delta_max = delta_max.max(r.normal_displacement);
        (stress(r) - closed(r.normal_displacement, delta_max)).abs()
    }));
    let mut out = vec![Check::scaled(
        format!("{l}: max |sigma - closed form| over every step (Pa, rel. sigma_t)"),
        0.0,
        curve_dev,
        ten,
        1e-9,
    )];
    let peak = h.peaks.tension.and_then(|e| e.stress).unwrap_or(0.0);
    out.push(Check::scaled(
        format!("{l}: peak sigma = sigma_t, within one step kn*v*dt (Pa)"),
        ten,
        peak,
        ten,
        kn * du / ten,
    ));
    // Where m first reaches 0 (brittle: at the peak), and whether the deck gets there.
    let zero_at = if brittle {
        Some(0.0)
    } else if tendc > 0.0 {
        Some(tendc)
    } else {
        rows.iter().find(|r| r[0] <= 0.0).map(|r| r[1])
    };
    let reach = (OPEN - CLOSE + REOPEN) as f64 * du;
    let broke = h.peaks.breakage;
    match zero_at.map(|z| dp + z).filter(|b| *b <= reach) {
        Some(break_at) => {
            out.push(Check::scaled(
                format!("{l}: breaks at opening sigma_t/kn + sn_tendc, within one step (m)"),
                break_at,
                broke.map_or(f64::NAN, |b| b.normal_displacement),
                break_at,
                du / break_at,
            ));
            let after = broke.map_or(f64::NAN, |b| {
                max_of(
                    h.records
                        .iter()
                        .filter(|r| r.step >= b.step)
                        .map(|r| stress(r).abs()),
                )
            });
            out.push(Check::scaled(
                format!("{l}: |sigma| after breakage = 0 (Pa, rel. sigma_t)"),
                0.0,
                after,
                ten,
                0.0,
            ));
        }
        None => out.push(Check::scaled(
            format!("{l}: m > 0 over the deck: the bond does not break (1 = broke)"),
            0.0,
            if broke.is_some() { 1.0 } else { 0.0 },
            1.0,
            0.0,
        )),
    }
    if !brittle {
        let at = |step: u64| h.records.iter().find(|r| r.step == step);
        let (left, closed_end, back) = (at(OPEN), at(OPEN + CLOSE), at(OPEN + 2 * CLOSE));
        if let (Some(a), Some(b), Some(c)) = (left, closed_end, back) {
            out.push(Check::relative(
                format!("{l}: reloading meets the envelope where it left it (Pa)"),
                stress(a),
                stress(c),
                1e-9,
            ));
            out.push(Check::relative(
                format!("{l}: closing slope = kn (Pa/m)"),
                kn,
                (stress(a) - stress(b)) / (a.normal_displacement - b.normal_displacement),
                1e-9,
            ));
        }
        for row in &rows {
            if let Some(r) = h
                .records
                .iter()
                .find(|r| (r.normal_displacement - dp - row[1]).abs() < 1e-13)
            {
                out.push(Check::scaled(
                    format!(
                        "{l}: sigma at {:.0e} m past the peak = {} sigma_t (Pa)",
                        row[1], row[0]
                    ),
                    row[0] * ten,
                    stress(r),
                    ten,
                    1e-9,
                ));
            }
        }
        if rows.is_empty() && zero_at.is_some_and(|z| dp + z <= reach) {
            let last = h.records.last().expect("records");
            let gf = area * ten * (dp + tendc) / 2.0;
            out.push(Check::relative(
                format!("{l}: dissipated = A*sigma_t*(sigma_t/kn + sn_tendc)/2 (J)"),
                gf,
                last.energies.total_dissipated(),
                1e-3,
            ));
        }
    }
    let last = h.records.last().expect("records");
    out.push(crate::verify::energy_balance(l, last));
    Ok(out)
}
