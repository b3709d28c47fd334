//! Shared parts of the spring-network decks `sn-tension` and `sn-shear` (docs/protocols.md §2):
//! per-contact parameter sets, the every-step check run, and closed-form helpers.

use super::Prepared;
use crate::driver::{ContactHistory, ContactSetup, DriverConfig, run as drive};
use crate::error::HarnessError;
use crate::motion::Segment;
use contact_api::{ContactModel, PropertyValue};

/// Steps between CSV records, as in the seed's decks.
pub const RECORD_EVERY: u64 = 10;

/// The softening / weakening table of both decks, rows `[multiplier, distance (m)]`.
pub const TABLE: [[f64; 2]; 4] = [[0.64, 2e-6], [0.36, 4e-6], [0.16, 6e-6], [0.04, 8e-6]];

/// One contact of a deck: its label and the properties that make it differ.
pub struct DeckContact {
    /// Label (CSV column suffix, plot legend).
    pub label: &'static str,
    /// Properties set on top of the deck's common ones.
    pub properties: Vec<(&'static str, PropertyValue)>,
}

/// The table as a property value.
pub fn table() -> PropertyValue {
    PropertyValue::Table(TABLE.to_vec())
}

/// Builds each contact's parameters: the prepared model (defaults + overrides), then the deck's
/// common and per-contact properties, then the user's overrides again (so `--set` wins).
pub fn models<M: ContactModel>(
    p: &Prepared<M>,
    common: &[(&'static str, PropertyValue)],
    contacts: &[DeckContact],
) -> Result<Vec<M>, HarnessError> {
    contacts
        .iter()
        .map(|c| {
            let mut m = p.model.clone();
            let context = format!("protocol `{}`, contact `{}`", p.protocol, c.label);
            for (name, value) in common.iter().chain(&c.properties) {
                m.set_property(name, value)
                    .map_err(|e| HarnessError::model(&context, e))?;
            }
            for (name, value) in &p.overrides {
                m.set_property(name, value)
                    .map_err(|e| HarnessError::model(&format!("--set {name}={value}"), e))?;
            }
            m.validate().map_err(|e| HarnessError::model(&context, e))?;
            Ok(m)
        })
        .collect()
}

/// Runs every contact bonded with the same motion, recording every `record_every` steps.
pub fn run_deck<M: ContactModel>(
    p: &Prepared<M>,
    models: &[M],
    contacts: &[DeckContact],
    motion: &[Segment],
    record_every: u64,
) -> Result<Vec<ContactHistory>, HarnessError> {
    if !p.bondable {
        return Err(HarnessError::invalid(
            format!("protocol `{}`", p.protocol),
            M::NAME,
            "a model that bonds (the decks start bonded)",
        ));
    }
    let setups = models
        .iter()
        .zip(contacts)
        .map(|(m, c)| {
            ContactSetup::new(c.label, m.clone(), p.defaults.geometry)
                .with_methods([super::BOND_AT_CONTACT])
                .with_motion(motion.iter().copied())
        })
        .collect();
    let config = DriverConfig {
        dt: p.defaults.dt,
        inertial_mass: p.defaults.inertial_mass,
        record_every,
        ..DriverConfig::default()
    };
    Ok(drive(&config, setups)?.histories())
}

/// A scalar property of one deck model (for the closed forms).
pub fn scalar<M: ContactModel>(p: &Prepared<M>, m: &M, name: &str) -> Result<f64, HarnessError> {
    let v = m
        .property(&M::State::default(), &p.defaults.geometry, name)
        .map_err(|e| HarnessError::model(&format!("protocol `{}`", p.protocol), e))?;
    v.as_scalar()
        .ok_or_else(|| HarnessError::invalid(format!("property {name}"), v, "a scalar"))
}

/// The rows of a table property of one deck model.
pub fn rows<M: ContactModel>(
    p: &Prepared<M>,
    m: &M,
    name: &str,
) -> Result<Vec<[f64; 2]>, HarnessError> {
    match m
        .property(&M::State::default(), &p.defaults.geometry, name)
        .map_err(|e| HarnessError::model(&format!("protocol `{}`", p.protocol), e))?
    {
        PropertyValue::Table(rows) => Ok(rows),
        v => Err(HarnessError::invalid(
            format!("property {name}"),
            v,
            "a table",
        )),
    }
}

/// Piecewise-linear multiplier through `(0, 1)`, the rows `[m, d]` and `(end, 0)` when
/// `end > 0`, holding the last value beyond: written out here independently of the model's
/// implementation, for the closed-form expectations.
pub fn multiplier(rows: &[[f64; 2]], end: f64, d: f64) -> f64 {
    let mut pts = vec![(0.0, 1.0)];
    pts.extend(rows.iter().map(|r| (r[1], r[0])));
    if end > 0.0 {
        pts.push((end, 0.0));
    }
    if d < 0.0 {
        return 1.0;
    }
    let mut m = 1.0;
    for w in pts.windows(2) {
        let ((d0, m0), (d1, m1)) = (w[0], w[1]);
        if d1 <= d0 {
            if d >= d1 {
                m = m1;
            }
            continue;
        }
        if d <= d1 {
            return m0 + (m1 - m0) * (d - d0) / (d1 - d0);
        }
        m = m1;
    }
    m
}

/// Largest of a list of deviations (0 for none).
pub fn max_of(it: impl Iterator<Item = f64>) -> f64 {
    it.fold(0.0, f64::max)
}
