//! Energies: what a contact stores and what it has dissipated, by mechanism.

use serde::{Deserialize, Serialize};

/// Energy bookkeeping of one contact (J).
///
/// `strain` is the elastic energy stored now (not accumulated). Every other field is a running
/// total since the contact was created. The balance a model keeps is
/// `work done on the contact = strain + total_dissipated()`, with the work integrated by the
/// trapezoidal rule over the spring forces and moments (`½(F_old + F_new)·du`), plus `dashpot`
/// for the viscous part (`F_d·du`, which is the dashpot's work by definition).
///
/// Frictional increments are booked as *trapezoidal work minus the change of stored energy*, so
/// the balance holds to round-off on every step whose law is smooth within the step. The balance
/// takes precedence over sign: on a step where the friction limit shrinks while the shear force
/// reverses by more than its elastic range, the trapezoid over-estimates the work returned and
/// the increment can be slightly negative; the running totals stay non-negative on monotone
/// loading. Steps with a kink inside them (a contact that touches or separates, a bond that
/// breaks) are not trapezoidal; models document their bound for such steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    /// Stored strain energy in the springs (J).
    pub strain: f64,
    /// Frictional shear-slip dissipation (J).
    pub slip: f64,
    /// Bending (rolling) friction dissipation (J).
    pub bending: f64,
    /// Twisting friction dissipation (J).
    pub twisting: f64,
    /// Viscous dashpot dissipation (J).
    pub dashpot: f64,
    /// Dissipation on softening or slip-weakening branches of a bond (J).
    pub softening: f64,
    /// Strain energy released when a bond broke or a force limit dropped the stored force (J).
    pub breakage: f64,
}

impl Energies {
    /// Sum of every dissipated mechanism (J).
    pub fn total_dissipated(&self) -> f64 {
        self.slip + self.bending + self.twisting + self.dashpot + self.softening + self.breakage
    }

    /// Named fields, for reports and CSV headers.
    pub fn named(&self) -> [(&'static str, f64); 7] {
        [
            ("energy_strain", self.strain),
            ("energy_slip", self.slip),
            ("energy_bending", self.bending),
            ("energy_twisting", self.twisting),
            ("energy_dashpot", self.dashpot),
            ("energy_softening", self.softening),
            ("energy_breakage", self.breakage),
        ]
    }
}

impl std::ops::AddAssign for Energies {
    /// Field by field: the energies of several contacts together.
    fn add_assign(&mut self, o: Energies) {
        self.strain += o.strain;
        self.slip += o.slip;
        self.bending += o.bending;
        self.twisting += o.twisting;
        self.dashpot += o.dashpot;
        self.softening += o.softening;
        self.breakage += o.breakage;
    }
}
