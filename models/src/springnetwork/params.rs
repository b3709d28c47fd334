//! Property table, named access and validation of [`SpringNetwork`].

use super::{NAME, Softening, SpringNetwork, SpringNetworkState};
use crate::common::{BondSection, props};
use crate::linear::NormalUpdate;
use contact_api::{
    Access, ContactError, ContactGeometry, PropertySpec, PropertyValue, integer_in, scalar_in,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// An angle given in degrees, with its tangent cached (the law needs `tan φ` every step).
///
/// The fields are private so the cached tangent always matches the angle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Angle {
    deg: f64,
    tan: f64,
}

impl Angle {
    /// From degrees. Validation (`[0, 90)`) happens in `validate` / `set_property`.
    pub fn from_degrees(deg: f64) -> Self {
        Angle {
            deg,
            tan: deg.to_radians().tan(),
        }
    }

    /// The angle (degrees).
    #[inline]
    pub fn degrees(&self) -> f64 {
        self.deg
    }

    /// Its tangent (-).
    #[inline]
    pub fn tan(&self) -> f64 {
        self.tan
    }
}

const fn rw(
    name: &'static str,
    unit: &'static str,
    default: &'static str,
    range: &'static str,
    description: &'static str,
) -> PropertySpec {
    PropertySpec {
        name,
        unit,
        default,
        range,
        access: Access::ReadWrite,
        description,
    }
}

const fn ro(name: &'static str, unit: &'static str, description: &'static str) -> PropertySpec {
    PropertySpec {
        name,
        unit,
        default: "-",
        range: "-",
        access: Access::ReadOnly,
        description,
    }
}

const INT01: &str = "an integer in [0, 1]";

pub(crate) const PROPS: &[PropertySpec] = &[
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
        "krot",
        "Pa/m",
        "[0, 0, 0]",
        "[0, inf) per component; a scalar, or [twist, bend, bend] with equal bending",
        "rotational stiffness per unit area: moments krot.x·J·dθt, krot.y·I·dθb",
    ),
    rw(
        "fric",
        "-",
        "0",
        "[0, inf)",
        "residual / unbonded friction coefficient (0 = tan sn_fa)",
    ),
    rw("sn_ten", "Pa", "0", "[0, inf)", "tensile strength σt"),
    rw("sn_coh", "Pa", "0", "[0, inf)", "cohesion c"),
    rw("sn_fa", "deg", "0", "[0, 90)", "bond friction angle φ"),
    rw(
        "sn_tendc",
        "m",
        "0",
        "[0, inf)",
        "critical elongation: m reaches 0 there (0 = none)",
    ),
    rw(
        "sn_tentab",
        "-, m",
        "[]",
        "rows [multiplier in [0, 1], distance >= 0], distances non-decreasing, below sn_tendc",
        "tension softening table (multiplier, elongation past the peak)",
    ),
    rw(
        "sn_cohdc",
        "m",
        "0",
        "[0, inf)",
        "critical plastic slip: m reaches 0 there (0 = none)",
    ),
    rw(
        "sn_cohtab",
        "-, m",
        "[]",
        "rows [multiplier in [0, 1], distance >= 0], distances non-decreasing, below sn_cohdc",
        "slip weakening table (multiplier, plastic slip)",
    ),
    rw("sn_cohres", "Pa", "0", "[0, inf)", "residual cohesion"),
    rw(
        "sn_heal",
        "-",
        "0",
        INT01,
        "1: a step without plastic slip restores the peak",
    ),
    rw("sn_dil", "deg", "0", "[0, 90)", "dilation angle ψ"),
    rw(
        "sn_dilzero",
        "m",
        "0",
        "[0, inf) (0 = no limit)",
        "plastic slip at which dilation stops",
    ),
    rw(
        "sn_pois",
        "-",
        "0",
        "[0, 0.5)",
        "Poisson's ratio of the correction",
    ),
    rw(
        "sn_non_diag",
        "-",
        "1",
        INT01,
        "1: normal and shear Poisson parts; 0: normal part only",
    ),
    rw(
        "sn_porp",
        "Pa",
        "0",
        "(-inf, inf)",
        "pore pressure in the failure checks (positive = pressure)",
    ),
    rw(
        "sn_mode",
        "-",
        "0",
        INT01,
        "unbonded normal update: 0 absolute, 1 incremental",
    ),
    rw(
        "sn_rmul",
        "-",
        "1",
        "(0, inf)",
        "radius multiplier (ball contacts)",
    ),
    rw(
        "sn_bmul",
        "-",
        "1",
        "[0, inf)",
        "bending friction multiplier",
    ),
    rw(
        "sn_tmul",
        "-",
        "1",
        "[0, inf)",
        "twisting friction multiplier",
    ),
    rw(
        "rgap",
        "m",
        "0",
        "(-inf, inf)",
        "reference gap: unbonded contact active when gap <= rgap",
    ),
    rw(
        "user_area",
        "m^2",
        "0",
        "[0, inf)",
        "fixed contact area (0 = geometric)",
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
        "an integer in [0, 3] (0 full, 1 no tension, 2 slip cut, 3 both)",
        "dashpot mode",
    ),
    ro(
        "sn_sigma",
        "Pa",
        "peripheral normal stress (Fn + F_Pn)/A + |Mb|R/I, tension positive",
    ),
    ro(
        "sn_tau",
        "Pa",
        "peripheral shear stress |Fs + F_Ps|/A + |Mt|R/J",
    ),
    ro(
        "sn_shear",
        "Pa",
        "current shear strength (S_peak intact, S(s) sliding, 0 unbonded)",
    ),
    ro("sn_sdisp", "m", "accumulated shear displacement magnitude"),
    ro(
        "sn_ndisp",
        "m",
        "accumulated normal displacement (opening positive)",
    ),
    ro(
        "sn_state",
        "-",
        "0 unbonded, 1 bonded, 2 softening, 3 broken tension, 4 broken shear, 5 sliding",
    ),
    ro("sn_force", "N", "spring force on end 1, contact frame"),
    ro(
        "sn_moment",
        "N·m",
        "spring moment on end 1 (twist, bend t1, bend t2)",
    ),
    ro(
        "sn_pois_force",
        "N",
        "Poisson force on end 1, contact frame",
    ),
    ro("sn_slip", "-", "1 while the shear force is on its limit"),
    ro(
        "sn_slipb",
        "-",
        "1 while the bending moment is on its limit",
    ),
    ro(
        "sn_slipt",
        "-",
        "1 while the twisting moment is on its limit",
    ),
    ro("sn_wslip", "m", "plastic slip s of the weakening law"),
    ro(
        "sn_elong",
        "m",
        "largest elongation past the tensile peak e_max",
    ),
    ro("dp_force", "N", "dashpot force on end 1, contact frame"),
    ro("emod", "Pa", "effective modulus kn·h"),
    ro("kratio", "-", "kn/ks (0 when ks = 0)"),
    ro("sn_area", "m^2", "contact area in use"),
    ro("sn_radius", "m", "equivalent section radius"),
];

fn table(name: &str, value: &PropertyValue) -> Result<Vec<[f64; 2]>, ContactError> {
    match value {
        PropertyValue::Table(rows) => Ok(rows.clone()),
        _ => Err(ContactError::invalid(
            NAME,
            name,
            value,
            "a table [[multiplier, distance], ...] (or [] for none)",
        )),
    }
}

fn angle(name: &str, value: &PropertyValue) -> Result<super::Angle, ContactError> {
    let d = scalar_in(NAME, name, value, 0.0, 90.0, "[0, 90) degrees")?;
    if d >= 90.0 {
        return Err(ContactError::invalid(NAME, name, value, "[0, 90) degrees"));
    }
    Ok(super::Angle::from_degrees(d))
}

fn krot_value(value: &PropertyValue) -> Result<Vector3<f64>, ContactError> {
    let ok = |x: f64| x.is_finite() && x >= 0.0;
    let allowed = "a scalar >= 0, or [twist, bend, bend] >= 0 with equal bending components";
    let v = match value {
        PropertyValue::Scalar(x) => Vector3::new(*x, *x, *x),
        PropertyValue::Vector(v) => Vector3::new(v[0], v[1], v[2]),
        PropertyValue::Table(_) => return Err(ContactError::invalid(NAME, "krot", value, allowed)),
    };
    if !(ok(v.x) && ok(v.y) && ok(v.z) && v.y == v.z) {
        return Err(ContactError::invalid(NAME, "krot", value, allowed));
    }
    Ok(v)
}

impl SpringNetwork {
    pub(crate) fn set(&mut self, name: &str, value: &PropertyValue) -> Result<(), ContactError> {
        let inf = f64::INFINITY;
        let nonneg = |v: &PropertyValue| scalar_in(NAME, name, v, 0.0, inf, "[0, inf)");
        match name {
            "kn" => self.kn = nonneg(value)?,
            "ks" => self.ks = nonneg(value)?,
            "krot" => self.krot = krot_value(value)?,
            "fric" => self.fric = nonneg(value)?,
            "sn_ten" => self.ten = nonneg(value)?,
            "sn_coh" => self.coh = nonneg(value)?,
            "sn_fa" => self.fa = angle(name, value)?,
            "sn_cohres" => self.cohres = nonneg(value)?,
            "sn_dil" => self.dil = angle(name, value)?,
            "sn_dilzero" => self.dilzero = nonneg(value)?,
            "sn_tendc" => {
                let d = nonneg(value)?;
                self.tension = self.tension.with_critical(NAME, name, d)?;
            }
            "sn_tentab" => {
                self.tension = self.tension.with_rows(NAME, name, &table(name, value)?)?
            }
            "sn_cohdc" => {
                let d = nonneg(value)?;
                self.cohesion = self.cohesion.with_critical(NAME, name, d)?;
            }
            "sn_cohtab" => {
                self.cohesion = self.cohesion.with_rows(NAME, name, &table(name, value)?)?
            }
            "sn_heal" => self.heal = integer_in(NAME, name, value, 0, 1)? == 1,
            "sn_pois" => {
                let p = scalar_in(NAME, name, value, 0.0, 0.5, "[0, 0.5)")?;
                if p >= 0.5 {
                    return Err(ContactError::invalid(NAME, name, value, "[0, 0.5)"));
                }
                self.pois = p;
            }
            "sn_non_diag" => self.non_diag = integer_in(NAME, name, value, 0, 1)? == 1,
            "sn_porp" => self.porp = scalar_in(NAME, name, value, -inf, inf, "a finite stress")?,
            "sn_mode" => {
                self.mode = match integer_in(NAME, name, value, 0, 1)? {
                    0 => NormalUpdate::Absolute,
                    _ => NormalUpdate::Incremental,
                }
            }
            "sn_rmul" => {
                let r = scalar_in(NAME, name, value, 0.0, inf, "(0, inf)")?;
                if r <= 0.0 {
                    return Err(ContactError::invalid(NAME, name, value, "(0, inf)"));
                }
                self.rmul = r;
            }
            "sn_bmul" => self.bmul = nonneg(value)?,
            "sn_tmul" => self.tmul = nonneg(value)?,
            "rgap" => self.rgap = scalar_in(NAME, name, value, -inf, inf, "a finite length")?,
            "user_area" => self.user_area = nonneg(value)?,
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

    /// Lattice length `h` of a contact (m): the faces' length, else `R1 + R2` (ball–facet `R`).
    pub fn lattice_length(geometry: &ContactGeometry) -> f64 {
        geometry.ends.deformability_length()
    }

    /// Cross-section of a contact (area, radius, second moments).
    #[inline]
    pub fn section(&self, geometry: &ContactGeometry) -> BondSection {
        BondSection::of(&geometry.ends, self.rmul, self.user_area)
    }

    /// Friction coefficient of the residual and unbonded laws: `fric`, or `tan φ` when 0.
    #[inline]
    pub fn mu(&self) -> f64 {
        if self.fric > 0.0 {
            self.fric
        } else {
            self.fa.tan()
        }
    }

    pub(crate) fn get(
        &self,
        s: &SpringNetworkState,
        geometry: &ContactGeometry,
        name: &str,
    ) -> Result<PropertyValue, ContactError> {
        use props::{flag, scalar, vector};
        Ok(match name {
            "kn" => scalar(self.kn),
            "ks" => scalar(self.ks),
            "krot" => vector(&self.krot),
            "fric" => scalar(self.fric),
            "sn_ten" => scalar(self.ten),
            "sn_coh" => scalar(self.coh),
            "sn_fa" => scalar(self.fa.degrees()),
            "sn_tendc" => scalar(self.tension.critical()),
            "sn_tentab" => PropertyValue::Table(self.tension.rows().to_vec()),
            "sn_cohdc" => scalar(self.cohesion.critical()),
            "sn_cohtab" => PropertyValue::Table(self.cohesion.rows().to_vec()),
            "sn_cohres" => scalar(self.cohres),
            "sn_heal" => flag(self.heal),
            "sn_dil" => scalar(self.dil.degrees()),
            "sn_dilzero" => scalar(self.dilzero),
            "sn_pois" => scalar(self.pois),
            "sn_non_diag" => flag(self.non_diag),
            "sn_porp" => scalar(self.porp),
            "sn_mode" => flag(self.mode == NormalUpdate::Incremental),
            "sn_rmul" => scalar(self.rmul),
            "sn_bmul" => scalar(self.bmul),
            "sn_tmul" => scalar(self.tmul),
            "rgap" => scalar(self.rgap),
            "user_area" => scalar(self.user_area),
            "sn_sigma" => scalar(self.stresses(s, &self.section(geometry)).0),
            "sn_tau" => scalar(self.stresses(s, &self.section(geometry)).1),
            "sn_shear" => scalar(self.stresses(s, &self.section(geometry)).2),
            "sn_sdisp" => scalar(s.sdisp),
            "sn_ndisp" => scalar(s.ndisp),
            "sn_state" => scalar(s.code() as f64),
            "sn_force" => vector(&s.force),
            "sn_moment" => vector(&s.moment),
            "sn_pois_force" => vector(&s.pois_force),
            "sn_slip" => flag(s.slip_flags.shear),
            "sn_slipb" => flag(s.slip_flags.bend),
            "sn_slipt" => flag(s.slip_flags.twist),
            "sn_wslip" => scalar(s.slip),
            "sn_elong" => scalar(s.elong_max),
            "dp_force" => vector(&s.dashpot_force),
            "emod" => scalar(self.kn * Self::lattice_length(geometry)),
            "kratio" => scalar(if self.ks > 0.0 {
                self.kn / self.ks
            } else {
                0.0
            }),
            "sn_area" => scalar(self.section(geometry).area),
            "sn_radius" => scalar(self.section(geometry).radius),
            _ => match self.dashpot.get(name) {
                Some(v) => v,
                None => return Err(props::unknown(NAME, PROPS, name)),
            },
        })
    }

    pub(crate) fn check(&self) -> Result<(), ContactError> {
        let inf = f64::INFINITY;
        let nonneg = |name: &str, x: f64| props::check_field(NAME, name, x, 0.0, inf, "[0, inf)");
        nonneg("kn", self.kn)?;
        nonneg("ks", self.ks)?;
        krot_value(&props::vector(&self.krot))?;
        nonneg("fric", self.fric)?;
        nonneg("sn_ten", self.ten)?;
        nonneg("sn_coh", self.coh)?;
        nonneg("sn_cohres", self.cohres)?;
        nonneg("sn_dilzero", self.dilzero)?;
        nonneg("sn_bmul", self.bmul)?;
        nonneg("sn_tmul", self.tmul)?;
        nonneg("user_area", self.user_area)?;
        for (name, a) in [("sn_fa", self.fa), ("sn_dil", self.dil)] {
            if a != super::Angle::from_degrees(a.degrees()) {
                return Err(ContactError::invalid(
                    NAME,
                    name,
                    a.degrees(),
                    "[0, 90) degrees",
                ));
            }
            angle(name, &props::scalar(a.degrees()))?;
        }
        if !(self.pois.is_finite() && (0.0..0.5).contains(&self.pois)) {
            return Err(ContactError::invalid(
                NAME, "sn_pois", self.pois, "[0, 0.5)",
            ));
        }
        if !(self.rmul.is_finite() && self.rmul > 0.0) {
            return Err(ContactError::invalid(
                NAME, "sn_rmul", self.rmul, "(0, inf)",
            ));
        }
        props::check_field(NAME, "sn_porp", self.porp, -inf, inf, "a finite stress")?;
        props::check_field(NAME, "rgap", self.rgap, -inf, inf, "a finite length")?;
        for (name, s) in [("sn_tentab", &self.tension), ("sn_cohtab", &self.cohesion)] {
            Softening::new(NAME, name, s.rows(), s.critical())?;
            if !s.is_consistent(NAME) {
                return Err(ContactError::invalid(
                    NAME,
                    name,
                    "a compiled curve",
                    "the curve of its rows",
                ));
            }
        }
        self.dashpot.validate(NAME)
    }
}
