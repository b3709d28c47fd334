//! Viscous dashpots in parallel with the springs (PFC `dp_nratio`, `dp_sratio`, `dp_mode`).

use contact_api::{ContactError, PropertyValue, integer_in, scalar_in};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Which restrictions apply to the dashpot forces (PFC `dp_mode`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DashpotMode {
    /// 0: full normal and shear dashpots.
    #[default]
    Full,
    /// 1: the normal dashpot may not make the total normal force tensile.
    NoTension,
    /// 2: the shear dashpot is off while the contact slips.
    SlipCut,
    /// 3: both 1 and 2.
    NoTensionSlipCut,
}

impl DashpotMode {
    /// PFC integer code.
    pub fn code(self) -> i64 {
        match self {
            DashpotMode::Full => 0,
            DashpotMode::NoTension => 1,
            DashpotMode::SlipCut => 2,
            DashpotMode::NoTensionSlipCut => 3,
        }
    }

    /// From the PFC integer code.
    pub fn from_code(c: i64) -> Option<Self> {
        Some(match c {
            0 => DashpotMode::Full,
            1 => DashpotMode::NoTension,
            2 => DashpotMode::SlipCut,
            3 => DashpotMode::NoTensionSlipCut,
            _ => return None,
        })
    }

    fn no_tension(self) -> bool {
        matches!(self, DashpotMode::NoTension | DashpotMode::NoTensionSlipCut)
    }

    fn slip_cut(self) -> bool {
        matches!(self, DashpotMode::SlipCut | DashpotMode::NoTensionSlipCut)
    }
}

/// Dashpot parameters: critical-damping ratios and mode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Dashpot {
    /// Normal critical-damping ratio β_n (-), ≥ 0.
    pub nratio: f64,
    /// Shear critical-damping ratio β_s (-), ≥ 0.
    pub sratio: f64,
    /// Mode (`dp_mode`).
    pub mode: DashpotMode,
}

impl Dashpot {
    /// True when either ratio is non-zero.
    #[inline]
    pub fn is_on(&self) -> bool {
        self.nratio > 0.0 || self.sratio > 0.0
    }

    /// Dashpot force on end 1 (N), contact frame, tension positive: `F_d = c·du/dt` with
    /// `c = 2β√(m·k)`. `kn`, `ks` are the spring stiffnesses in force units (N/m), `m` the
    /// inertial mass (kg), `spring_normal` the spring's normal force (for the no-tension mode)
    /// and `slipping` the shear-slip flag (for the slip-cut mode).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn force(
        &self,
        kn: f64,
        ks: f64,
        mass: f64,
        du: &Vector3<f64>,
        dt: f64,
        spring_normal: f64,
        slipping: bool,
    ) -> Vector3<f64> {
        let cn = 2.0 * self.nratio * (mass * kn).sqrt();
        let cs = 2.0 * self.sratio * (mass * ks).sqrt();
        let mut fdn = cn * du.x / dt;
        if self.mode.no_tension() && spring_normal + fdn > 0.0 {
            fdn = -spring_normal;
        }
        let (fdy, fdz) = if self.mode.slip_cut() && slipping {
            (0.0, 0.0)
        } else {
            (cs * du.y / dt, cs * du.z / dt)
        };
        Vector3::new(fdn, fdy, fdz)
    }

    /// Sets `dp_nratio`, `dp_sratio` or `dp_mode`; returns `Ok(false)` for other names.
    pub fn set(
        &mut self,
        model: &'static str,
        name: &str,
        value: &PropertyValue,
    ) -> Result<bool, ContactError> {
        match name {
            "dp_nratio" => {
                self.nratio = scalar_in(model, name, value, 0.0, f64::INFINITY, "[0, inf)")?
            }
            "dp_sratio" => {
                self.sratio = scalar_in(model, name, value, 0.0, f64::INFINITY, "[0, inf)")?
            }
            "dp_mode" => {
                let c = integer_in(model, name, value, 0, 3)?;
                self.mode = DashpotMode::from_code(c).expect("range checked");
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// Reads `dp_nratio`, `dp_sratio`, `dp_mode`; `None` for other names.
    pub fn get(&self, name: &str) -> Option<PropertyValue> {
        Some(PropertyValue::Scalar(match name {
            "dp_nratio" => self.nratio,
            "dp_sratio" => self.sratio,
            "dp_mode" => self.mode.code() as f64,
            _ => return None,
        }))
    }

    /// Checks the stored values.
    pub fn validate(&self, model: &'static str) -> Result<(), ContactError> {
        crate::common::props::check_field(
            model,
            "dp_nratio",
            self.nratio,
            0.0,
            f64::INFINITY,
            "[0, inf)",
        )?;
        crate::common::props::check_field(
            model,
            "dp_sratio",
            self.sratio,
            0.0,
            f64::INFINITY,
            "[0, inf)",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn critical_damping_coefficient() {
        let d = Dashpot {
            nratio: 0.5,
            sratio: 0.25,
            mode: DashpotMode::Full,
        };
        let f = d.force(
            4e6,
            1e6,
            0.01,
            &Vector3::new(-1e-6, 2e-6, 0.0),
            1e-6,
            -1.0,
            false,
        );
        // c_n = 2·0.5·√(0.01·4e6) = 200; v_n = -1 m/s → -200 N (compressive while approaching).
        assert_relative_eq!(f.x, -200.0, max_relative = 1e-14);
        // c_s = 2·0.25·√(0.01·1e6) = 50; v_s = 2 m/s → 100 N.
        assert_relative_eq!(f.y, 100.0, max_relative = 1e-14);
    }

    #[test]
    fn modes_cut_tension_and_slip() {
        let du = Vector3::new(1e-6, 1e-6, 0.0);
        let mut d = Dashpot {
            nratio: 1.0,
            sratio: 1.0,
            mode: DashpotMode::NoTension,
        };
        let f = d.force(1e6, 1e6, 1.0, &du, 1e-6, -10.0, true);
        assert_eq!(f.x, 10.0); // total normal = spring + dashpot = 0, not tensile
        assert!(f.y > 0.0);
        d.mode = DashpotMode::SlipCut;
        let f = d.force(1e6, 1e6, 1.0, &du, 1e-6, -10.0, true);
        assert_eq!(f.y, 0.0);
        assert!(f.x > 10.0);
        d.mode = DashpotMode::NoTensionSlipCut;
        let f = d.force(1e6, 1e6, 1.0, &du, 1e-6, -10.0, true);
        assert_eq!((f.x, f.y), (10.0, 0.0));
    }
}
