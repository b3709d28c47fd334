//! Named protocols: a protocol builds contact setups for any model, runs them, writes
//! `DIR/<name>.csv` and `DIR/<name>.svg`, and returns a [`ProtocolReport`].
//!
//! Adding a protocol: write one small file with a `run::<M>(&Prepared<M>)` function returning a
//! [`ProtocolOutput`], then add one row to [`PROTOCOLS`] and one arm to [`run_protocol`].

pub mod defaults;
pub mod file;
pub mod pull;
pub mod shear;
pub mod sn_deck;
pub mod sn_shear;
pub mod sn_tension;
pub mod softbond;

use crate::driver::ContactHistory;
use crate::error::HarnessError;
use crate::report::plot::PlotSpec;
use crate::report::{self, summary};
use crate::verify::{self, Check};
use contact_api::{ContactError, ContactModel, GapInterval, Method, PropertyValue};
use defaults::{ModelDefaults, model_defaults};
use std::path::{Path, PathBuf};

/// The registered protocols: (name, one-line description).
pub const PROTOCOLS: &[(&str, &str)] = &[
    (
        "pull",
        "normal loading of one ball-ball contact: bonded models are opened from gap 0 until the \
         bond breaks; unbonded models are closed to an overlap, then opened through separation",
    ),
    (
        "shear",
        "slide one contact under a held compressive normal stress (models without area: a fixed \
         overlap); shows Coulomb slip at fric*|Fn|",
    ),
    (
        "pull-unload",
        "bonded contact opened into softening, closed back into compression and reopened to \
         breakage: the softening envelope and the elastic unload/reload line",
    ),
    (
        "shear-bond",
        "bonded contacts held at normal stresses -10e6, 0, +5e6 Pa by feedback, sheared to \
         failure, then sliding",
    ),
    (
        "bend",
        "imposed bending rotation: a bonded contact to failure, an unbonded one under \
         compression to its rolling limit",
    ),
    (
        "twist",
        "imposed twist: a bonded contact to failure, an unbonded one under compression to its \
         twisting limit",
    ),
    (
        "sn-tension",
        "docs/protocols.md §2.1 (spring network): three bonded contacts (brittle, sn_tendc, sn_tentab) \
         opened 1000 steps, closed 200, reopened 2500; normal stress vs opening",
    ),
    (
        "sn-shear",
        "docs/protocols.md §2.2 (spring network): six bonded contacts under -1e6 Pa slid 2000 steps, \
         held 200, slid 2000 (slip weakening, healing, cohesion); shear stress vs displacement",
    ),
];

/// The model a protocol runs on when none is named: `springnetwork` for the `sn-*` decks,
/// `linear` otherwise.
pub fn default_model(protocol: &str) -> &'static str {
    if protocol.starts_with("sn-") {
        "springnetwork"
    } else {
        "linear"
    }
}

/// The `(protocol, model)` runs `bondlab verify` makes: every protocol on every built-in model
/// it has closed-form checks for.
pub const VERIFY_PLAN: &[(&str, &str)] = &[
    ("pull", "linear"),
    ("shear", "linear"),
    ("pull", "softbond"),
    ("pull-unload", "softbond"),
    ("shear-bond", "softbond"),
    ("bend", "softbond"),
    ("twist", "softbond"),
    ("sn-tension", "springnetwork"),
    ("sn-shear", "springnetwork"),
];

/// Names and one-line descriptions of every protocol.
pub fn protocol_names() -> &'static [(&'static str, &'static str)] {
    PROTOCOLS
}

/// What a protocol run produced.
#[derive(Debug, Clone)]
pub struct ProtocolReport {
    /// Protocol name.
    pub name: String,
    /// Model name (`M::NAME`).
    pub model: &'static str,
    /// Files written (empty when no output directory was given).
    pub files: Vec<PathBuf>,
    /// Per-contact summary, as text.
    pub summary: String,
    /// Closed-form checks (empty when the protocol knows none for this model).
    pub checks: Vec<Check>,
    /// The recorded histories.
    pub histories: Vec<ContactHistory>,
}

impl ProtocolReport {
    /// True when every check passed (vacuously true with no check).
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }

    /// Summary followed by the check table, for printing.
    pub fn render(&self) -> String {
        let mut s = format!(
            "protocol `{}` on model `{}`\n{}",
            self.name, self.model, self.summary
        );
        if !self.checks.is_empty() {
            s.push('\n');
            s.push_str(&verify::text_table(&self.checks));
        }
        for f in &self.files {
            s.push_str(&format!("wrote {}\n", f.display()));
        }
        s
    }
}

/// A model with the protocol's defaults and the user's overrides applied, and validated.
#[derive(Debug, Clone)]
pub struct Prepared<M: ContactModel> {
    /// Protocol name (for error messages).
    pub protocol: String,
    /// The parameters.
    pub model: M,
    /// The defaults used.
    pub defaults: ModelDefaults,
    /// Whether `Method::Bond` bonds this model at the default geometry.
    pub bondable: bool,
    /// The user's overrides, as given (already applied to `model`); protocols that run
    /// variants use it to tell which properties the user fixed, and protocols that set
    /// per-contact properties re-apply them afterwards so the user's values win.
    pub overrides: Vec<(String, PropertyValue)>,
}

/// What a protocol function hands back to [`run_protocol`].
#[derive(Debug, Clone)]
pub struct ProtocolOutput {
    /// Recorded histories.
    pub histories: Vec<ContactHistory>,
    /// Closed-form checks.
    pub checks: Vec<Check>,
    /// The plot written to `<name>.svg`.
    pub plot: PlotSpec,
    /// For multi-contact protocols, the `(x, y)` columns of an extra `<name>_wide.csv`.
    pub wide: Option<(String, String)>,
    /// Write the long-format `<name>.csv` (true for most protocols). When false and `wide` is
    /// set, the wide table is the protocol's one CSV and is written as `<name>.csv`.
    pub long_csv: bool,
}

/// The bond method protocols use: bond at gaps `<= 0`.
pub const BOND_AT_CONTACT: Method = Method::Bond {
    gap: GapInterval {
        low: f64::NEG_INFINITY,
        high: 0.0,
    },
};

/// Applies defaults (properties, then methods), then `overrides`, validates, and probes
/// whether the model bonds.
pub fn prepare<M: ContactModel>(
    protocol: &str,
    overrides: &[(String, PropertyValue)],
) -> Result<Prepared<M>, HarnessError> {
    let defaults = model_defaults(M::NAME);
    let mut model = M::default();
    let in_defaults = format!("protocol `{protocol}` defaults");
    for (name, value) in &defaults.properties {
        model
            .set_property(name, value)
            .map_err(|e| HarnessError::model(&in_defaults, e))?;
    }
    let mut scratch = M::State::default();
    for m in &defaults.methods {
        model
            .apply_method(&mut scratch, &defaults.geometry, m)
            .map_err(|e| HarnessError::model(&in_defaults, e))?;
    }
    for (name, value) in overrides {
        model
            .set_property(name, value)
            .map_err(|e| HarnessError::model(&format!("--set {name}={value}"), e))?;
    }
    model
        .validate()
        .map_err(|e| HarnessError::model(&format!("protocol `{protocol}`"), e))?;
    let mut probe = model.clone();
    let mut state = M::State::default();
    let bondable = match probe.apply_method(&mut state, &defaults.geometry, &BOND_AT_CONTACT) {
        Ok(()) => probe.bond_status(&state).is_bonded(),
        Err(ContactError::UnsupportedMethod { .. }) => false,
        Err(e) => return Err(HarnessError::model(&format!("protocol `{protocol}`"), e)),
    };
    Ok(Prepared {
        protocol: protocol.to_string(),
        model,
        defaults,
        bondable,
        overrides: overrides.to_vec(),
    })
}

/// Runs the protocol `name` on model `M` with property `overrides` (applied after the
/// protocol's defaults, so they win). With `out_dir`, writes `<out_dir>/<name>.csv` (long
/// format), `<out_dir>/<name>.svg` and, for multi-contact protocols, `<name>_wide.csv`; the
/// directory is created if missing. Without it, nothing is written.
pub fn run_protocol<M: ContactModel>(
    name: &str,
    overrides: &[(String, PropertyValue)],
    out_dir: Option<&Path>,
) -> Result<ProtocolReport, HarnessError> {
    type Runner<M> = fn(&Prepared<M>) -> Result<ProtocolOutput, HarnessError>;
    let runner: Runner<M> = match name {
        "pull" if M::NAME == "softbond" => softbond::pull::<M>,
        "pull" => pull::run::<M>,
        "shear" => shear::run::<M>,
        "pull-unload" => softbond::pull_unload::<M>,
        "shear-bond" => softbond::shear_bond::<M>,
        "bend" => softbond::bend::<M>,
        "twist" => softbond::twist::<M>,
        "sn-tension" => sn_tension::run::<M>,
        "sn-shear" => sn_shear::run::<M>,
        _ => {
            return Err(HarnessError::UnknownProtocol {
                name: name.to_string(),
                known: PROTOCOLS.iter().map(|p| p.0).collect::<Vec<_>>().join(", "),
            });
        }
    };
    if let Some(dir) = out_dir {
        report::ensure_dir(dir)?;
    }
    let prepared = prepare::<M>(name, overrides)?;
    let out = runner(&prepared)?;
    let mut files = Vec::new();
    if let Some(dir) = out_dir {
        if out.long_csv || out.wide.is_none() {
            let csv = dir.join(format!("{name}.csv"));
            report::csv::write_long_csv(&csv, &out.histories)?;
            files.push(csv);
        }
        let svg = dir.join(format!("{name}.svg"));
        report::plot::write_svg(&svg, &out.histories, &out.plot)?;
        files.push(svg);
        if let Some((x, y)) = &out.wide {
            let file = if out.long_csv {
                format!("{name}_wide.csv")
            } else {
                format!("{name}.csv")
            };
            let wide = dir.join(file);
            report::csv::write_wide_csv(&wide, &out.histories, x, y)?;
            files.push(wide);
        }
    }
    let summary = summary::render(&summary::summarize(&out.histories));
    Ok(ProtocolReport {
        name: name.to_string(),
        model: M::NAME,
        files,
        summary,
        checks: out.checks,
        histories: out.histories,
    })
}

/// Reads a scalar property of a prepared model (for closed-form checks).
pub(crate) fn scalar_property<M: ContactModel>(
    p: &Prepared<M>,
    name: &str,
) -> Result<f64, HarnessError> {
    let v = p
        .model
        .property(&M::State::default(), &p.defaults.geometry, name)
        .map_err(|e| HarnessError::model(&format!("protocol `{}`", p.protocol), e))?;
    v.as_scalar()
        .ok_or_else(|| HarnessError::invalid(format!("property {name}"), v, "a scalar"))
}

/// Parses `--set` arguments of the form `name=value` (value as [`PropertyValue::parse`] reads
/// it: a number, `true`/`false`, `[x, y, z]` or `[[m, d], ...]`).
pub fn parse_overrides<S: AsRef<str>>(
    args: &[S],
) -> Result<Vec<(String, PropertyValue)>, HarnessError> {
    args.iter()
        .map(|a| {
            let a = a.as_ref();
            let (name, value) = a
                .split_once('=')
                .ok_or_else(|| HarnessError::invalid("--set", a, "name=value, e.g. kn=2e6"))?;
            let name = name.trim();
            if name.is_empty() {
                return Err(HarnessError::invalid(
                    "--set",
                    a,
                    "a property name before `=`",
                ));
            }
            let value = PropertyValue::parse(value)
                .map_err(|e| HarnessError::invalid(format!("--set {name}"), value, &e))?;
            Ok((name.to_string(), value))
        })
        .collect()
}
