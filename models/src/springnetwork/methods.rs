//! Methods: compute-stiffness, assign-stiffness, bond, unbond, area.

use super::law::section_of_area;
use super::{NAME, Phase, SpringNetwork, SpringNetworkState};
use crate::linear::NormalUpdate;
use contact_api::{ContactError, ContactGeometry, ContactModel, Method};
use nalgebra::Vector3;

impl SpringNetwork {
    /// Drops the stored strain energy of `s` into `breakage` and resets it to a stress-free
    /// contact in `phase` (the new-surface rule).
    fn reset(&self, s: &mut SpringNetworkState, geometry: &ContactGeometry, phase: Phase) {
        let mut dissipated = s.dissipated;
        dissipated.breakage += self.energies(s).strain;
        let area = if s.area > 0.0 {
            s.area
        } else {
            self.section(geometry).area
        };
        *s = SpringNetworkState {
            phase,
            active: phase == Phase::Bonded || geometry.gap <= self.rgap,
            area,
            ndisp: s.ndisp,
            sdisp: s.sdisp,
            dissipated,
            ..Default::default()
        };
    }

    pub(crate) fn apply(
        &mut self,
        s: &mut SpringNetworkState,
        geometry: &ContactGeometry,
        method: &Method,
    ) -> Result<(), ContactError> {
        let not_applicable = |reason: String| ContactError::MethodNotApplicable {
            model: NAME,
            method: method.name(),
            reason,
        };
        match *method {
            Method::ComputeStiffness { emod, poisson } => {
                if !(emod.is_finite() && emod > 0.0) {
                    return Err(ContactError::invalid(NAME, "emod", emod, "(0, inf)"));
                }
                if !(poisson.is_finite() && (0.0..0.5).contains(&poisson)) {
                    return Err(ContactError::invalid(NAME, "poisson", poisson, "[0, 0.5)"));
                }
                if !geometry.ends.is_valid() {
                    return Err(not_applicable(format!(
                        "contact ends {:?} must have a positive lattice length and area",
                        geometry.ends
                    )));
                }
                let h = Self::lattice_length(geometry);
                self.kn = emod / h;
                self.ks = self.kn;
                self.krot = Vector3::new(self.ks, self.kn, self.kn);
                self.pois = poisson;
                self.mode = NormalUpdate::Incremental;
                Ok(())
            }
            Method::AssignStiffness { kn, kratio } => {
                if !(kn.is_finite() && kn >= 0.0) {
                    return Err(ContactError::invalid(NAME, "kn", kn, "[0, inf)"));
                }
                if !(kratio.is_finite() && kratio > 0.0) {
                    return Err(ContactError::invalid(NAME, "kratio", kratio, "(0, inf)"));
                }
                self.kn = kn;
                self.ks = kn / kratio;
                self.krot = Vector3::zeros();
                self.pois = 0.0;
                self.mode = NormalUpdate::Incremental;
                Ok(())
            }
            Method::Bond { gap } => {
                if gap.contains(geometry.gap) {
                    if !geometry.ends.is_valid() {
                        return Err(not_applicable(format!(
                            "contact ends {:?} must have positive radii/area",
                            geometry.ends
                        )));
                    }
                    self.reset(s, geometry, Phase::Bonded);
                    s.area = self.section(geometry).area;
                    self.mode = NormalUpdate::Incremental;
                }
                Ok(())
            }
            Method::Unbond { gap } => {
                if s.is_bonded() && gap.contains(geometry.gap) {
                    self.reset(s, geometry, Phase::Unbonded);
                }
                Ok(())
            }
            Method::FreezeArea => {
                if !geometry.ends.is_valid() {
                    return Err(not_applicable(format!(
                        "contact ends {:?} must have positive radii/area",
                        geometry.ends
                    )));
                }
                let a = self.section(geometry).area;
                self.user_area = a;
                if s.area <= 0.0 {
                    s.area = section_of_area(a).area;
                }
                Ok(())
            }
            Method::Deformability { .. } => Err(ContactError::UnsupportedMethod {
                model: NAME,
                method: method.name(),
            }),
        }
    }
}
