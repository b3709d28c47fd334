//! # The linear contact model (PFC `linear`)
//!
//! Linear normal and shear springs of stiffness `kn`, `ks` (N/m) acting at a point, a Coulomb
//! slider of friction `fric` on the shear spring, no tension, and optional viscous dashpots in
//! parallel. Everything is in contact-frame components `(n, t1, t2)`; forces are on end 1 and
//! **tension positive**, so a compressed contact reports `force.x < 0`.
//!
//! ## Law, per step
//! 1. Overlap `δ = rgap − gap` (m); the contact is active when `δ ≥ 0`. Inactive contacts carry
//!    no force; the shear force they stored is lost (its energy goes to `breakage`).
//! 2. Activation correction: on the step the contact becomes active while closing
//!    (`du.x < 0`), `c = δ/|du.x|` ∈ (0, 1] is the fraction of the step spent in contact;
//!    otherwise `c = 1`.
//! 3. Normal force: absolute mode (`lin_mode = 0`) `Fn = −kn·δ`; incremental mode
//!    (`lin_mode = 1`) `Fn ← Fn + c·kn·du.x`; then `Fn ≤ 0` (no tension).
//! 4. Shear force: `Fs ← Fs + c·ks·du_s`; Coulomb: if `|Fs| > μ·|Fn|` it is scaled back onto
//!    the cone and the contact slips.
//! 5. Dashpots: `F_d = c_d·du/dt` with `c_d = 2β√(m·k)`, modes 0–3 (see [`crate::common::DashpotMode`]).
//! 6. Total force `F = F_spring + F_d`; the moment is always zero.
//!
//! ## Energies
//! `strain = Fn²/(2kn) + |Fs|²/(2ks)`; `slip` accumulates `½(Fs_old+Fs_new)·(du_s − ΔFs/ks)` (the
//! trapezoidal work not stored); `dashpot` accumulates `F_d·du`; `breakage` takes the shear
//! strain energy dropped when a contact separates. On steps without a kink (activation or
//! separation inside the step) the trapezoidal work equals `strain + dissipated` to round-off;
//! on a kink step the difference is bounded by `½·k·|du|²`.
//!
//! ## Deformability
//! `Method::Deformability { emod: E*, kratio: κ* }` sets `kn = E*·A/L`, `A = π·r²` with
//! `r = min(R1, R2)`, `L = R1 + R2` (ball–facet: `r = L = R_ball`; faces: `A` the face area,
//! `L` the lattice length; a positive `user_area` gives `A = user_area`, `L = 2√(A/π)`), and
//! `ks = kn/κ*` (`ks = 0` when κ* = 0).
//!
//! ```
//! use contact_api::{ContactGeometry, ContactModel, Method, StepInput};
//! use models::Linear;
//! use nalgebra::Vector3;
//!
//! let mut m = Linear { kn: 1e6, ks: 5e5, fric: 0.5, ..Default::default() };
//! let mut s = Default::default();
//! let g = ContactGeometry::balls(1e-3, 1e-3).with_gap(-2e-6);
//! let out = m.step(&mut s, &StepInput::new(g, Vector3::new(-2e-6, 0.0, 0.0), Vector3::zeros(), 1e-6), &());
//! assert!((out.force.x + 2.0).abs() < 1e-12); // 2 N compression = kn·overlap
//! m.apply_method(&mut s, &g, &Method::Deformability { emod: 1e8, kratio: 2.5 }).unwrap();
//! let expected = 1e8 * std::f64::consts::PI * 1e-6 / 2e-3;
//! assert!((m.kn - expected).abs() < 1e-9 * expected);
//! ```

use crate::common::activation::contact_fraction;
use crate::common::{Dashpot, cap_vector, props, slip_work};
use contact_api::{
    Access, BondStatus, ContactError, ContactGeometry, ContactModel, ContactResponse,
    EffectiveStiffness, Energies, Events, Method, PropertySpec, PropertyValue, Requirements,
    StepInput, dashpot_corrected, integer_in, scalar_in,
};
use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

const NAME: &str = "linear";

/// How the normal force is updated (PFC `lin_mode`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum NormalUpdate {
    /// 0: `Fn = −kn·overlap` from the current gap.
    #[default]
    Absolute,
    /// 1: `Fn ← Fn + kn·du.x` from the increment.
    Incremental,
}

/// Parameters of one linear contact. `Default` gives PFC's defaults (all zero, absolute mode).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Linear {
    /// Normal stiffness `kn` (N/m), ≥ 0.
    pub kn: f64,
    /// Shear stiffness `ks` (N/m), ≥ 0.
    pub ks: f64,
    /// Friction coefficient μ (-), ≥ 0.
    pub fric: f64,
    /// Normal update mode (`lin_mode`).
    pub mode: NormalUpdate,
    /// Reference gap `rgap` (m): the contact is active when `gap ≤ rgap`.
    pub rgap: f64,
    /// Dashpots (`dp_nratio`, `dp_sratio`, `dp_mode`).
    pub dashpot: Dashpot,
    /// Fixed area used by deformability (m²); 0 = use the geometric one.
    pub user_area: f64,
}

/// History of one linear contact.
///
/// It keeps only the three dissipation totals the law books ([`LinearDissipation`]), 80 bytes
/// in all, since the force kernel reads and writes every contact's state each cycle. Its
/// serialized form still carries the whole [`Energies`] record (the other fields zero), so
/// saved states of earlier versions load unchanged and new ones are the same bytes.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "LinearStateRecord", into = "LinearStateRecord")]
pub struct LinearState {
    /// Spring force on end 1 (N), contact frame, tension positive (`x ≤ 0`).
    pub force: Vector3<f64>,
    /// Dashpot force on end 1 (N), contact frame.
    pub dashpot_force: Vector3<f64>,
    /// True while the Coulomb limit is active.
    pub slipping: bool,
    /// True when the contact was active at the end of the last step.
    pub active: bool,
    /// Accumulated dissipation (J).
    pub dissipated: LinearDissipation,
}

/// The running dissipation totals of one linear contact (J), each ≥ 0 on monotone loading
/// (see [`Energies`] for the bookkeeping rules).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinearDissipation {
    /// Frictional shear-slip dissipation (J).
    pub slip: f64,
    /// Viscous dashpot dissipation (J).
    pub dashpot: f64,
    /// Shear strain energy lost when the contact separated (J).
    pub breakage: f64,
}

/// The serialized layout of [`LinearState`] (the dissipation as a whole [`Energies`]).
#[derive(Serialize, Deserialize)]
struct LinearStateRecord {
    force: Vector3<f64>,
    dashpot_force: Vector3<f64>,
    slipping: bool,
    active: bool,
    dissipated: Energies,
}

impl From<LinearStateRecord> for LinearState {
    fn from(r: LinearStateRecord) -> Self {
        // The law books no other mechanism, so the other fields are zero in every saved state.
        LinearState {
            force: r.force,
            dashpot_force: r.dashpot_force,
            slipping: r.slipping,
            active: r.active,
            dissipated: LinearDissipation {
                slip: r.dissipated.slip,
                dashpot: r.dissipated.dashpot,
                breakage: r.dissipated.breakage,
            },
        }
    }
}

impl From<LinearState> for LinearStateRecord {
    fn from(s: LinearState) -> Self {
        LinearStateRecord {
            force: s.force,
            dashpot_force: s.dashpot_force,
            slipping: s.slipping,
            active: s.active,
            dissipated: Energies {
                slip: s.dissipated.slip,
                dashpot: s.dissipated.dashpot,
                breakage: s.dissipated.breakage,
                ..Energies::default()
            },
        }
    }
}

const PROPS: &[PropertySpec] = &[
    PropertySpec {
        name: "kn",
        unit: "N/m",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "normal stiffness",
    },
    PropertySpec {
        name: "ks",
        unit: "N/m",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "shear stiffness",
    },
    PropertySpec {
        name: "fric",
        unit: "-",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "friction coefficient",
    },
    PropertySpec {
        name: "lin_mode",
        unit: "-",
        default: "0",
        range: "0 (absolute) or 1 (incremental)",
        access: Access::ReadWrite,
        description: "normal-force update mode",
    },
    PropertySpec {
        name: "rgap",
        unit: "m",
        default: "0",
        range: "(-inf, inf)",
        access: Access::ReadWrite,
        description: "reference gap: active when gap <= rgap",
    },
    PropertySpec {
        name: "dp_nratio",
        unit: "-",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "normal critical-damping ratio",
    },
    PropertySpec {
        name: "dp_sratio",
        unit: "-",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "shear critical-damping ratio",
    },
    PropertySpec {
        name: "dp_mode",
        unit: "-",
        default: "0",
        range: "0..3 (0 full, 1 no tension, 2 slip cut, 3 both)",
        access: Access::ReadWrite,
        description: "dashpot mode",
    },
    PropertySpec {
        name: "user_area",
        unit: "m^2",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "fixed area for deformability (0 = geometric)",
    },
    PropertySpec {
        name: "lin_force",
        unit: "N",
        default: "[0, 0, 0]",
        range: "-",
        access: Access::ReadOnly,
        description: "spring force on end 1, contact frame, tension positive",
    },
    PropertySpec {
        name: "lin_slip",
        unit: "-",
        default: "0",
        range: "0 or 1",
        access: Access::ReadOnly,
        description: "1 while sliding",
    },
    PropertySpec {
        name: "dp_force",
        unit: "N",
        default: "[0, 0, 0]",
        range: "-",
        access: Access::ReadOnly,
        description: "dashpot force on end 1, contact frame",
    },
    PropertySpec {
        name: "emod",
        unit: "Pa",
        default: "-",
        range: "-",
        access: Access::ReadOnly,
        description: "effective modulus kn·L/A",
    },
    PropertySpec {
        name: "kratio",
        unit: "-",
        default: "-",
        range: "-",
        access: Access::ReadOnly,
        description: "kn/ks (0 when ks = 0)",
    },
];

impl Linear {
    /// Area and length used by deformability and `emod`.
    fn area_and_length(&self, geometry: &ContactGeometry) -> (f64, f64) {
        if self.user_area > 0.0 {
            return (self.user_area, 2.0 * (self.user_area / PI).sqrt());
        }
        match geometry.ends {
            contact_api::ContactEnds::Faces { area, length } => (area, length),
            ends => {
                let r = ends.min_radius();
                (PI * r * r, ends.deformability_length())
            }
        }
    }
}

impl ContactModel for Linear {
    type State = LinearState;
    type Context = ();
    const NAME: &'static str = NAME;

    fn description() -> &'static str {
        "PFC linear law: point contact, linear springs kn/ks (N/m), no tension, Coulomb slip, dashpots (dp_mode 0-3), deformability kn = E*·πr²/L"
    }

    fn properties() -> &'static [PropertySpec] {
        PROPS
    }

    fn set_property(&mut self, name: &str, value: &PropertyValue) -> Result<(), ContactError> {
        let inf = f64::INFINITY;
        match name {
            "kn" => self.kn = scalar_in(NAME, name, value, 0.0, inf, "[0, inf)")?,
            "ks" => self.ks = scalar_in(NAME, name, value, 0.0, inf, "[0, inf)")?,
            "fric" => self.fric = scalar_in(NAME, name, value, 0.0, inf, "[0, inf)")?,
            "lin_mode" => {
                self.mode = match integer_in(NAME, name, value, 0, 1)? {
                    0 => NormalUpdate::Absolute,
                    _ => NormalUpdate::Incremental,
                }
            }
            "rgap" => self.rgap = scalar_in(NAME, name, value, -inf, inf, "a finite length")?,
            "user_area" => self.user_area = scalar_in(NAME, name, value, 0.0, inf, "[0, inf)")?,
            _ => {
                if !self.dashpot.set(NAME, name, value)? {
                    return Err(if props::is_read_only(PROPS, name) {
                        props::read_only(NAME, name)
                    } else {
                        props::unknown(NAME, PROPS, name)
                    });
                }
            }
        }
        Ok(())
    }

    fn property(
        &self,
        state: &LinearState,
        geometry: &ContactGeometry,
        name: &str,
    ) -> Result<PropertyValue, ContactError> {
        Ok(match name {
            "kn" => props::scalar(self.kn),
            "ks" => props::scalar(self.ks),
            "fric" => props::scalar(self.fric),
            "lin_mode" => props::scalar(match self.mode {
                NormalUpdate::Absolute => 0.0,
                NormalUpdate::Incremental => 1.0,
            }),
            "rgap" => props::scalar(self.rgap),
            "user_area" => props::scalar(self.user_area),
            "lin_force" => props::vector(&state.force),
            "lin_slip" => props::flag(state.slipping),
            "dp_force" => props::vector(&state.dashpot_force),
            "emod" => {
                let (a, l) = self.area_and_length(geometry);
                props::scalar(if a > 0.0 { self.kn * l / a } else { 0.0 })
            }
            "kratio" => props::scalar(if self.ks > 0.0 {
                self.kn / self.ks
            } else {
                0.0
            }),
            _ => match self.dashpot.get(name) {
                Some(v) => v,
                None => return Err(props::unknown(NAME, PROPS, name)),
            },
        })
    }

    fn validate(&self) -> Result<(), ContactError> {
        let inf = f64::INFINITY;
        props::check_field(NAME, "kn", self.kn, 0.0, inf, "[0, inf)")?;
        props::check_field(NAME, "ks", self.ks, 0.0, inf, "[0, inf)")?;
        props::check_field(NAME, "fric", self.fric, 0.0, inf, "[0, inf)")?;
        props::check_field(NAME, "rgap", self.rgap, -inf, inf, "a finite length")?;
        props::check_field(NAME, "user_area", self.user_area, 0.0, inf, "[0, inf)")?;
        self.dashpot.validate(NAME)
    }

    fn apply_method(
        &mut self,
        _state: &mut LinearState,
        geometry: &ContactGeometry,
        method: &Method,
    ) -> Result<(), ContactError> {
        match *method {
            Method::Deformability { emod, kratio } => {
                if !(emod.is_finite() && emod > 0.0) {
                    return Err(ContactError::invalid(NAME, "emod", emod, "(0, inf)"));
                }
                if !(kratio.is_finite() && kratio >= 0.0) {
                    return Err(ContactError::invalid(NAME, "kratio", kratio, "[0, inf)"));
                }
                if !geometry.ends.is_valid() {
                    return Err(ContactError::MethodNotApplicable {
                        model: NAME,
                        method: method.name(),
                        reason: format!(
                            "contact ends {:?} must have positive radii/area",
                            geometry.ends
                        ),
                    });
                }
                let (a, l) = self.area_and_length(geometry);
                self.kn = emod * a / l;
                self.ks = if kratio > 0.0 { self.kn / kratio } else { 0.0 };
                Ok(())
            }
            Method::FreezeArea => {
                if self.user_area <= 0.0 {
                    self.user_area = self.area_and_length(geometry).0;
                }
                Ok(())
            }
            _ => Err(ContactError::UnsupportedMethod {
                model: NAME,
                method: method.name(),
            }),
        }
    }

    #[inline(always)]
    fn step(&self, s: &mut LinearState, input: &StepInput, _: &()) -> ContactResponse {
        let overlap = self.rgap - input.geometry.gap;
        let du = &input.du;
        let mut events = Events::NONE;
        if overlap < 0.0 {
            if s.active {
                // Separation: the stored shear spring energy is lost with the force.
                if self.ks > 0.0 && input.energies {
                    let fs2 = s.force.y * s.force.y + s.force.z * s.force.z;
                    s.dissipated.breakage += fs2 / (2.0 * self.ks);
                }
                if s.slipping {
                    events.insert(Events::SLIP_STOPPED);
                }
            }
            s.force = Vector3::zeros();
            s.dashpot_force = Vector3::zeros();
            s.slipping = false;
            s.active = false;
            return ContactResponse {
                events,
                ..Default::default()
            };
        }

        // Fraction of the step spent in contact, on the step the contact closes.
        if !s.active {
            events.insert(Events::ACTIVATED);
        }
        let c = contact_fraction(s.active, overlap, du.x);

        let fn_new = match self.mode {
            NormalUpdate::Absolute => -self.kn * overlap,
            NormalUpdate::Incremental => s.force.x + c * self.kn * du.x,
        };
        let fn_new = fn_new.min(0.0);

        let fs_old = Vector2::new(s.force.y, s.force.z);
        let dus = Vector2::new(du.y, du.z) * c;
        let mut fs = fs_old + dus * self.ks;
        let was_slipping = s.slipping;
        s.slipping = if input.elastic_only {
            false
        } else {
            cap_vector(&mut fs, -self.fric * fn_new)
        };
        if s.slipping && input.energies {
            // On an elastic step the plastic slip is zero: nothing to book.
            s.dissipated.slip += slip_work(&fs_old, &fs, &dus, self.ks);
        }
        if s.slipping && !was_slipping {
            events.insert(Events::SLIP_STARTED);
        } else if was_slipping && !s.slipping {
            events.insert(Events::SLIP_STOPPED);
        }

        s.force = Vector3::new(fn_new, fs.x, fs.y);
        s.active = true;
        s.dashpot_force = if self.dashpot.is_on() {
            let fd = self.dashpot.force(
                self.kn,
                self.ks,
                input.inertial_mass,
                du,
                input.dt,
                fn_new,
                s.slipping,
            );
            if input.energies {
                s.dissipated.dashpot += fd.dot(du);
            }
            fd
        } else {
            Vector3::zeros()
        };
        ContactResponse {
            force: s.force + s.dashpot_force,
            moment: Vector3::zeros(),
            active: true,
            events,
        }
    }

    /// A point contact: no rotation in, no moment out; the inertial mass only with a dashpot.
    fn requirements(&self) -> Requirements {
        Requirements {
            inertial_mass: self.dashpot.is_on(),
            ..Requirements::NONE
        }
    }

    fn effective_stiffness(&self, _: &LinearState, _: &ContactGeometry) -> EffectiveStiffness {
        EffectiveStiffness {
            normal: dashpot_corrected(self.kn, self.dashpot.nratio),
            shear: dashpot_corrected(self.ks, self.dashpot.sratio),
            twist: 0.0,
            bend: 0.0,
        }
    }

    fn energies(&self, s: &LinearState) -> Energies {
        let mut e = Energies {
            slip: s.dissipated.slip,
            dashpot: s.dissipated.dashpot,
            breakage: s.dissipated.breakage,
            ..Energies::default()
        };
        if self.kn > 0.0 {
            e.strain += s.force.x * s.force.x / (2.0 * self.kn);
        }
        if self.ks > 0.0 {
            e.strain += (s.force.y * s.force.y + s.force.z * s.force.z) / (2.0 * self.ks);
        }
        e
    }

    fn bond_status(&self, _: &LinearState) -> BondStatus {
        BondStatus::Unbonded
    }

    fn area(&self, _: &ContactGeometry) -> Option<f64> {
        (self.user_area > 0.0).then_some(self.user_area)
    }

    fn current_response(&self, s: &LinearState) -> ContactResponse {
        ContactResponse {
            force: s.force + s.dashpot_force,
            moment: Vector3::zeros(),
            active: s.active,
            events: Events::NONE,
        }
    }

    fn is_active(&self, _: &LinearState, geometry: &ContactGeometry) -> bool {
        geometry.gap <= self.rgap
    }
}
