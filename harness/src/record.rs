//! What the driver records per contact, and the column table that names it.
//!
//! One [`Record`] is a snapshot of one contact at the end of a step. Vectors are contact-frame
//! components: `_t1`/`_t2` are the shear axes, `twist` is about `n`, `bending_*` about `t1`/`t2`.
//! Signs follow docs/conventions.md §1–3: forces are those **on end 1**, tension positive; displacements are
//! those of end 2 relative to end 1, opening positive.

use contact_api::{BondStatus, Energies, Events};

/// Snapshot of one contact after a step (step 0 is the state after the start-up methods, before
/// any motion).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// Step number (0 = initial state).
    pub step: u64,
    /// Time `step·dt` (s).
    pub time: f64,
    /// Contact gap (m), negative when overlapping.
    pub gap: f64,
    /// Accumulated normal displacement Σdu.x (m), opening positive.
    pub normal_displacement: f64,
    /// Accumulated shear displacement (Σdu.y, Σdu.z) (m).
    pub shear_displacement: [f64; 2],
    /// Accumulated twist rotation Σdθ.x (rad).
    pub twist_rotation: f64,
    /// Accumulated bending rotation (Σdθ.y, Σdθ.z) (rad).
    pub bending_rotation: [f64; 2],
    /// Normal force on end 1 (N), tension positive.
    pub normal_force: f64,
    /// Shear force on end 1 along (t1, t2) (N).
    pub shear_force: [f64; 2],
    /// Twisting moment on end 1 (N·m).
    pub twist_moment: f64,
    /// Bending moment on end 1 about (t1, t2) (N·m).
    pub bending_moment: [f64; 2],
    /// Contact area used for stresses (m²), if the model reports one.
    pub area: Option<f64>,
    /// Whether the contact carried load this step.
    pub active: bool,
    /// Bond status after the step.
    pub bond_status: BondStatus,
    /// Energies after the step (J).
    pub energies: Energies,
    /// Work done on the contact so far (J): trapezoidal Σ ½(F₀+F₁)·du + ½(M₀+M₁)·dθ.
    pub work: f64,
    /// Every event raised since the previous record (inclusive of this step).
    pub events: Events,
}

fn norm2(v: [f64; 2]) -> f64 {
    v[0].hypot(v[1])
}

impl Record {
    /// Magnitude of the accumulated shear displacement (m).
    pub fn shear_displacement_magnitude(&self) -> f64 {
        norm2(self.shear_displacement)
    }
    /// Magnitude of the shear force (N).
    pub fn shear_force_magnitude(&self) -> f64 {
        norm2(self.shear_force)
    }
    /// Magnitude of the bending moment (N·m).
    pub fn bending_moment_magnitude(&self) -> f64 {
        norm2(self.bending_moment)
    }
    /// Magnitude of the accumulated bending rotation (rad).
    pub fn bending_rotation_magnitude(&self) -> f64 {
        norm2(self.bending_rotation)
    }
    /// Normal stress `Fn/A` (Pa, tension positive), when the model reports an area.
    pub fn normal_stress(&self) -> Option<f64> {
        self.area.map(|a| self.normal_force / a)
    }
    /// Shear stress `|Fs|/A` (Pa, ≥ 0), when the model reports an area.
    pub fn shear_stress(&self) -> Option<f64> {
        self.area.map(|a| self.shear_force_magnitude() / a)
    }
}

/// Numeric code of a bond status, for plots and CSV (`state_code` column):
/// 0 unbonded, 1 bonded, 2 softening, 3 sliding, 4 broken in tension, 5 broken in shear.
pub fn state_code(status: BondStatus) -> u8 {
    match status {
        BondStatus::Unbonded => 0,
        BondStatus::Bonded => 1,
        BondStatus::Softening => 2,
        BondStatus::Sliding => 3,
        BondStatus::BrokenTension => 4,
        BondStatus::BrokenShear => 5,
    }
}

/// One numeric column of the record table.
#[derive(Debug, Clone, Copy)]
pub struct Column {
    /// snake_case name, as in CSV headers.
    pub name: &'static str,
    /// SI unit (`-` for pure numbers).
    pub unit: &'static str,
    /// One line on what it is.
    pub description: &'static str,
    get: fn(&Record) -> Option<f64>,
}

impl Column {
    /// The column's value for one record (`None`: not defined, e.g. a stress with no area).
    pub fn value(&self, r: &Record) -> Option<f64> {
        (self.get)(r)
    }

    /// Axis label with unit, e.g. `normal stress (Pa)`.
    pub fn axis_label(&self) -> String {
        let words = self.name.replace('_', " ");
        if self.unit == "-" {
            words
        } else {
            format!("{words} ({})", self.unit)
        }
    }
}

macro_rules! col {
    ($name:literal, $unit:literal, $desc:literal, $get:expr) => {
        Column {
            name: $name,
            unit: $unit,
            description: $desc,
            get: $get,
        }
    };
}

/// Every numeric column, in CSV order (name, unit, description). The long CSV adds `contact` first, and `bond_status`
/// (text label) and `events` (`|`-separated names) after these.
pub const COLUMNS: &[Column] = &[
    col!("step", "-", "step number (0 = initial state)", |r| Some(
        r.step as f64
    )),
    col!("time", "s", "step x dt", |r| Some(r.time)),
    col!("gap", "m", "contact gap, negative = overlap", |r| Some(
        r.gap
    )),
    col!(
        "normal_displacement",
        "m",
        "accumulated normal displacement, opening positive",
        |r| Some(r.normal_displacement)
    ),
    col!(
        "shear_displacement_t1",
        "m",
        "accumulated shear displacement along t1",
        |r| Some(r.shear_displacement[0])
    ),
    col!(
        "shear_displacement_t2",
        "m",
        "accumulated shear displacement along t2",
        |r| Some(r.shear_displacement[1])
    ),
    col!(
        "shear_displacement",
        "m",
        "magnitude of the accumulated shear displacement",
        |r| Some(r.shear_displacement_magnitude())
    ),
    col!(
        "twist_rotation",
        "rad",
        "accumulated twist rotation about n",
        |r| Some(r.twist_rotation)
    ),
    col!(
        "bending_rotation_t1",
        "rad",
        "accumulated bending rotation about t1",
        |r| Some(r.bending_rotation[0])
    ),
    col!(
        "bending_rotation_t2",
        "rad",
        "accumulated bending rotation about t2",
        |r| Some(r.bending_rotation[1])
    ),
    col!(
        "bending_rotation",
        "rad",
        "magnitude of the accumulated bending rotation",
        |r| Some(r.bending_rotation_magnitude())
    ),
    col!(
        "normal_force",
        "N",
        "normal force on end 1, tension positive",
        |r| Some(r.normal_force)
    ),
    col!(
        "shear_force_t1",
        "N",
        "shear force on end 1 along t1",
        |r| Some(r.shear_force[0])
    ),
    col!(
        "shear_force_t2",
        "N",
        "shear force on end 1 along t2",
        |r| Some(r.shear_force[1])
    ),
    col!("shear_force", "N", "shear force magnitude", |r| Some(
        r.shear_force_magnitude()
    )),
    col!(
        "twist_moment",
        "N·m",
        "twisting moment on end 1 about n",
        |r| Some(r.twist_moment)
    ),
    col!(
        "bending_moment_t1",
        "N·m",
        "bending moment on end 1 about t1",
        |r| Some(r.bending_moment[0])
    ),
    col!(
        "bending_moment_t2",
        "N·m",
        "bending moment on end 1 about t2",
        |r| Some(r.bending_moment[1])
    ),
    col!("bending_moment", "N·m", "bending moment magnitude", |r| {
        Some(r.bending_moment_magnitude())
    }),
    col!(
        "area",
        "m²",
        "contact area used for stresses (empty if none)",
        |r| r.area
    ),
    col!(
        "normal_stress",
        "Pa",
        "normal force / area, tension positive (empty if no area)",
        |r| r.normal_stress()
    ),
    col!(
        "shear_stress",
        "Pa",
        "shear force magnitude / area (empty if no area)",
        |r| r.shear_stress()
    ),
    col!(
        "active",
        "-",
        "1 if the contact carried load, else 0",
        |r| Some(if r.active { 1.0 } else { 0.0 })
    ),
    col!(
        "state_code",
        "-",
        "0 unbonded, 1 bonded, 2 softening, 3 sliding, 4 broken_tension, 5 broken_shear",
        |r| Some(f64::from(state_code(r.bond_status)))
    ),
    col!("energy_strain", "J", "stored strain energy", |r| Some(
        r.energies.strain
    )),
    col!(
        "energy_slip",
        "J",
        "accumulated frictional slip dissipation",
        |r| Some(r.energies.slip)
    ),
    col!(
        "energy_bending",
        "J",
        "accumulated bending-friction dissipation",
        |r| Some(r.energies.bending)
    ),
    col!(
        "energy_twisting",
        "J",
        "accumulated twisting-friction dissipation",
        |r| Some(r.energies.twisting)
    ),
    col!(
        "energy_dashpot",
        "J",
        "accumulated dashpot dissipation",
        |r| Some(r.energies.dashpot)
    ),
    col!(
        "energy_softening",
        "J",
        "accumulated softening / slip-weakening dissipation",
        |r| Some(r.energies.softening)
    ),
    col!(
        "energy_breakage",
        "J",
        "strain energy released at breakage or force drops",
        |r| Some(r.energies.breakage)
    ),
    col!(
        "energy_dissipated",
        "J",
        "sum of all dissipated energies",
        |r| Some(r.energies.total_dissipated())
    ),
    col!(
        "work",
        "J",
        "work done on the contact (trapezoidal), compare with strain + dissipated",
        |r| Some(r.work)
    ),
];

/// Looks a numeric column up by name.
pub fn column(name: &str) -> Result<&'static Column, crate::HarnessError> {
    COLUMNS
        .iter()
        .find(|c| c.name == name)
        .ok_or_else(|| crate::HarnessError::UnknownColumn {
            name: name.to_string(),
            known: COLUMNS
                .iter()
                .map(|c| c.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// The `|`-separated event names of a record (empty when none).
pub fn event_text(events: Events) -> String {
    events.names().join("|")
}
