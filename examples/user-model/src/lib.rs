//! # A Hertz–Mindlin contact model for bondlab, written outside bondlab
//!
//! The most used law of granular DEM (LAMMPS `granular hertz/material … mindlin`, LIGGGHTS
//! `hertz`, YADE, EDEM, Rocky): a nonlinear elastic normal force from Hertz's theory of two
//! elastic spheres, a tangential spring whose stiffness follows Mindlin's no-slip solution, a
//! Coulomb slider, an optional rolling resistance and optional viscous dashpots.
//!
//! It is an ordinary user crate: it implements [`contact_api::ContactModel`], describes itself
//! to the conformance suite in [`conformance_subject`], and its binary (`hertz-bondlab`) is
//! bondlab's command line with this model registered (`src/main.rs`).
//!
//! ## Conventions
//! Contact frame `(n, t1, t2)`, `n` from end 1 to end 2; forces and moments are those **on end
//! 1**, **tension positive**, so a compressed contact reports `force.x < 0`. SI units.
//!
//! ## Material and geometry
//! Both ends are of one material with Young's modulus `E` (`hz_emod`, Pa) and Poisson's ratio
//! `ν` (`hz_poiss`, -); a wall facet counts as the same material.
//! * effective modulus `E* = E / (2(1 − ν²))` (Pa), shear modulus `G = E / (2(1 + ν))`,
//!   effective shear modulus `G* = G / (2(2 − ν))` (Pa);
//! * effective radius `R* = R1·R2/(R1 + R2)` for two balls, `R` against a facet (m) (two faces
//!   use the equal-area disk radius `√(A/π)`);
//! * overlap `δ = −gap` (m): the contact is active when `δ ≥ 0`.
//!
//! ## Law, per step
//! 1. Normal (Hertz), from the current overlap (no history):
//!    `Fn = −(4/3)·E*·√R*·δ^{3/2}` (N, compression negative), tangent stiffness
//!    `kn = dFn/dδ = 2·E*·√(R*·δ)` (N/m), radius of the contact area `a = √(R*·δ)`.
//! 2. Tangential (Mindlin, incremental): `kt = 8·G*·√(R*·δ)` (N/m) at the end of the step,
//!    `Fs ← Fs + kt·c·Δu_s`, where `c` ∈ (0, 1] is the fraction of the step spent in contact on
//!    the step the contact closes (1 otherwise). The stored shear force is not rescaled when
//!    the overlap shrinks; the Coulomb limit bounds it as the contact opens.
//! 3. Coulomb: if `|Fs| > μ·|Fn|` (`fric`), `Fs` is scaled back onto the limit and the contact
//!    slips.
//! 4. Rolling resistance (when `rr_fric = μr > 0`, PFC's `rrlinear` form): a bending spring
//!    `kr = kt·R*²` (N·m/rad), `M ← M + kr·c·Δθ_bend` (bending components only, twist zero),
//!    capped at `|M| ≤ μr·R*·|Fn|` (N·m).
//! 5. Dashpots (`dp_nratio` β_n, `dp_sratio` β_s, `dp_mode` 0–3, bondlab's
//!    [`models::common::Dashpot`]): `F_d = 2β√(m·k)·Δu/Δt` with the tangent stiffnesses `kn`,
//!    `kt` of this step, the PFC/LAMMPS-style viscous damping that gives a restitution
//!    coefficient nearly independent of the impact speed.
//!
//! The returned force is `F = (Fn, Fs) + F_d`; the moment is `(0, M)`.
//!
//! ## Energies (J)
//! `strain` is the exact stored energy: Hertz `(8/15)·E*·√R*·δ^{5/2} = (2/5)·|Fn|·δ`, plus
//! `|Fs|²/(2·kt)` and `|M|²/(2·kr)`. The trapezoidal work of a step
//! `½(F_old + F_new)·Δu + ½(M_old + M_new)·Δθ` (the suite's measure) differs from the change
//! of that energy by three terms, booked so that `work = strain + dissipated` holds to
//! round-off on every step:
//! * Coulomb slip, and the stored shear energy a change of `kt` at fixed `Fs` releases (the
//!   microslip of the Mindlin annulus; ≥ 0 while the contact closes), go to `slip`;
//! * the trapezoidal residue of the nonlinear normal spring, `O(Δδ³)` per step (relative size
//!   about `(Δδ/δ)²/16`; ≥ 0 while the contact closes, since `Fn(δ)` is convex; either sign
//!   on unloading), also goes to `slip`;
//! * rolling slip and the change of `kr` go to `bending`; `dashpot` takes `F_d·Δu`;
//! * when the contact opens (`δ < 0`) the energy still stored goes to `breakage`.
//!
//! ## Timestep
//! [`ContactModel::effective_stiffness`] reports the tangent stiffnesses `kn`, `kt` (and `kr`)
//! at the current overlap, dashpot-corrected (`k/(√(1+β²) − β)²`). They grow as `√δ`, so a
//! contact that closes further within a recompute interval is stiffer than the estimate: the
//! solver's safety factor covers that.
//!
//! ```
//! use contact_api::{ContactGeometry, ContactModel, StepInput};
//! use hertz_mindlin::Hertz;
//! use nalgebra::Vector3;
//!
//! let m = Hertz { emod: 1e9, poisson: 0.25, ..Default::default() };
//! let (r, delta) = (1e-3, 1e-6);
//! let g = ContactGeometry::balls(r, r).with_gap(-delta);
//! let mut s = Default::default();
//! let out = m.step(&mut s, &StepInput::new(g, Vector3::new(-delta, 0.0, 0.0), Vector3::zeros(), 1e-7), &());
//! let (e_star, r_star) = (1e9 / (2.0 * (1.0 - 0.25f64.powi(2))), r / 2.0);
//! let hertz = -4.0 / 3.0 * e_star * r_star.sqrt() * delta.powf(1.5);
//! assert!((out.force.x - hertz).abs() <= 1e-12 * hertz.abs());
//! ```

use contact_api::{
    Access, BondStatus, ContactEnds, ContactError, ContactGeometry, ContactModel, ContactResponse,
    EffectiveStiffness, Energies, Events, Method, PropertySpec, PropertyValue, StepInput,
    dashpot_corrected, scalar_in,
};
use harness::conformance::Subject;
use models::common::activation::contact_fraction;
use models::common::dashpot::DashpotMode;
use models::common::{Dashpot, cap_vector, props};
use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;
use serde::{Deserialize, Serialize};

const NAME: &str = "hertz";

/// Parameters of one Hertz–Mindlin contact. `Default`: `E = 1e9 Pa`, `ν = 0.25`, `μ = 0.5`,
/// no rolling resistance, no dashpots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hertz {
    /// Young's modulus `E` of the particle material (Pa), > 0 (`hz_emod`).
    pub emod: f64,
    /// Poisson's ratio `ν` (-), in [0, 0.5] (`hz_poiss`).
    pub poisson: f64,
    /// Sliding friction coefficient `μ` (-), ≥ 0 (`fric`).
    pub fric: f64,
    /// Rolling resistance coefficient `μr` (-), ≥ 0; 0 switches rolling resistance off
    /// (`rr_fric`).
    pub rr_fric: f64,
    /// Viscous dashpots (`dp_nratio`, `dp_sratio`, `dp_mode`), off by default.
    pub dashpot: Dashpot,
}

impl Default for Hertz {
    fn default() -> Self {
        Hertz {
            emod: 1e9,
            poisson: 0.25,
            fric: 0.5,
            rr_fric: 0.0,
            dashpot: Dashpot::default(),
        }
    }
}

/// History of one Hertz–Mindlin contact.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct HertzState {
    /// Spring force on end 1 (N), contact frame, tension positive (`x ≤ 0`).
    pub force: Vector3<f64>,
    /// Rolling-resistance moment on end 1 (N·m), contact frame (twist `x` always 0).
    pub moment: Vector3<f64>,
    /// Dashpot force on end 1 (N), contact frame.
    pub dashpot_force: Vector3<f64>,
    /// True while the Coulomb limit is active.
    pub slipping: bool,
    /// True while the rolling limit is active.
    pub rolling: bool,
    /// True when the contact was active at the end of the last step.
    pub active: bool,
    /// Stored energy at the end of the last step (J): normal, shear, rolling.
    pub stored: [f64; 3],
    /// Accumulated dissipation (J); `strain` unused (see [`Hertz::energies`]).
    pub dissipated: Energies,
}

const PROPS: &[PropertySpec] = &[
    PropertySpec {
        name: "hz_emod",
        unit: "Pa",
        default: "1e9",
        range: "(0, inf)",
        access: Access::ReadWrite,
        description: "Young's modulus E of the particle material",
    },
    PropertySpec {
        name: "hz_poiss",
        unit: "-",
        default: "0.25",
        range: "[0, 0.5]",
        access: Access::ReadWrite,
        description: "Poisson's ratio",
    },
    PropertySpec {
        name: "fric",
        unit: "-",
        default: "0.5",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "sliding friction coefficient",
    },
    PropertySpec {
        name: "rr_fric",
        unit: "-",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "rolling resistance coefficient (0: off); limit rr_fric*R*|Fn|",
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
        name: "hz_force",
        unit: "N",
        default: "[0, 0, 0]",
        range: "-",
        access: Access::ReadOnly,
        description: "spring force on end 1, contact frame, tension positive",
    },
    PropertySpec {
        name: "hz_slip",
        unit: "-",
        default: "0",
        range: "0 or 1",
        access: Access::ReadOnly,
        description: "1 while sliding",
    },
    PropertySpec {
        name: "rr_moment",
        unit: "N*m",
        default: "[0, 0, 0]",
        range: "-",
        access: Access::ReadOnly,
        description: "rolling-resistance moment on end 1, contact frame",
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
        name: "hz_kn",
        unit: "N/m",
        default: "-",
        range: "-",
        access: Access::ReadOnly,
        description: "normal tangent stiffness 2 E* sqrt(R* delta) at the current gap",
    },
    PropertySpec {
        name: "hz_ks",
        unit: "N/m",
        default: "-",
        range: "-",
        access: Access::ReadOnly,
        description: "Mindlin tangential stiffness 8 G* sqrt(R* delta) at the current gap",
    },
    PropertySpec {
        name: "hz_estar",
        unit: "Pa",
        default: "-",
        range: "-",
        access: Access::ReadOnly,
        description: "effective modulus E* = E/(2(1-nu^2))",
    },
    PropertySpec {
        name: "hz_gstar",
        unit: "Pa",
        default: "-",
        range: "-",
        access: Access::ReadOnly,
        description: "effective shear modulus G* = E/(4(2-nu)(1+nu))",
    },
];

/// Effective radius `R*` (m) of the contact ends.
pub fn effective_radius(ends: &ContactEnds) -> f64 {
    match *ends {
        ContactEnds::BallBall { r1, r2 } => r1 * r2 / (r1 + r2),
        ContactEnds::BallFacet { r } => r,
        ends @ ContactEnds::Faces { .. } => ends.min_radius(),
    }
}

impl Hertz {
    /// Effective modulus `E* = E/(2(1 − ν²))` (Pa).
    pub fn e_star(&self) -> f64 {
        self.emod / (2.0 * (1.0 - self.poisson * self.poisson))
    }

    /// Effective shear modulus `G* = G/(2(2 − ν))`, `G = E/(2(1 + ν))` (Pa).
    pub fn g_star(&self) -> f64 {
        self.emod / (4.0 * (2.0 - self.poisson) * (1.0 + self.poisson))
    }

    /// Hertz normal force magnitude `(4/3)·E*·√R*·δ^{3/2}` (N, ≥ 0) at overlap `delta` (m).
    pub fn normal_force(&self, r_star: f64, delta: f64) -> f64 {
        let d = delta.max(0.0);
        4.0 / 3.0 * self.e_star() * r_star.sqrt() * d * d.sqrt()
    }

    /// Tangent stiffnesses `(kn, kt)` = `(2·E*·a, 8·G*·a)`, `a = √(R*·δ)` (N/m).
    pub fn stiffness(&self, r_star: f64, delta: f64) -> (f64, f64) {
        let a = (r_star * delta.max(0.0)).sqrt();
        (2.0 * self.e_star() * a, 8.0 * self.g_star() * a)
    }
}

/// Stored energy `|F|²/(2k)` of a spring of stiffness `k` carrying `f` (J); 0 when `k = 0`
/// (then the force is 0 too: the Coulomb limits vanish with the overlap).
fn spring_energy(f2: f64, k: f64) -> f64 {
    if k > 0.0 { 0.5 * f2 / k } else { 0.0 }
}

impl ContactModel for Hertz {
    type State = HertzState;
    type Context = ();
    const NAME: &'static str = NAME;

    fn description() -> &'static str {
        "Hertz-Mindlin (user model, examples/user-model): Hertz normal Fn = (4/3) E* sqrt(R*) delta^1.5, Mindlin kt = 8 G* sqrt(R* delta) with incremental shear force, Coulomb slip, optional rolling resistance and dashpots"
    }

    fn properties() -> &'static [PropertySpec] {
        PROPS
    }

    fn set_property(&mut self, name: &str, value: &PropertyValue) -> Result<(), ContactError> {
        let inf = f64::INFINITY;
        match name {
            "hz_emod" => {
                self.emod = scalar_in(NAME, name, value, f64::MIN_POSITIVE, inf, "(0, inf)")?
            }
            "hz_poiss" => self.poisson = scalar_in(NAME, name, value, 0.0, 0.5, "[0, 0.5]")?,
            "fric" => self.fric = scalar_in(NAME, name, value, 0.0, inf, "[0, inf)")?,
            "rr_fric" => self.rr_fric = scalar_in(NAME, name, value, 0.0, inf, "[0, inf)")?,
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
        state: &HertzState,
        geometry: &ContactGeometry,
        name: &str,
    ) -> Result<PropertyValue, ContactError> {
        let r_star = effective_radius(&geometry.ends);
        Ok(match name {
            "hz_emod" => props::scalar(self.emod),
            "hz_poiss" => props::scalar(self.poisson),
            "fric" => props::scalar(self.fric),
            "rr_fric" => props::scalar(self.rr_fric),
            "hz_force" => props::vector(&state.force),
            "hz_slip" => props::flag(state.slipping),
            "rr_moment" => props::vector(&state.moment),
            "dp_force" => props::vector(&state.dashpot_force),
            "hz_kn" => props::scalar(self.stiffness(r_star, -geometry.gap).0),
            "hz_ks" => props::scalar(self.stiffness(r_star, -geometry.gap).1),
            "hz_estar" => props::scalar(self.e_star()),
            "hz_gstar" => props::scalar(self.g_star()),
            _ => match self.dashpot.get(name) {
                Some(v) => v,
                None => return Err(props::unknown(NAME, PROPS, name)),
            },
        })
    }

    fn validate(&self) -> Result<(), ContactError> {
        let inf = f64::INFINITY;
        props::check_field(
            NAME,
            "hz_emod",
            self.emod,
            f64::MIN_POSITIVE,
            inf,
            "(0, inf)",
        )?;
        props::check_field(NAME, "hz_poiss", self.poisson, 0.0, 0.5, "[0, 0.5]")?;
        props::check_field(NAME, "fric", self.fric, 0.0, inf, "[0, inf)")?;
        props::check_field(NAME, "rr_fric", self.rr_fric, 0.0, inf, "[0, inf)")?;
        self.dashpot.validate(NAME)
    }

    fn apply_method(
        &mut self,
        _: &mut HertzState,
        _: &ContactGeometry,
        method: &Method,
    ) -> Result<(), ContactError> {
        // The stiffness follows from E, ν and the geometry at every step: no method sets it.
        Err(ContactError::UnsupportedMethod {
            model: NAME,
            method: method.name(),
        })
    }

    #[inline]
    fn step(&self, s: &mut HertzState, input: &StepInput, _: &()) -> ContactResponse {
        let delta = -input.geometry.gap;
        let (du, dth) = (&input.du, &input.dtheta);
        let mut events = Events::NONE;
        if delta < 0.0 {
            if s.active {
                // Separation: whatever the springs still store is lost with their forces.
                s.dissipated.breakage += s.stored.iter().sum::<f64>();
                if s.slipping {
                    events.insert(Events::SLIP_STOPPED);
                }
            }
            *s = HertzState {
                dissipated: s.dissipated,
                ..Default::default()
            };
            return ContactResponse {
                events,
                ..Default::default()
            };
        }
        if !s.active {
            events.insert(Events::ACTIVATED);
        }
        let c = contact_fraction(s.active, delta, du.x);
        let r_star = effective_radius(&input.geometry.ends);
        let (kn, kt) = self.stiffness(r_star, delta);
        let (f_old, m_old) = (s.force, s.moment);

        // Hertz: absolute, from the overlap.
        let fn_mag = self.normal_force(r_star, delta);
        let fn_new = -fn_mag;

        // Mindlin: incremental with the stiffness at the end of the step, Coulomb cap.
        let fs_old = Vector2::new(f_old.y, f_old.z);
        let mut fs = fs_old + Vector2::new(du.y, du.z) * (c * kt);
        let was_slipping = s.slipping;
        s.slipping = !input.elastic_only && cap_vector(&mut fs, self.fric * fn_mag);
        if s.slipping && !was_slipping {
            events.insert(Events::SLIP_STARTED);
        } else if was_slipping && !s.slipping {
            events.insert(Events::SLIP_STOPPED);
        }

        // Rolling resistance: bending spring kr = kt R*², capped at μr R* |Fn|.
        let kr = kt * r_star * r_star;
        let mut mb = Vector2::zeros();
        if self.rr_fric > 0.0 {
            mb = Vector2::new(m_old.y, m_old.z) + Vector2::new(dth.y, dth.z) * (c * kr);
            s.rolling = !input.elastic_only && cap_vector(&mut mb, self.rr_fric * r_star * fn_mag);
        }

        s.force = Vector3::new(fn_new, fs.x, fs.y);
        s.moment = Vector3::new(0.0, mb.x, mb.y);
        s.active = true;

        // Energies: exact stored energy; the rest of the trapezoidal work is dissipated
        // (module docs). The work uses the full increments, as the kernel applies them.
        let stored = [
            0.4 * fn_mag * delta,
            spring_energy(fs.norm_squared(), kt),
            spring_energy(mb.norm_squared(), kr),
        ];
        // Normal and shear work together: both residues go to `slip`.
        let work_force = (f_old + s.force).dot(du) * 0.5;
        let work_moment = (m_old + s.moment).dot(dth) * 0.5;
        s.dissipated.slip += work_force - (stored[0] - s.stored[0]) - (stored[1] - s.stored[1]);
        s.dissipated.bending += work_moment - (stored[2] - s.stored[2]);
        s.stored = stored;

        s.dashpot_force = if self.dashpot.is_on() {
            let fd = self.dashpot.force(
                kn,
                kt,
                input.inertial_mass,
                du,
                input.dt,
                fn_new,
                s.slipping,
            );
            s.dissipated.dashpot += fd.dot(du);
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

    fn effective_stiffness(
        &self,
        _: &HertzState,
        geometry: &ContactGeometry,
    ) -> EffectiveStiffness {
        let r_star = effective_radius(&geometry.ends);
        let (kn, kt) = self.stiffness(r_star, -geometry.gap);
        EffectiveStiffness {
            normal: dashpot_corrected(kn, self.dashpot.nratio),
            shear: dashpot_corrected(kt, self.dashpot.sratio),
            twist: 0.0,
            bend: if self.rr_fric > 0.0 {
                kt * r_star * r_star
            } else {
                0.0
            },
        }
    }

    fn energies(&self, s: &HertzState) -> Energies {
        let mut e = s.dissipated;
        e.strain = s.stored.iter().sum();
        e
    }

    fn bond_status(&self, _: &HertzState) -> BondStatus {
        BondStatus::Unbonded
    }

    fn area(&self, _: &ContactGeometry) -> Option<f64> {
        None
    }

    fn current_response(&self, s: &HertzState) -> ContactResponse {
        ContactResponse {
            force: s.force + s.dashpot_force,
            moment: s.moment,
            active: s.active,
            events: Events::NONE,
        }
    }

    fn is_active(&self, _: &HertzState, geometry: &ContactGeometry) -> bool {
        geometry.gap <= 0.0
    }
}

/// The conformance subject of [`Hertz`] (what its tests and `hertz-bondlab verify` run):
/// `E` in [1e6, 1e11] Pa (log-uniform), `ν` in [0, 0.5], `μ` in [0, 2], rolling resistance
/// off or `μr` in [0, 0.5], dashpots off; extreme sets span `E` 1e-3..1e15 Pa, `μ` up to 1e3,
/// `μr` up to 10 and dashpots up to β = 1e3 in every mode. The law returns moments (rolling
/// resistance) and touches at gap 0.
pub fn conformance_subject() -> Subject<Hertz> {
    let params = (
        6.0..11.0f64,
        0.0..=0.5f64,
        0.0..2.0f64,
        prop_oneof![Just(0.0), 0.0..0.5f64],
    )
        .prop_map(|(e, poisson, fric, rr_fric)| Hertz {
            emod: 10f64.powf(e),
            poisson,
            fric,
            rr_fric,
            dashpot: Dashpot::default(),
        })
        .boxed();
    let extreme = (
        -3.0..15.0f64,
        0.0..=0.5f64,
        0.0..1e3f64,
        prop_oneof![Just(0.0), 0.0..10.0f64],
        prop_oneof![Just(0.0), 0.0..1e3f64],
        0..4i64,
    )
        .prop_map(|(e, poisson, fric, rr_fric, beta, mode)| Hertz {
            emod: 10f64.powf(e),
            poisson,
            fric,
            rr_fric,
            dashpot: Dashpot {
                nratio: beta,
                sratio: beta,
                mode: DashpotMode::from_code(mode).expect("0..4"),
            },
        })
        .boxed();
    Subject::new(NAME, params)
        .with_extreme_params(extreme)
        .with_moments()
        // Every dashpot mode, picked from the drawn ratio (as the built-in subjects do).
        .with_dashpots(|m: &Hertz, beta| Hertz {
            dashpot: Dashpot {
                nratio: beta,
                sratio: beta,
                mode: DashpotMode::from_code(((beta * 1e6) as i64) % 4).expect("0..4"),
            },
            ..m.clone()
        })
}
