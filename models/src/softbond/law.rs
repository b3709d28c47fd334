//! The per-step law: bonded springs with strength checks and softening, the unbonded
//! friction-limited law, breakage, dashpots.

use super::SoftBond;
use super::state::{BondState, SoftBondState};
use crate::common::activation::contact_fraction;
use crate::common::unbonded::{self, FrictionLimits, SectionStiffness, SlipFlags};
use crate::common::{BondSection, DashpotMode, slip_work};
use crate::linear::NormalUpdate;
use contact_api::{ContactResponse, Energies, Events, StepInput};
use nalgebra::{Vector2, Vector3};

/// Section quantities the law needs each step.
#[derive(Debug, Clone, Copy)]
pub(super) struct Section {
    pub sec: BondSection,
    pub k: SectionStiffness,
    /// `1/A` (1/m²), 0 for an empty section.
    pub inv_area: f64,
    /// `R̄/I` (1/m³), 0 for an empty section.
    pub r_over_i: f64,
    /// `R̄/J` (1/m³), 0 for an empty section.
    pub r_over_j: f64,
}

impl SoftBond {
    /// Section and stiffnesses in force units for the given cross-section.
    #[inline]
    pub(super) fn section_quantities(&self, sec: BondSection) -> Section {
        // One division: for a disk `R/I = 4/(A·R)`, `R/J = 2/(A·R)`, `1/A = R/(A·R)`.
        let ar = sec.area * sec.radius;
        let d = if ar > 0.0 { 1.0 / ar } else { 0.0 };
        Section {
            sec,
            k: SectionStiffness {
                normal: self.kn * sec.area,
                shear: self.ks * sec.area,
                bend: self.kn * sec.inertia,
                twist: self.ks * sec.polar,
            },
            inv_area: d * sec.radius,
            r_over_i: 4.0 * d,
            r_over_j: 2.0 * d,
        }
    }

    #[inline]
    fn friction_limits(&self) -> FrictionLimits {
        FrictionLimits {
            mu: self.fric,
            bmul: self.bmul,
            tmul: self.tmul,
            law: self.moment_law,
        }
    }

    /// One step; see the module docs for the law.
    #[inline(always)]
    pub(super) fn law(&self, s: &mut SoftBondState, input: &StepInput) -> ContactResponse {
        let sec = self.section(&input.geometry);
        let q = self.section_quantities(sec);
        if s.section != sec {
            s.section = sec;
        }
        let mut events = if s.bond.is_bonded() {
            self.bonded_step(s, input, &q)
        } else {
            match self.unbonded_step(s, input, &q) {
                Some(ev) => ev,
                None => {
                    return ContactResponse {
                        events: self.separate(s, &q),
                        ..Default::default()
                    };
                }
            }
        };
        if !s.active {
            // Broke this step while the unbonded law says the contact is open.
            events.insert(self.separate(s, &q));
            return ContactResponse {
                events,
                ..Default::default()
            };
        }
        s.dashpot_force = if self.dashpot.is_on() {
            let mut dp = self.dashpot;
            if s.bond.is_bonded() {
                // A bond carries tension: the no-tension restriction applies to unbonded
                // contacts only (including one whose bond broke in this step).
                dp.mode = match dp.mode {
                    DashpotMode::NoTension => DashpotMode::Full,
                    DashpotMode::NoTensionSlipCut => DashpotMode::SlipCut,
                    m => m,
                };
            }
            let fd = dp.force(
                q.k.normal,
                q.k.shear,
                input.inertial_mass,
                &input.du,
                input.dt,
                s.force.x,
                s.slip.shear,
            );
            s.dissipated.dashpot += fd.dot(&input.du);
            fd
        } else {
            Vector3::zeros()
        };
        ContactResponse {
            force: s.force + s.dashpot_force,
            moment: s.moment,
            active: true,
            events,
        }
    }

    /// Unbonded (never bonded, broken, or unbonded) step. Returns `None` when the contact is
    /// open (`gap > rgap`); the caller then clears it.
    #[inline]
    fn unbonded_step(
        &self,
        s: &mut SoftBondState,
        input: &StepInput,
        q: &Section,
    ) -> Option<Events> {
        let overlap = self.rgap - input.geometry.gap;
        if overlap < 0.0 {
            return None;
        }
        let mut events = Events::NONE;
        let du = &input.du;
        // Fraction of the step spent in contact, on the step the contact closes.
        if !s.active {
            events.insert(Events::ACTIVATED);
        }
        let c = contact_fraction(s.active, overlap, du.x);
        let du_c = du * c;
        let dth_c = input.dtheta * c;
        let fn_new = match self.mode {
            NormalUpdate::Absolute => -q.k.normal * overlap,
            NormalUpdate::Incremental => s.force.x + q.k.normal * du_c.x,
        }
        .min(0.0);
        let mut force = Vector3::new(
            fn_new,
            s.force.y + q.k.shear * du_c.y,
            s.force.z + q.k.shear * du_c.z,
        );
        let mut moment =
            s.moment + Vector3::new(q.k.twist * dth_c.x, q.k.bend * dth_c.y, q.k.bend * dth_c.z);
        let was_slipping = s.slip.shear;
        let flags = if input.elastic_only {
            SlipFlags::default()
        } else {
            unbonded::apply_limits(
                &self.friction_limits(),
                q.sec.radius,
                &q.k,
                &s.force,
                &s.moment,
                &du_c,
                &dth_c,
                &mut force,
                &mut moment,
                &mut s.dissipated,
            )
        };
        slip_events(&mut events, was_slipping, flags.shear);
        s.slip = flags;
        s.force = force;
        s.moment = moment;
        s.active = true;
        Some(events)
    }

    /// Clears an open unbonded contact: its stored strain energy is lost (`breakage`).
    #[inline]
    pub(super) fn separate(&self, s: &mut SoftBondState, q: &Section) -> Events {
        let mut events = Events::NONE;
        s.dissipated.breakage += unbonded::strain_energy(&q.k, &s.force, &s.moment);
        if s.slip.shear {
            events.insert(Events::SLIP_STOPPED);
        }
        s.force = Vector3::zeros();
        s.moment = Vector3::zeros();
        s.dashpot_force = Vector3::zeros();
        s.slip = SlipFlags::default();
        s.active = false;
        events
    }

    /// Bonded or softening step: elastic trial, tension check (softening or brittle break),
    /// then shear check.
    #[inline]
    fn bonded_step(&self, s: &mut SoftBondState, input: &StepInput, q: &Section) -> Events {
        let du = &input.du;
        let dth = &input.dtheta;
        let mut events = Events::NONE;
        let mut force =
            s.force + Vector3::new(q.k.normal * du.x, q.k.shear * du.y, q.k.shear * du.z);
        let mut moment =
            s.moment + Vector3::new(q.k.twist * dth.x, q.k.bend * dth.y, q.k.bend * dth.z);
        s.active = true;
        if input.elastic_only {
            s.force = force;
            s.moment = moment;
            return events;
        }

        // Tension.
        let mb_abs = (moment.y * moment.y + moment.z * moment.z).sqrt();
        let sigma = force.x * q.inv_area + mb_abs * q.r_over_i;
        if s.bond == BondState::Softening || (sigma >= self.ten && sigma > 0.0) {
            match self.tension(s, input, q, force, moment, sigma, mb_abs) {
                Ok((ev, f, m)) => {
                    events.insert(ev);
                    force = f;
                    moment = m;
                }
                Err(ev) => return ev,
            }
        }

        // Shear.
        let tau_c = self.shear_strength(force.x, q.inv_area);
        let tau = (force.y * force.y + force.z * force.z).sqrt() * q.inv_area
            + moment.x.abs() * q.r_over_j;
        if (tau >= tau_c && tau > 0.0) || tau_c < 0.0 {
            return events | self.break_bond(s, input, q, force, moment, BondState::BrokenShear);
        }
        s.force = force;
        s.moment = moment;
        events
    }

    /// Tension beyond the intact strength, or a softening bond: brittle breakage, entry into
    /// softening, the elongation update and the cap onto the envelope. `Err` carries the events
    /// of a breakage (the step is then complete).
    #[cold]
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn tension(
        &self,
        s: &mut SoftBondState,
        input: &StepInput,
        q: &Section,
        mut force: Vector3<f64>,
        mut moment: Vector3<f64>,
        sigma: f64,
        mb_abs: f64,
    ) -> Result<(Events, Vector3<f64>, Vector3<f64>), Events> {
        let du = &input.du;
        let dth = &input.dtheta;
        let mut events = Events::NONE;
        let mut entered = false;
        if s.bond == BondState::Bonded {
            if self.is_brittle() {
                return Err(self.break_bond(s, input, q, force, moment, BondState::BrokenTension));
            }
            entered = true;
            events.insert(Events::SOFTENING_STARTED);
            s.bond = BondState::Softening;
            // The overshoot past the peak within this step, as an elongation.
            let e = if self.kn > 0.0 {
                (sigma - self.ten) / self.kn
            } else {
                0.0
            };
            s.soft_elongation = e;
            s.soft_elongation_max = e;
        }
        if !entered {
            // Elongation increment at the critical point R̄·(n × b̂), b̂ = Mb/|Mb|.
            let bend = if mb_abs > 0.0 {
                q.sec.radius * (dth.y * moment.y + dth.z * moment.z) / mb_abs
            } else {
                0.0
            };
            s.soft_elongation += du.x + bend;
            if s.soft_elongation > s.soft_elongation_max {
                s.soft_elongation_max = s.soft_elongation;
            }
        }
        let cap = self.envelope(s.soft_elongation_max);
        if cap <= self.cut * self.ten {
            return Err(
                events | self.break_bond(s, input, q, force, moment, BondState::BrokenTension)
            );
        }
        if sigma > cap {
            let old_f = s.force;
            let old_m = s.moment;
            if force.x >= 0.0 {
                // Scale the normal force and the bending moment together: keeps the shape of
                // the linear stress distribution over the section.
                let f = cap / sigma;
                force.x *= f;
                moment.y *= f;
                moment.z *= f;
            } else {
                // Keep the compression, scale the bending part only.
                let f = (cap - force.x * q.inv_area) / (mb_abs * q.r_over_i);
                moment.y *= f;
                moment.z *= f;
            }
            s.dissipated.softening += softening_work(q, &old_f, &old_m, &force, &moment, du, dth);
        }
        Ok((events, force, moment))
    }

    /// Breaks the bond with the current trial force and moment: applies the unbonded limits in
    /// the same step (tensile normal force to 0) and books the strain energy they release as
    /// `breakage`.
    #[cold]
    #[inline(never)]
    pub(super) fn break_bond(
        &self,
        s: &mut SoftBondState,
        input: &StepInput,
        q: &Section,
        mut force: Vector3<f64>,
        mut moment: Vector3<f64>,
        mode: BondState,
    ) -> Events {
        let before = unbonded::strain_energy(&q.k, &force, &moment);
        force.x = force.x.min(0.0);
        let mut scratch = Energies::default();
        let (old_f, old_m) = (force, moment);
        let flags = unbonded::apply_limits(
            &self.friction_limits(),
            q.sec.radius,
            &q.k,
            &old_f,
            &old_m,
            &Vector3::zeros(),
            &Vector3::zeros(),
            &mut force,
            &mut moment,
            &mut scratch,
        );
        let after = unbonded::strain_energy(&q.k, &force, &moment);
        s.dissipated.breakage += (before - after).max(0.0);
        s.force = force;
        s.moment = moment;
        s.bond = mode;
        s.soft_elongation = 0.0;
        s.soft_elongation_max = 0.0;
        s.active = input.geometry.gap <= self.rgap;
        s.slip = if s.active {
            flags
        } else {
            SlipFlags::default()
        };
        let mut events = if mode == BondState::BrokenShear {
            Events::BOND_BROKE_SHEAR
        } else {
            Events::BOND_BROKE_TENSION
        };
        slip_events(&mut events, false, s.slip.shear);
        events
    }
}

#[inline]
fn slip_events(events: &mut Events, was: bool, now: bool) {
    if now && !was {
        events.insert(Events::SLIP_STARTED);
    } else if was && !now {
        events.insert(Events::SLIP_STOPPED);
    }
}

/// Work not stored by the normal and bending springs over a capped softening step
/// (trapezoidal rule, as [`slip_work`]): the softening dissipation increment (J).
fn softening_work(
    q: &Section,
    old_f: &Vector3<f64>,
    old_m: &Vector3<f64>,
    f: &Vector3<f64>,
    m: &Vector3<f64>,
    du: &Vector3<f64>,
    dth: &Vector3<f64>,
) -> f64 {
    let normal = if q.k.normal > 0.0 {
        0.5 * (old_f.x + f.x) * (du.x - (f.x - old_f.x) / q.k.normal)
    } else {
        0.0
    };
    normal
        + slip_work(
            &Vector2::new(old_m.y, old_m.z),
            &Vector2::new(m.y, m.z),
            &Vector2::new(dth.y, dth.z),
            q.k.bend,
        )
}
