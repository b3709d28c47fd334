//! Parameters of one soft-bond contact, its property table, and range checks.

use crate::common::{BondSection, Dashpot, MomentLimitLaw, props};
use crate::linear::NormalUpdate;
use contact_api::{
    ContactEnds, ContactError, ContactGeometry, PropertySpec, PropertyValue, integer_in,
};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use super::NAME;
use super::state::SoftBondState;

/// Parameters of one soft-bond contact. `Default` gives PFC's defaults: zero stiffness, strength
/// and friction, absolute normal update, `sb_rmul = sb_bmul = sb_tmul = 1`, brittle (`ζ = 0`,
/// `γ = 0`), Jiang moment limits.
///
/// The friction angle is a [`FrictionAngle`], which keeps the angle and the tangent the law
/// uses together (the tangent is computed once, when the angle is set).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SoftBond {
    /// Normal stiffness per unit area `kn` (Pa/m), ≥ 0. Force stiffness `kn·A`, bending `kn·I`.
    pub kn: f64,
    /// Shear stiffness per unit area `ks` (Pa/m), ≥ 0. Force stiffness `ks·A`, twisting `ks·J`.
    pub ks: f64,
    /// Friction coefficient μ of the unbonded law (-), ≥ 0.
    pub fric: f64,
    /// Reference gap `rgap` (m): an unbonded contact is active when `gap ≤ rgap`.
    pub rgap: f64,
    /// Normal update of the unbonded law (`sb_mode`; 0 absolute, 1 incremental). Bonding sets it
    /// to incremental; a bonded contact is always incremental.
    pub mode: NormalUpdate,
    /// Tensile strength σc (Pa), ≥ 0 (`sb_ten`).
    pub ten: f64,
    /// Cohesion c (Pa), ≥ 0 (`sb_coh`).
    pub coh: f64,
    /// Friction angle φ of the bond shear strength (`sb_fa`).
    pub fa: FrictionAngle,
    /// Softening factor ζ (-), ≥ 0 (`sb_soft`): the envelope slope is `kn/ζ` (Pa/m).
    pub soft: f64,
    /// Softening cut γ (-), in [0, 1] (`sb_cut`): the bond breaks when `σ_env ≤ γ·σc`.
    pub cut: f64,
    /// Radius multiplier λ (-), > 0 (`sb_rmul`): `R̄ = λ·min(R1, R2)`.
    pub rmul: f64,
    /// Bending-friction multiplier λb (-), ≥ 0 (`sb_bmul`).
    pub bmul: f64,
    /// Twisting-friction multiplier λt (-), ≥ 0 (`sb_tmul`).
    pub tmul: f64,
    /// Fixed cross-section area (m²), ≥ 0; 0 = the geometric one (`user_area`).
    pub user_area: f64,
    /// Dashpots (`dp_nratio`, `dp_sratio`, `dp_mode`).
    pub dashpot: Dashpot,
    /// How the unbonded bending and twisting limits scale with `|Fn|` (not a PFC property).
    pub moment_law: MomentLimitLaw,
}

impl Default for SoftBond {
    fn default() -> Self {
        SoftBond {
            kn: 0.0,
            ks: 0.0,
            fric: 0.0,
            rgap: 0.0,
            mode: NormalUpdate::Absolute,
            ten: 0.0,
            coh: 0.0,
            fa: FrictionAngle::ZERO,
            soft: 0.0,
            cut: 0.0,
            rmul: 1.0,
            bmul: 1.0,
            tmul: 1.0,
            user_area: 0.0,
            dashpot: Dashpot::default(),
            moment_law: MomentLimitLaw::Jiang,
        }
    }
}

use crate::common::props::{ro, rw};

pub(super) const PROPS: &[PropertySpec] = &[
    rw(
        "kn",
        "Pa/m",
        "0",
        "[0, inf)",
        "normal stiffness per unit area",
    ),
    rw(
        "ks",
        "Pa/m",
        "0",
        "[0, inf)",
        "shear stiffness per unit area",
    ),
    rw(
        "fric",
        "-",
        "0",
        "[0, inf)",
        "friction coefficient (unbonded law)",
    ),
    rw(
        "rgap",
        "m",
        "0",
        "(-inf, inf)",
        "reference gap: unbonded contact active when gap <= rgap",
    ),
    rw(
        "sb_mode",
        "-",
        "0",
        "0 (absolute) or 1 (incremental)",
        "normal-force update mode; set to 1 by bonding",
    ),
    rw("sb_ten", "Pa", "0", "[0, inf)", "tensile strength sigma_c"),
    rw("sb_coh", "Pa", "0", "[0, inf)", "cohesion c"),
    rw(
        "sb_fa",
        "deg",
        "0",
        "[0, 90)",
        "friction angle phi of the bond shear strength",
    ),
    rw(
        "sb_soft",
        "-",
        "0",
        "[0, inf)",
        "softening factor zeta: envelope slope kn/zeta (0 = brittle)",
    ),
    rw(
        "sb_cut",
        "-",
        "0",
        "[0, 1]",
        "softening cut gamma: break when sigma_env <= gamma*sigma_c (1 = brittle)",
    ),
    rw(
        "sb_rmul",
        "-",
        "1",
        "(0, inf)",
        "radius multiplier lambda: R = lambda*min(R1, R2)",
    ),
    rw(
        "sb_bmul",
        "-",
        "1",
        "[0, inf)",
        "bending-friction multiplier lambda_b",
    ),
    rw(
        "sb_tmul",
        "-",
        "1",
        "[0, inf)",
        "twisting-friction multiplier lambda_t",
    ),
    rw(
        "user_area",
        "m^2",
        "0",
        "[0, inf)",
        "fixed cross-section area (0 = geometric)",
    ),
    rw(
        "dp_nratio",
        "-",
        "0",
        "[0, inf)",
        "normal critical-damping ratio",
    ),
    rw(
        "dp_sratio",
        "-",
        "0",
        "[0, inf)",
        "shear critical-damping ratio",
    ),
    rw(
        "dp_mode",
        "-",
        "0",
        "0..3 (0 full, 1 no tension, 2 slip cut, 3 both)",
        "dashpot mode",
    ),
    ro(
        "sb_sigma",
        "Pa",
        "max normal stress at the periphery Fn/A + |Mb|R/I, tension positive",
    ),
    ro(
        "sb_tau",
        "Pa",
        "max shear stress at the periphery |Fs|/A + |Mt|R/J",
    ),
    ro(
        "sb_shear",
        "Pa",
        "bond shear strength c - min(Fn/A, sigma_c)*tan(phi)",
    ),
    ro("sb_area", "m^2", "cross-section area A"),
    ro("sb_radius", "m", "cross-section radius R"),
    ro(
        "sb_state",
        "-",
        "bond state: 0 unbonded, 1 broken tension, 2 broken shear, 3 bonded, 4 softening",
    ),
    ro(
        "sb_force",
        "N",
        "spring force on end 1, contact frame (n, t1, t2), tension positive",
    ),
    ro(
        "sb_moment",
        "N*m",
        "spring moment on end 1, contact frame (twist, bend t1, bend t2)",
    ),
    ro(
        "sb_slip",
        "-",
        "1 while the shear force is on its friction limit",
    ),
    ro(
        "sb_slipb",
        "-",
        "1 while the bending moment is on its limit",
    ),
    ro(
        "sb_slipt",
        "-",
        "1 while the twisting moment is on its limit",
    ),
    ro("dp_force", "N", "dashpot force on end 1, contact frame"),
    ro("emod", "Pa", "effective modulus kn*L"),
    ro("kratio", "-", "kn/ks (0 when ks = 0)"),
    ro("sb_mcf", "-", "moment-contribution factor beta (always 1)"),
    ro(
        "sb_elong",
        "m",
        "elongation past the tensile peak at the critical point (softening)",
    ),
];

/// A friction angle φ in `[0°, 90°)` with its tangent, computed once.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrictionAngle {
    degrees: f64,
    tan: f64,
}

impl FrictionAngle {
    /// φ = 0.
    pub const ZERO: FrictionAngle = FrictionAngle {
        degrees: 0.0,
        tan: 0.0,
    };

    /// From degrees; errors (naming `sb_fa`) outside `[0, 90)` or for NaN.
    pub fn from_degrees(degrees: f64) -> Result<Self, ContactError> {
        if !(degrees.is_finite() && (0.0..90.0).contains(&degrees)) {
            return Err(ContactError::invalid(
                NAME,
                "sb_fa",
                degrees,
                "[0, 90) degrees",
            ));
        }
        Ok(FrictionAngle {
            degrees,
            tan: degrees.to_radians().tan(),
        })
    }

    /// φ (degrees).
    pub fn degrees(self) -> f64 {
        self.degrees
    }

    /// tan φ (-).
    #[inline]
    pub fn tan(self) -> f64 {
        self.tan
    }

    /// True when the stored tangent matches the angle (it always does unless deserialized from
    /// edited data).
    fn is_consistent(self) -> bool {
        let t = self.degrees.to_radians().tan();
        (self.tan - t).abs() <= 1e-12 * t.max(1.0)
    }
}

impl SoftBond {
    /// True when tension failure is brittle (`ζ = 0` or `γ ≥ 1`).
    #[inline]
    pub fn is_brittle(&self) -> bool {
        self.soft <= 0.0 || self.cut >= 1.0
    }

    /// The cross-section of a contact: `R̄ = λ·min(R1, R2)` (ball–facet `λ·R_ball`, faces the
    /// equal-area disk), or the disk of area `user_area` when set.
    #[inline]
    pub fn section(&self, geometry: &ContactGeometry) -> BondSection {
        BondSection::of(&geometry.ends, self.rmul, self.user_area)
    }

    /// Deformability length `L` (m): `R1 + R2` for two balls, `R_ball` against a facet, the
    /// lattice length for faces, `2R̄` when `user_area` is set.
    pub fn deformability_length(&self, geometry: &ContactGeometry) -> f64 {
        if self.user_area > 0.0 {
            return 2.0 * (self.user_area / PI).sqrt();
        }
        geometry.ends.deformability_length()
    }

    /// Envelope strength after a softening elongation `e` (m): `σc − (kn/ζ)·e` (Pa).
    #[inline]
    pub fn envelope(&self, e: f64) -> f64 {
        self.ten - self.kn / self.soft * e
    }

    /// Peripheral normal stress `σ = Fn/A + |Mb|·R̄/I` (Pa, tension positive) of a stored state.
    pub fn sigma(&self, s: &SoftBondState, sec: &BondSection) -> f64 {
        let inv_a = if sec.area > 0.0 { 1.0 / sec.area } else { 0.0 };
        let r_i = if sec.inertia > 0.0 {
            sec.radius / sec.inertia
        } else {
            0.0
        };
        s.force.x * inv_a + s.moment.y.hypot(s.moment.z) * r_i
    }

    /// Peripheral shear stress `τ = |Fs|/A + |Mt|·R̄/J` (Pa) of a stored state.
    pub fn tau(&self, s: &SoftBondState, sec: &BondSection) -> f64 {
        let inv_a = if sec.area > 0.0 { 1.0 / sec.area } else { 0.0 };
        let r_j = if sec.polar > 0.0 {
            sec.radius / sec.polar
        } else {
            0.0
        };
        s.force.y.hypot(s.force.z) * inv_a + s.moment.x.abs() * r_j
    }

    /// Shear strength `τc = c − min(Fn/A, σc)·tan φ` (Pa) for a normal force `fn_` (N).
    #[inline]
    pub fn shear_strength(&self, fn_: f64, inv_area: f64) -> f64 {
        self.coh - (fn_ * inv_area).min(self.ten) * self.fa.tan
    }

    pub(super) fn set(&mut self, name: &str, value: &PropertyValue) -> Result<(), ContactError> {
        let inf = f64::INFINITY;
        let pos = "[0, inf)";
        match name {
            "kn" => self.kn = finite_in(name, value, 0.0, inf, pos)?,
            "ks" => self.ks = finite_in(name, value, 0.0, inf, pos)?,
            "fric" => self.fric = finite_in(name, value, 0.0, inf, pos)?,
            "rgap" => self.rgap = finite_in(name, value, -inf, inf, "a finite length")?,
            "sb_mode" => {
                self.mode = match integer_in(NAME, name, value, 0, 1)? {
                    0 => NormalUpdate::Absolute,
                    _ => NormalUpdate::Incremental,
                }
            }
            "sb_ten" => self.ten = finite_in(name, value, 0.0, inf, pos)?,
            "sb_coh" => self.coh = finite_in(name, value, 0.0, inf, pos)?,
            "sb_fa" => {
                let x = finite_in(name, value, 0.0, inf, "[0, 90) degrees")?;
                self.fa = FrictionAngle::from_degrees(x)?
            }
            "sb_soft" => self.soft = finite_in(name, value, 0.0, inf, pos)?,
            "sb_cut" => self.cut = finite_in(name, value, 0.0, 1.0, "[0, 1]")?,
            "sb_rmul" => {
                let x = finite_in(name, value, 0.0, inf, "(0, inf)")?;
                if x <= 0.0 {
                    return Err(ContactError::invalid(NAME, name, value, "(0, inf)"));
                }
                self.rmul = x
            }
            "sb_bmul" => self.bmul = finite_in(name, value, 0.0, inf, pos)?,
            "sb_tmul" => self.tmul = finite_in(name, value, 0.0, inf, pos)?,
            "user_area" => self.user_area = finite_in(name, value, 0.0, inf, pos)?,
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

    pub(super) fn get(
        &self,
        s: &SoftBondState,
        geometry: &ContactGeometry,
        name: &str,
    ) -> Result<PropertyValue, ContactError> {
        let sec = || self.section(geometry);
        Ok(match name {
            "kn" => props::scalar(self.kn),
            "ks" => props::scalar(self.ks),
            "fric" => props::scalar(self.fric),
            "rgap" => props::scalar(self.rgap),
            "sb_mode" => props::scalar(match self.mode {
                NormalUpdate::Absolute => 0.0,
                NormalUpdate::Incremental => 1.0,
            }),
            "sb_ten" => props::scalar(self.ten),
            "sb_coh" => props::scalar(self.coh),
            "sb_fa" => props::scalar(self.fa.degrees),
            "sb_soft" => props::scalar(self.soft),
            "sb_cut" => props::scalar(self.cut),
            "sb_rmul" => props::scalar(self.rmul),
            "sb_bmul" => props::scalar(self.bmul),
            "sb_tmul" => props::scalar(self.tmul),
            "user_area" => props::scalar(self.user_area),
            "sb_sigma" => props::scalar(self.sigma(s, &sec())),
            "sb_tau" => props::scalar(self.tau(s, &sec())),
            "sb_shear" => {
                let a = sec().area;
                props::scalar(self.shear_strength(s.force.x, if a > 0.0 { 1.0 / a } else { 0.0 }))
            }
            "sb_area" => props::scalar(sec().area),
            "sb_radius" => props::scalar(sec().radius),
            "sb_state" => props::scalar(s.bond.code() as f64),
            "sb_force" => props::vector(&s.force),
            "sb_moment" => props::vector(&s.moment),
            "sb_slip" => props::flag(s.slip.shear),
            "sb_slipb" => props::flag(s.slip.bend),
            "sb_slipt" => props::flag(s.slip.twist),
            "dp_force" => props::vector(&s.dashpot_force),
            "emod" => props::scalar(self.kn * self.deformability_length(geometry)),
            "kratio" => props::scalar(if self.ks > 0.0 {
                self.kn / self.ks
            } else {
                0.0
            }),
            "sb_mcf" => props::scalar(1.0),
            "sb_elong" => props::scalar(s.soft_elongation),
            _ => match self.dashpot.get(name) {
                Some(v) => v,
                None => return Err(props::unknown(NAME, PROPS, name)),
            },
        })
    }

    pub(super) fn check(&self) -> Result<(), ContactError> {
        let inf = f64::INFINITY;
        let pos = "[0, inf)";
        props::check_field(NAME, "kn", self.kn, 0.0, inf, pos)?;
        props::check_field(NAME, "ks", self.ks, 0.0, inf, pos)?;
        props::check_field(NAME, "fric", self.fric, 0.0, inf, pos)?;
        props::check_field(NAME, "rgap", self.rgap, -inf, inf, "a finite length")?;
        props::check_field(NAME, "sb_ten", self.ten, 0.0, inf, pos)?;
        props::check_field(NAME, "sb_coh", self.coh, 0.0, inf, pos)?;
        let fa = self.fa.degrees;
        if !(fa.is_finite() && (0.0..90.0).contains(&fa)) {
            return Err(ContactError::invalid(NAME, "sb_fa", fa, "[0, 90) degrees"));
        }
        if !self.fa.is_consistent() {
            return Err(ContactError::invalid(
                NAME,
                "sb_fa",
                format!("{} with a stored tangent {}", fa, self.fa.tan),
                "a tangent consistent with the angle (build it with FrictionAngle::from_degrees)",
            ));
        }
        props::check_field(NAME, "sb_soft", self.soft, 0.0, inf, pos)?;
        props::check_field(NAME, "sb_cut", self.cut, 0.0, 1.0, "[0, 1]")?;
        if !(self.rmul.is_finite() && self.rmul > 0.0) {
            return Err(ContactError::invalid(
                NAME, "sb_rmul", self.rmul, "(0, inf)",
            ));
        }
        props::check_field(NAME, "sb_bmul", self.bmul, 0.0, inf, pos)?;
        props::check_field(NAME, "sb_tmul", self.tmul, 0.0, inf, pos)?;
        props::check_field(NAME, "user_area", self.user_area, 0.0, inf, pos)?;
        self.dashpot.validate(NAME)
    }

    /// The geometry is usable for a section (positive radii or area).
    pub(super) fn geometry_ok(ends: &ContactEnds) -> bool {
        ends.is_valid()
    }
}

/// A finite scalar in `[lo, hi]` (rejects infinities even when `hi` is infinite).
fn finite_in(
    name: &str,
    value: &PropertyValue,
    lo: f64,
    hi: f64,
    allowed: &str,
) -> Result<f64, ContactError> {
    match value {
        PropertyValue::Scalar(x) if x.is_finite() && *x >= lo && *x <= hi => Ok(*x),
        _ => Err(ContactError::invalid(NAME, name, value, allowed)),
    }
}
