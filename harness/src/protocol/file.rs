//! Protocols written in TOML: any model, any number of contacts, any motion history.
//!
//! ```toml
//! model = "linear"          # a registered model name (checked by the caller)
//! dt = 1e-6                 # s
//! record_every = 10         # optional, default 1
//! stop = "after-bonds-broken"   # optional: "never" | "after-bonds-broken" | "after-all-inactive"
//! stop_extra_steps = 100    # optional, default 0
//! inertial_mass = 1e-5      # kg, optional, default 1
//! plot = ["normal_displacement", "normal_force"]   # optional x and y columns
//!
//! [properties]              # set on every contact, in file order
//! fric = 0.5
//!
//! [[methods]]               # applied in order on every contact before the first step
//! deformability = { emod = 1e8, kratio = 2.5 }
//!
//! [[contacts]]
//! label = "c1"
//! geometry = { r1 = 1.25e-3, r2 = 1.25e-3 }   # or { r = ... } (ball-facet), { area = ..., length = ... }
//! gap = 0.0                                    # m, optional
//! properties = { ks = 1e5 }                    # optional per-contact overrides
//! segments = [
//!   { steps = 1000, velocity = [-0.01, 0, 0] },                # m/s, contact frame
//!   { steps = 1000, velocity = [0, 0.01, 0], normal_stress = -1e6 },   # Pa, held by feedback
//!   { steps = 500, spin = [0, 0.1, 0] },                       # rad/s (twist, bend t1, bend t2)
//! ]
//! ```
//!
//! Unknown keys, wrong types and out-of-range values are errors that name the file, the line
//! and the key (or the property and its allowed range).

use super::ProtocolReport;
use crate::driver::{ContactSetup, DriverConfig, StopRule, run};
use crate::error::HarnessError;
use crate::motion::Segment;
use crate::report::{self, plot::PlotSpec, summary};
use contact_api::{ContactGeometry, ContactModel, GapInterval, Method, PropertyValue};
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::Path;

/// The parsed file, before it is bound to a model type.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtocolFile {
    /// Model name.
    pub model: String,
    /// Timestep (s).
    pub dt: f64,
    /// Record cadence (steps).
    #[serde(default = "one")]
    pub record_every: u64,
    /// Early-stop rule.
    #[serde(default)]
    pub stop: StopName,
    /// Steps run after the stop rule fires.
    #[serde(default)]
    pub stop_extra_steps: u64,
    /// Inertial mass of each pair (kg).
    #[serde(default = "unit_mass")]
    pub inertial_mass: f64,
    /// Columns of the plot (x, y).
    #[serde(default)]
    pub plot: Option<[String; 2]>,
    /// Properties set on every contact, in file order.
    #[serde(default)]
    pub properties: toml::Table,
    /// Methods applied to every contact, in order.
    #[serde(default)]
    pub methods: Vec<MethodEntry>,
    /// The contacts.
    pub contacts: Vec<ContactEntry>,
}

fn one() -> u64 {
    1
}

fn unit_mass() -> f64 {
    1.0
}

/// Early-stop rule names.
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum StopName {
    /// Run every segment.
    #[default]
    Never,
    /// Stop after every initially bonded contact broke.
    AfterBondsBroken,
    /// Stop after every contact went inactive.
    AfterAllInactive,
}

/// One `[[methods]]` entry: exactly one key.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub enum MethodEntry {
    /// `deformability = { emod, kratio }`.
    Deformability {
        /// E* (Pa).
        emod: f64,
        /// κ*.
        kratio: f64,
    },
    /// `compute-stiffness = { emod, poisson }`.
    ComputeStiffness {
        /// E (Pa).
        emod: f64,
        /// ν.
        poisson: f64,
    },
    /// `assign-stiffness = { kn, kratio }`.
    AssignStiffness {
        /// kn (Pa/m).
        kn: f64,
        /// kn/ks.
        kratio: f64,
    },
    /// `bond = { gap_low, gap_high }` (defaults -inf, 0).
    Bond(GapEntry),
    /// `unbond = { gap_low, gap_high }`.
    Unbond(GapEntry),
}

/// A gap interval in a method entry (m).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GapEntry {
    /// Lower bound (m), default -inf.
    #[serde(default = "neg_inf")]
    pub gap_low: f64,
    /// Upper bound (m), default 0.
    #[serde(default)]
    pub gap_high: f64,
}

fn neg_inf() -> f64 {
    f64::NEG_INFINITY
}

impl MethodEntry {
    /// The [`Method`] this entry describes.
    pub fn method(&self) -> Method {
        match *self {
            MethodEntry::Deformability { emod, kratio } => Method::Deformability { emod, kratio },
            MethodEntry::ComputeStiffness { emod, poisson } => {
                Method::ComputeStiffness { emod, poisson }
            }
            MethodEntry::AssignStiffness { kn, kratio } => Method::AssignStiffness { kn, kratio },
            MethodEntry::Bond(g) => Method::Bond {
                gap: GapInterval {
                    low: g.gap_low,
                    high: g.gap_high,
                },
            },
            MethodEntry::Unbond(g) => Method::Unbond {
                gap: GapInterval {
                    low: g.gap_low,
                    high: g.gap_high,
                },
            },
        }
    }
}

/// One `[[contacts]]` entry.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactEntry {
    /// Label (CSV `contact` column, legend).
    pub label: String,
    /// Ends.
    pub geometry: GeometryEntry,
    /// Initial gap (m).
    #[serde(default)]
    pub gap: f64,
    /// Per-contact property overrides.
    #[serde(default)]
    pub properties: toml::Table,
    /// Motion history.
    pub segments: Vec<SegmentEntry>,
}

/// Contact ends: `{ r1, r2 }`, `{ r }` or `{ area, length }` (m, m²).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum GeometryEntry {
    /// Two balls.
    Balls {
        /// Radius of end 1 (m).
        r1: f64,
        /// Radius of end 2 (m).
        r2: f64,
    },
    /// Ball against a facet.
    Facet {
        /// Ball radius (m).
        r: f64,
    },
    /// Two faces.
    Faces {
        /// Area (m²).
        area: f64,
        /// Lattice length h (m).
        length: f64,
    },
}

/// One motion segment.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentEntry {
    /// Steps (≥ 1).
    pub steps: u64,
    /// Relative velocity of end 2 w.r.t. end 1 (m/s, contact frame).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Relative spin (rad/s, contact frame: twist, bend t1, bend t2).
    #[serde(default)]
    pub spin: [f64; 3],
    /// Normal stress held by feedback (Pa, tension positive).
    #[serde(default)]
    pub normal_stress: Option<f64>,
}

/// Reads and parses a protocol file (no model binding yet).
pub fn read(path: &Path) -> Result<ProtocolFile, HarnessError> {
    let text = std::fs::read_to_string(path).map_err(|e| HarnessError::ProtocolFile {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    parse(path, &text)
}

/// Parses protocol text; `path` only names the source in errors.
pub fn parse(path: &Path, text: &str) -> Result<ProtocolFile, HarnessError> {
    toml::from_str(text).map_err(|e| HarnessError::ProtocolFile {
        path: path.to_path_buf(),
        message: contact_api::textspan::describe(text, e.span(), e.message()),
    })
}

fn property_value(path: &Path, key: &str, v: &toml::Value) -> Result<PropertyValue, HarnessError> {
    let bad = || HarnessError::ProtocolFile {
        path: path.to_path_buf(),
        message: format!(
            "property `{key}` = {v}: expected a number, a boolean, [x, y, z] or [[m, d], ...]"
        ),
    };
    let num = |x: &toml::Value| match x {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    Ok(match v {
        toml::Value::Boolean(b) => PropertyValue::Scalar(if *b { 1.0 } else { 0.0 }),
        toml::Value::Array(items) if items.iter().all(|i| matches!(i, toml::Value::Array(_))) => {
            let mut rows = Vec::new();
            for i in items {
                let row = i.as_array().expect("checked");
                match row.as_slice() {
                    [m, d] => rows.push([num(m).ok_or_else(bad)?, num(d).ok_or_else(bad)?]),
                    _ => return Err(bad()),
                }
            }
            PropertyValue::Table(rows)
        }
        toml::Value::Array(items) if items.len() == 3 => {
            let c: Option<Vec<f64>> = items.iter().map(num).collect();
            let c = c.ok_or_else(bad)?;
            PropertyValue::Vector([c[0], c[1], c[2]])
        }
        other => PropertyValue::Scalar(num(other).ok_or_else(bad)?),
    })
}

fn set_all<M: ContactModel>(
    model: &mut M,
    path: &Path,
    table: &toml::Table,
    scope: &str,
) -> Result<(), HarnessError> {
    for (key, v) in table {
        let value = property_value(path, key, v)?;
        model.set_property(key, &value).map_err(|e| {
            HarnessError::model(&format!("{} ({scope}, `{key}`)", path.display()), e)
        })?;
    }
    Ok(())
}

/// Runs a parsed protocol file on model `M` (the caller maps `file.model` to `M`), writing
/// `<out_dir>/<name>.csv`, `<name>.svg` and, with several contacts, `<name>_wide.csv`.
pub fn run_file<M: ContactModel>(
    path: &Path,
    file: &ProtocolFile,
    out_dir: Option<&Path>,
) -> Result<ProtocolReport, HarnessError> {
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("protocol")
        .to_string();
    if file.contacts.is_empty() {
        return Err(HarnessError::ProtocolFile {
            path: path.to_path_buf(),
            message: "no [[contacts]]".into(),
        });
    }
    let mut base = M::default();
    set_all(&mut base, path, &file.properties, "[properties]")?;
    let methods: Vec<Method> = file.methods.iter().map(MethodEntry::method).collect();
    let mut setups = Vec::new();
    for c in &file.contacts {
        let mut model = base.clone();
        set_all(
            &mut model,
            path,
            &c.properties,
            &format!("contact `{}`", c.label),
        )?;
        let ends = match c.geometry {
            GeometryEntry::Balls { r1, r2 } => contact_api::ContactEnds::BallBall { r1, r2 },
            GeometryEntry::Facet { r } => contact_api::ContactEnds::BallFacet { r },
            GeometryEntry::Faces { area, length } => {
                contact_api::ContactEnds::Faces { area, length }
            }
        };
        if !ends.is_valid() {
            return Err(HarnessError::ProtocolFile {
                path: path.to_path_buf(),
                message: format!(
                    "contact `{}`: geometry {:?} needs finite, positive radii/area/length",
                    c.label, ends
                ),
            });
        }
        let segments = c.segments.iter().map(|s| Segment {
            steps: s.steps,
            velocity: Vector3::from(s.velocity),
            spin: Vector3::from(s.spin),
            normal_stress: s.normal_stress,
        });
        setups.push(
            ContactSetup::new(c.label.clone(), model, ContactGeometry { gap: c.gap, ends })
                .with_methods(methods.iter().copied())
                .with_motion(segments),
        );
    }
    let stop = match file.stop {
        StopName::Never => StopRule::Never,
        StopName::AfterBondsBroken => StopRule::AfterBondsBroken {
            extra_steps: file.stop_extra_steps,
        },
        StopName::AfterAllInactive => StopRule::AfterAllInactive {
            extra_steps: file.stop_extra_steps,
        },
    };
    let config = DriverConfig {
        dt: file.dt,
        inertial_mass: file.inertial_mass,
        record_every: file.record_every,
        stop,
        ..Default::default()
    };
    let finished = run(&config, setups)?;
    let histories = finished.histories();
    let [x, y] = file
        .plot
        .clone()
        .unwrap_or_else(|| ["normal_displacement".into(), "normal_force".into()]);
    let mut files = Vec::new();
    if let Some(dir) = out_dir {
        report::ensure_dir(dir)?;
        let csv = dir.join(format!("{name}.csv"));
        report::csv::write_long_csv(&csv, &histories)?;
        files.push(csv);
        let svg = dir.join(format!("{name}.svg"));
        let spec = PlotSpec::new(format!("{name}: {}", M::NAME), &x, &y);
        report::plot::write_svg(&svg, &histories, &spec)?;
        files.push(svg);
        if histories.len() > 1 {
            let wide = dir.join(format!("{name}_wide.csv"));
            report::csv::write_wide_csv(&wide, &histories, &x, &y)?;
            files.push(wide);
        }
    }
    Ok(ProtocolReport {
        name,
        model: M::NAME,
        files,
        summary: summary::render(&summary::summarize(&histories)),
        checks: Vec::new(),
        histories,
    })
}
