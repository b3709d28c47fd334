//! The per-step law and the [`ContactModel`] implementation.

use super::params::PROPS;
use super::{NAME, Phase, PoissonInput, SpringNetwork, SpringNetworkState, plastic_increment};
use crate::common::activation::contact_fraction;
use crate::common::friction::slip_work_scalar;
use crate::common::unbonded::{apply_limits, strain_energy};
use crate::common::{
    BondSection, FrictionLimits, SectionStiffness, SlipFlags, cap_vector, slip_work,
};
use crate::linear::NormalUpdate;
use contact_api::{
    BondStatus, ContactError, ContactGeometry, ContactModel, ContactResponse, EffectiveStiffness,
    Energies, Events, Method, PropertySpec, PropertyValue, Requirements, StepInput,
    dashpot_corrected,
};
use nalgebra::{Vector2, Vector3};
use std::f64::consts::PI;

/// `√(a² + b²)` without `hypot`'s overflow guard (several times slower; the inputs are forces,
/// moments and displacements far from 1e154).
#[inline]
fn mag(a: f64, b: f64) -> f64 {
    (a * a + b * b).sqrt()
}

#[inline]
fn yz(v: &Vector3<f64>) -> Vector2<f64> {
    Vector2::new(v.y, v.z)
}

/// Section of a given area (the same formulas `BondSection::of` uses for every kind of end).
#[inline]
pub(crate) fn section_of_area(area: f64) -> BondSection {
    let mut s = BondSection::disk((area / PI).sqrt());
    s.area = area;
    s
}

/// Trapezoidal work minus change of stored energy of every spring component over one step.
#[inline]
fn dissipation(
    k: &SectionStiffness,
    f0: &Vector3<f64>,
    m0: &Vector3<f64>,
    f1: &Vector3<f64>,
    m1: &Vector3<f64>,
    du: &Vector3<f64>,
    dth: &Vector3<f64>,
) -> f64 {
    slip_work_scalar(f0.x, f1.x, du.x, k.normal)
        + slip_work(&yz(f0), &yz(f1), &yz(du), k.shear)
        + slip_work_scalar(m0.x, m1.x, dth.x, k.twist)
        + slip_work(&yz(m0), &yz(m1), &yz(dth), k.bend)
}

fn slip_events(events: &mut Events, was: bool, now: bool) {
    if now && !was {
        events.insert(Events::SLIP_STARTED);
    } else if was && !now {
        events.insert(Events::SLIP_STOPPED);
    }
}

impl SpringNetwork {
    /// Spring stiffnesses in force units for a section: `kn·A`, `ks·A`, `krot.y·I`, `krot.x·J`.
    #[inline]
    pub fn stiffness(&self, sec: &BondSection) -> SectionStiffness {
        SectionStiffness {
            normal: self.kn * sec.area,
            shear: self.ks * sec.area,
            bend: self.krot.y * sec.inertia,
            twist: self.krot.x * sec.polar,
        }
    }

    /// Adds the dilation of a plastic slip `plastic` (m) to the normal spring force.
    #[inline]
    fn dilate(&self, s: &mut SpringNetworkState, f: &mut Vector3<f64>, kn_a: f64, plastic: f64) {
        let t = self.dil.tan();
        if t > 0.0 {
            let ds = if self.dilzero > 0.0 {
                plastic.min((self.dilzero - s.slip_total).max(0.0))
            } else {
                plastic
            };
            f.x -= kn_a * t * ds;
            s.dil_disp += t * ds;
        }
        s.slip_total += plastic;
    }

    /// Full failure: a new frictional surface with zero force, moments and Poisson force.
    #[allow(clippy::too_many_arguments)]
    fn break_bond(
        &self,
        s: &mut SpringNetworkState,
        input: &StepInput,
        k: &SectionStiffness,
        f0: &Vector3<f64>,
        m0: &Vector3<f64>,
        phase: Phase,
        mut events: Events,
    ) -> ContactResponse {
        let z = Vector3::zeros();
        s.dissipated.breakage += dissipation(k, f0, m0, &z, &z, &input.du, &input.dtheta);
        slip_events(&mut events, s.slip_flags.shear, false);
        events.insert(if phase == Phase::BrokenTension {
            Events::BOND_BROKE_TENSION
        } else {
            Events::BOND_BROKE_SHEAR
        });
        *s = SpringNetworkState {
            phase,
            active: input.geometry.gap <= self.rgap,
            area: s.area,
            ndisp: s.ndisp,
            sdisp: s.sdisp,
            dissipated: s.dissipated,
            ..Default::default()
        };
        ContactResponse {
            force: z,
            moment: z,
            active: s.active,
            events,
        }
    }

    #[inline(always)]
    fn step_bonded(
        &self,
        s: &mut SpringNetworkState,
        input: &StepInput,
        ctx: &PoissonInput,
        sec: &BondSection,
        k: &SectionStiffness,
    ) -> ContactResponse {
        let (du, dth) = (&input.du, &input.dtheta);
        let (f0, m0) = (s.force, s.moment);
        let mut events = Events::NONE;
        let a = sec.area;
        let inv_a = 1.0 / a;
        // R/I and R/J = R/(2I) of the disk.
        let r_i = sec.radius / sec.inertia;
        let r_j = 0.5 * r_i;

        let fp = if self.pois > 0.0 {
            ctx.force(self.pois, a, self.non_diag)
        } else {
            Vector3::zeros()
        };
        let mut f = f0 + Vector3::new(k.normal * du.x, k.shear * du.y, k.shear * du.z);
        let mut m = m0
            + Vector3::new(
                self.krot.x * sec.polar * dth.x,
                self.krot.y * sec.inertia * dth.y,
                self.krot.z * sec.inertia * dth.z,
            );
        s.ndisp += du.x;
        s.sdisp += mag(du.y, du.z);

        let mut plastic = 0.0;
        let mut twist_capped = false;
        // True when a limit changed a spring force this step (elastic steps dissipate nothing).
        let mut inelastic = false;
        if !input.elastic_only {
            // Tension first.
            if s.softening {
                s.elong += du.x;
                s.elong_max = s.elong_max.max(s.elong);
            }
            let sigma = (f.x + fp.x) * inv_a + mag(m.y, m.z) * r_i + self.porp;
            if !s.softening && sigma > self.ten {
                if self.tension.is_none() {
                    return self.break_bond(s, input, k, &f0, &m0, Phase::BrokenTension, events);
                }
                s.softening = true;
                events.insert(Events::SOFTENING_STARTED);
                s.elong = if self.kn > 0.0 {
                    (sigma - self.ten) / self.kn
                } else {
                    0.0
                };
                s.elong_max = s.elong;
            }
            if s.softening {
                let mult = self.tension.at(s.elong_max);
                if mult <= 0.0 {
                    return self.break_bond(s, input, k, &f0, &m0, Phase::BrokenTension, events);
                }
                let cap = mult * self.ten;
                if sigma > cap {
                    f.x -= (sigma - cap) * a;
                    inelastic = true;
                }
            }

            // Shear.
            let sn = (f.x + fp.x) * inv_a + self.porp;
            let peak = (self.coh - sn * self.fa.tan()).max(0.0);
            let mut fs_tot = Vector2::new(f.y + fp.y, f.z + fp.z);
            let twist = m.x.abs() * r_j;
            let tau = fs_tot.norm() * inv_a + twist;
            if !s.sliding && tau > peak {
                if self.cohesion.is_none() && self.cohres <= 0.0 {
                    return self.break_bond(s, input, k, &f0, &m0, Phase::BrokenShear, events);
                }
                s.sliding = true;
                s.slip = 0.0;
                events.insert(Events::SOFTENING_STARTED);
            }
            if s.sliding {
                let res = (self.cohres - sn * self.mu()).max(0.0);
                let strength = self.weakened(peak, res, s.slip);
                if tau > strength {
                    let ds = if self.cohesion.is_none() {
                        if self.ks > 0.0 {
                            (tau - res) / self.ks
                        } else {
                            0.0
                        }
                    } else {
                        plastic_increment(
                            self.cohesion.curve(),
                            s.slip,
                            tau,
                            self.ks,
                            res,
                            peak - res,
                        )
                    };
                    let target = self.weakened(peak, res, s.slip + ds);
                    let trial_mag = fs_tot.norm();
                    if target < twist {
                        m.x = (target / r_j).copysign(m.x);
                        twist_capped = true;
                    }
                    cap_vector(&mut fs_tot, ((target - twist) * a).max(0.0));
                    f.y = fs_tot.x - fp.y;
                    f.z = fs_tot.y - fp.z;
                    plastic = if k.shear > 0.0 {
                        (trial_mag - fs_tot.norm()) / k.shear
                    } else {
                        mag(du.y, du.z)
                    };
                    s.slip += plastic;
                    inelastic = true;
                } else if self.heal {
                    s.sliding = false;
                    s.slip = 0.0;
                }
            }
            if plastic > 0.0 {
                self.dilate(s, &mut f, k.normal, plastic);
            }
        }

        if inelastic {
            s.dissipated.softening += dissipation(k, &f0, &m0, &f, &m, du, dth);
        }
        let slipping = plastic > 0.0;
        if slipping != s.slip_flags.shear {
            slip_events(&mut events, s.slip_flags.shear, slipping);
        }
        s.slip_flags = SlipFlags {
            shear: slipping,
            bend: false,
            twist: twist_capped,
        };
        s.force = f;
        s.moment = m;
        s.pois_force = fp;
        s.active = true;
        s.dashpot_force = self.dashpot_force(s, input, k, f.x, slipping);
        ContactResponse {
            force: f + fp + s.dashpot_force,
            moment: m,
            active: true,
            events,
        }
    }

    /// Shear strength of a sliding bond (Pa): `S_res + m_c(s)·(S_peak − S_res)`, with `m_c ≡ 0`
    /// when no weakening curve is given (residual at once).
    #[inline]
    fn sliding_strength(&self, peak: f64, sn: f64, slip: f64) -> f64 {
        self.weakened(peak, (self.cohres - sn * self.mu()).max(0.0), slip)
    }

    /// `S_res + m_c(s)·(S_peak − S_res)` for given peak and residual strengths (Pa).
    #[inline]
    fn weakened(&self, peak: f64, res: f64, slip: f64) -> f64 {
        if self.cohesion.is_none() {
            res
        } else {
            res + (peak - res) * self.cohesion.at(slip)
        }
    }

    /// Peripheral normal stress σ, shear stress τ and current shear strength (Pa) of a state
    /// on a section (the `sn_sigma`, `sn_tau`, `sn_shear` reports).
    pub fn stresses(&self, s: &SpringNetworkState, sec: &BondSection) -> (f64, f64, f64) {
        if sec.area.is_nan() || sec.area <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let total = s.force + s.pois_force;
        let r_i = sec.radius / sec.inertia;
        let sigma = total.x / sec.area + mag(s.moment.y, s.moment.z) * r_i;
        let tau = mag(total.y, total.z) / sec.area + s.moment.x.abs() * 0.5 * r_i;
        let strength = if s.is_bonded() {
            let sn = total.x / sec.area + self.porp;
            let peak = (self.coh - sn * self.fa.tan()).max(0.0);
            if s.sliding {
                self.sliding_strength(peak, sn, s.slip)
            } else {
                peak
            }
        } else {
            0.0
        };
        (sigma, tau, strength)
    }

    #[inline]
    fn dashpot_force(
        &self,
        s: &mut SpringNetworkState,
        input: &StepInput,
        k: &SectionStiffness,
        spring_normal: f64,
        slipping: bool,
    ) -> Vector3<f64> {
        if !self.dashpot.is_on() {
            return Vector3::zeros();
        }
        let fd = self.dashpot.force(
            k.normal,
            k.shear,
            input.inertial_mass,
            &input.du,
            input.dt,
            spring_normal,
            slipping,
        );
        s.dissipated.dashpot += fd.dot(&input.du);
        fd
    }

    fn step_unbonded(
        &self,
        s: &mut SpringNetworkState,
        input: &StepInput,
        sec: &BondSection,
        k: &SectionStiffness,
    ) -> ContactResponse {
        let (du, dth) = (&input.du, &input.dtheta);
        let (f0, m0) = (s.force, s.moment);
        let mut events = Events::NONE;
        let overlap = self.rgap - input.geometry.gap;
        s.ndisp += du.x;
        s.sdisp += mag(du.y, du.z);
        if overlap < 0.0 {
            let z = Vector3::zeros();
            s.dissipated.breakage += dissipation(k, &f0, &m0, &z, &z, du, dth);
            slip_events(&mut events, s.slip_flags.shear, false);
            s.force = z;
            s.moment = z;
            s.pois_force = z;
            s.dashpot_force = z;
            s.slip_flags = SlipFlags::default();
            s.active = false;
            s.dil_disp = 0.0;
            return ContactResponse {
                events,
                ..Default::default()
            };
        }
        if !s.active {
            events.insert(Events::ACTIVATED);
        }
        let c = contact_fraction(s.active, overlap, du.x);
        let fn_new = match self.mode {
            NormalUpdate::Absolute => -k.normal * (overlap + s.dil_disp),
            NormalUpdate::Incremental => f0.x + c * k.normal * du.x,
        };
        let mut f = Vector3::new(
            fn_new.min(0.0),
            f0.y + c * k.shear * du.y,
            f0.z + c * k.shear * du.z,
        );
        let mut m = m0
            + Vector3::new(
                self.krot.x * sec.polar * dth.x,
                self.krot.y * sec.inertia * dth.y,
                self.krot.z * sec.inertia * dth.z,
            ) * c;
        let mut plastic = 0.0;
        let flags = if input.elastic_only {
            s.dissipated.breakage += dissipation(k, &f0, &m0, &f, &m, du, dth);
            SlipFlags::default()
        } else {
            let trial = mag(f.y, f.z);
            let limits = FrictionLimits {
                mu: self.mu(),
                bmul: self.bmul,
                tmul: self.tmul,
                law: self.moment_law,
            };
            let flags = apply_limits(
                &limits,
                sec.radius,
                k,
                &f0,
                &m0,
                du,
                dth,
                &mut f,
                &mut m,
                &mut s.dissipated,
            );
            if flags.shear && k.shear > 0.0 {
                plastic = (trial - mag(f.y, f.z)) / k.shear;
            }
            if c < 1.0 {
                // Activation step: the springs saw only the part `c·du` of the motion; the
                // rest of the trapezoidal work of the parts that are not on a limit (those book
                // their own dissipation) is booked here so the balance stays exact.
                let d = &mut s.dissipated.breakage;
                if !flags.shear {
                    *d += slip_work(&yz(&f0), &yz(&f), &yz(du), k.shear);
                }
                if !flags.bend {
                    *d += slip_work(&yz(&m0), &yz(&m), &yz(dth), k.bend);
                }
                if !flags.twist {
                    *d += slip_work_scalar(m0.x, m.x, dth.x, k.twist);
                }
            }
            if plastic > 0.0 {
                self.dilate(s, &mut f, k.normal, plastic);
                s.dissipated.slip += slip_work_scalar(f0.x, f.x, du.x, k.normal);
            } else {
                s.dissipated.breakage += slip_work_scalar(f0.x, f.x, du.x, k.normal);
            }
            flags
        };
        slip_events(&mut events, s.slip_flags.shear, flags.shear);
        s.slip_flags = flags;
        s.force = f;
        s.moment = m;
        s.pois_force = Vector3::zeros();
        s.active = true;
        s.dashpot_force = self.dashpot_force(s, input, k, f.x, flags.shear);
        ContactResponse {
            force: f + s.dashpot_force,
            moment: m,
            active: true,
            events,
        }
    }
}

impl ContactModel for SpringNetwork {
    type State = SpringNetworkState;
    type Context = PoissonInput;
    const NAME: &'static str = NAME;

    fn description() -> &'static str {
        "Spring network (RBSN): per-area normal/shear/rotational springs kn, ks, krot (Pa/m), \
         Poisson correction from the two blocks' mean stress, tension softening (sn_tendc, \
         sn_tentab), shear failure with slip weakening (sn_cohdc, sn_cohtab), healing, dilation; \
         broken bonds become frictional surfaces"
    }

    fn properties() -> &'static [PropertySpec] {
        PROPS
    }

    fn set_property(&mut self, name: &str, value: &PropertyValue) -> Result<(), ContactError> {
        self.set(name, value)
    }

    fn property(
        &self,
        state: &SpringNetworkState,
        geometry: &ContactGeometry,
        name: &str,
    ) -> Result<PropertyValue, ContactError> {
        self.get(state, geometry, name)
    }

    fn validate(&self) -> Result<(), ContactError> {
        self.check()
    }

    fn apply_method(
        &mut self,
        state: &mut SpringNetworkState,
        geometry: &ContactGeometry,
        method: &Method,
    ) -> Result<(), ContactError> {
        self.apply(state, geometry, method)
    }

    #[inline]
    fn step(
        &self,
        s: &mut SpringNetworkState,
        input: &StepInput,
        ctx: &PoissonInput,
    ) -> ContactResponse {
        let sec = self.section(&input.geometry);
        let k = self.stiffness(&sec);
        s.area = sec.area;
        if s.phase == Phase::Bonded {
            self.step_bonded(s, input, ctx, &sec, &k)
        } else {
            self.step_unbonded(s, input, &sec, &k)
        }
    }

    /// Moments, rotations and the block-stress context (Poisson correction); the inertial
    /// mass only with a dashpot. The energy bookkeeping runs only on slip, softening and
    /// breakage steps, so it is kept whatever `StepInput::energies` says.
    fn requirements(&self) -> Requirements {
        Requirements {
            inertial_mass: self.dashpot.is_on(),
            context: true,
            ..Requirements::ALL
        }
    }

    fn effective_stiffness(
        &self,
        _: &SpringNetworkState,
        geometry: &ContactGeometry,
    ) -> EffectiveStiffness {
        let k = self.stiffness(&self.section(geometry));
        EffectiveStiffness {
            normal: dashpot_corrected(k.normal, self.dashpot.nratio),
            shear: dashpot_corrected(k.shear, self.dashpot.sratio),
            twist: k.twist,
            bend: k.bend,
        }
    }

    fn energies(&self, s: &SpringNetworkState) -> Energies {
        let mut e = s.dissipated;
        e.strain = if s.area > 0.0 {
            strain_energy(
                &self.stiffness(&section_of_area(s.area)),
                &s.force,
                &s.moment,
            )
        } else {
            0.0
        };
        e
    }

    fn bond_status(&self, s: &SpringNetworkState) -> BondStatus {
        match s.phase {
            Phase::Unbonded => BondStatus::Unbonded,
            Phase::Bonded if s.sliding => BondStatus::Sliding,
            Phase::Bonded if s.softening => BondStatus::Softening,
            Phase::Bonded => BondStatus::Bonded,
            Phase::BrokenTension => BondStatus::BrokenTension,
            Phase::BrokenShear => BondStatus::BrokenShear,
        }
    }

    fn area(&self, geometry: &ContactGeometry) -> Option<f64> {
        Some(self.section(geometry).area)
    }

    fn current_response(&self, s: &SpringNetworkState) -> ContactResponse {
        ContactResponse {
            force: s.force + s.pois_force + s.dashpot_force,
            moment: s.moment,
            active: s.active,
            events: Events::NONE,
        }
    }

    fn is_active(&self, s: &SpringNetworkState, geometry: &ContactGeometry) -> bool {
        s.is_bonded() || geometry.gap <= self.rgap
    }
}
