//! Methods: deformability, bond, unbond, freeze area.

use super::state::{BondState, SoftBondState};
use super::{NAME, SoftBond};
use crate::linear::NormalUpdate;
use contact_api::{ContactError, ContactGeometry, Method, StepInput};
use nalgebra::Vector3;

impl SoftBond {
    pub(super) fn method(
        &mut self,
        s: &mut SoftBondState,
        geometry: &ContactGeometry,
        method: &Method,
    ) -> Result<(), ContactError> {
        let not_applicable = |reason: String| ContactError::MethodNotApplicable {
            model: NAME,
            method: method.name(),
            reason,
        };
        match *method {
            Method::Deformability { emod, kratio } => {
                if !(emod.is_finite() && emod > 0.0) {
                    return Err(ContactError::invalid(NAME, "emod", emod, "(0, inf) Pa"));
                }
                if !(kratio.is_finite() && kratio >= 0.0) {
                    return Err(ContactError::invalid(NAME, "kratio", kratio, "[0, inf)"));
                }
                if !Self::geometry_ok(&geometry.ends) {
                    return Err(not_applicable(format!(
                        "contact ends {:?} must have positive radii/area",
                        geometry.ends
                    )));
                }
                self.kn = emod / self.deformability_length(geometry);
                self.ks = if kratio > 0.0 { self.kn / kratio } else { 0.0 };
                Ok(())
            }
            Method::Bond { gap } => {
                if gap.low.is_nan() || gap.high.is_nan() || gap.low > gap.high {
                    return Err(ContactError::invalid(
                        NAME,
                        "gap",
                        format!("[{}, {}]", gap.low, gap.high),
                        "an interval [low, high] with low <= high",
                    ));
                }
                if gap.contains(geometry.gap) && !s.bond.is_bonded() {
                    s.bond = BondState::Bonded;
                    s.force = Vector3::zeros();
                    s.moment = Vector3::zeros();
                    s.dashpot_force = Vector3::zeros();
                    s.soft_elongation = 0.0;
                    s.soft_elongation_max = 0.0;
                    s.slip = Default::default();
                    s.active = true;
                    s.section = self.section(geometry);
                    self.mode = NormalUpdate::Incremental;
                }
                Ok(())
            }
            Method::Unbond { gap } => {
                if gap.low.is_nan() || gap.high.is_nan() || gap.low > gap.high {
                    return Err(ContactError::invalid(
                        NAME,
                        "gap",
                        format!("[{}, {}]", gap.low, gap.high),
                        "an interval [low, high] with low <= high",
                    ));
                }
                if gap.contains(geometry.gap) && s.bond != BondState::Unbonded {
                    if s.bond.is_bonded() {
                        // Like a breakage at zero increment: the unbonded limits apply now.
                        let q = self.section_quantities(self.section(geometry));
                        let input =
                            StepInput::new(*geometry, Vector3::zeros(), Vector3::zeros(), 1.0);
                        let (f, m) = (s.force, s.moment);
                        self.break_bond(s, &input, &q, f, m, BondState::Unbonded);
                        if !s.active {
                            self.separate(s, &q);
                        }
                    }
                    s.bond = BondState::Unbonded;
                }
                Ok(())
            }
            Method::FreezeArea => {
                if !Self::geometry_ok(&geometry.ends) && self.user_area <= 0.0 {
                    return Err(not_applicable(format!(
                        "contact ends {:?} have no area",
                        geometry.ends
                    )));
                }
                if self.user_area <= 0.0 {
                    self.user_area = self.section(geometry).area;
                }
                Ok(())
            }
            _ => Err(ContactError::UnsupportedMethod {
                model: NAME,
                method: method.name(),
            }),
        }
    }
}
