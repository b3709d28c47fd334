//! # The soft-bond contact model (PFC `softbond`)
//!
//! One set of area-based springs over a disk cross-section in the contact plane carries a
//! force and a moment, bonded or not. Bonded, it has a tensile strength with linear softening
//! and a Mohr–Coulomb shear strength; unbonded (never bonded, or broken), it is compression
//! only with friction limits on shear, bending and twisting (Jiang et al. 2015 type).
//!
//! Everything is in contact-frame components `(n, t1, t2)`. Forces and moments are those on
//! **end 1**, **tension positive**: `force = (Fn, Fs1, Fs2)` (N), `moment = (Mt, Mb1, Mb2)`
//! (N·m; twist about `n`, bending about `t1`, `t2`). `du` is the motion of end 2 relative to
//! end 1 (`du.x > 0` opens), `dtheta` its rotation. The springs read `F = +k·u`, `M = +k·θ`.
//!
//! ## Cross-section and stiffness (docs/models/softbond.md §1)
//! * `R̄ = λ·min(R1, R2)` (`sb_rmul` = λ), ball–facet `λ·R_ball`; faces: the face area
//!   (`R̄ = √(A/π)`); a positive `user_area` overrides all of them (`R̄ = √(A_u/π)`).
//!   `A = πR̄²`, `I = πR̄⁴/4`, `J = πR̄⁴/2`, the same bonded or not ([`BondSection::of`]).
//! * `kn`, `ks` are **per unit area** (Pa/m). Increments: `ΔFn = kn·A·Δun`,
//!   `ΔFs = ks·A·Δus`, `ΔMb = kn·I·Δθb`, `ΔMt = ks·J·Δθt`.
//! * `Method::Deformability { emod: E*, kratio: κ* }`: `kn = E*/L`, `ks = kn/κ*` (`ks = 0` when
//!   κ* = 0), `L = R1 + R2` (ball–facet `R_ball`, faces the lattice length, `2R̄` with
//!   `user_area`). λ does not enter `L`. `emod` reports `kn·L`, `kratio` `kn/ks`.
//!
//! ## Bonding
//! * `Method::Bond { gap }` bonds a contact whose current gap lies in the interval (any sign:
//!   a contact may be bonded across a gap). It **starts stress-free** (force, moment and
//!   softening history zeroed) and switches `sb_mode` to incremental. Bonding a contact that
//!   is already bonded (intact or softening) changes nothing; a broken one is bonded afresh.
//! * A bonded contact is **active at any gap** and its normal update is always incremental.
//! * `Method::Unbond { gap }` removes a bond whose gap lies in the interval; it acts like a
//!   breakage at zero increment (the unbonded limits apply at once, the released strain energy
//!   goes to `breakage`) and leaves `sb_state = 0`.
//!
//! ## Bonded law, per step
//! 1. Elastic trial of all six components (above).
//! 2. Peripheral stresses (β = `sb_mcf` = 1): `σ = Fn/A + |Mb|·R̄/I`, `τ = |Fs|/A + |Mt|·R̄/J`,
//!    tension positive (`sb_sigma`, `sb_tau`). Only spring forces enter; the dashpot does not.
//! 3. **Tension first.** An intact bond with `σ ≥ σc` (and `σ > 0`, so a stress-free bond with
//!    `σc = 0` survives) breaks if `ζ = 0` or `γ ≥ 1`; otherwise it enters softening with the
//!    elongation past the peak `e = (σ − σc)/kn` (the overshoot within this step).
//! 4. **Softening.** The envelope in the (bond stress, elongation past the peak) plane is
//!    `σ_env(e) = σc − (kn/ζ)·e`. Each later step adds the elongation increment at the critical
//!    periphery point, `Δe = Δun + R̄·(Δθb·b̂)`, with **`b̂ = Mb/|Mb|`, the unit direction of the
//!    trial bending moment** (b̂ = 0 when `Mb = 0`). Derivation: end 2 turning by `Δθb` relative
//!    to end 1 opens a periphery point `r` by `(Δθb × r)·n = r·(n × Δθb)`; with `M = +kn·I·θ`
//!    the stress at `r` is `r·(n × Mb)/I`, largest at `r* = R̄·(n × b̂)`, where the opening is
//!    `R̄·(n × Δθb)·(n × b̂) = R̄·Δθb·b̂`. `e_max` is the largest `e` reached; the trial stress
//!    is capped at `σ_env(e_max)`, so unloading and reloading follow the bond stiffness `kn`
//!    and a reload meets the envelope where it left it. The bond breaks in tension once
//!    `σ_env(e_max) ≤ γ·σc`. With pure normal loading the peak force is `σc·A` at opening
//!    `σc/kn`, and the bond breaks at opening `σc/kn·(1 + ζ·(1 − γ))`.
//! 5. **The cap when σ includes bending** (bondlab's choice, docs/models/softbond.md §9): when
//!    `σ_trial > σ_env(e_max)`, if `Fn ≥ 0` (tension) the normal force and the bending moment
//!    are scaled **together** by `σ_env/σ_trial` (the linear stress distribution over the
//!    section keeps its shape, only its magnitude drops); if `Fn < 0` (compression) the
//!    compression is kept and only the bending moment is scaled, by
//!    `(σ_env − Fn/A)/(|Mb|·R̄/I)`. Either way the new `σ` equals the cap (to round-off, a few
//!    ulps), neither part changes sign, the bending direction is kept, and shear and twist are
//!    untouched. The bond stress therefore never exceeds the envelope.
//! 6. **Shear second.** `τc = c − σn·tan φ` with `σn = min(Fn/A, σc)` evaluated after the
//!    tension step (`sb_shear`; compression raises it). `τ ≥ τc` (with `τ > 0`), or `τc < 0`,
//!    breaks the bond at once (no shear softening). Softening does not reduce `c`.
//! 7. **Breakage** (either mode) keeps the stiffness and the current (trial, capped) force and
//!    moment and applies the unbonded limits in the same step: a tensile `Fn` drops to 0 and
//!    with it every friction limit. From then on the contact is an unbonded one, and it
//!    behaves bit-for-bit like a never-bonded contact with the same parameters (the bond
//!    left `sb_mode = 1`) and the same stored force, moment, slip flags and activity.
//!
//! ## Unbonded law, per step
//! * Active when `gap ≤ rgap`. An open contact carries nothing; its stored strain energy goes
//!   to `breakage`.
//! * Activation correction as linear: on the step the contact closes, the increments are
//!   scaled by the fraction of the step spent in contact, `c = overlap/|du.x|` (rotations too).
//! * Normal: absolute (`sb_mode = 0`) `Fn = −kn·A·(rgap − gap)`, or incremental
//!   `Fn ← Fn + kn·A·c·du.x`; then `Fn ≤ 0` (compression only).
//! * Shear and moments: incremental trial, then [`crate::common::unbonded::apply_limits`]:
//!   `|Fs| ≤ μ·|Fn|`, bending `|Mb| ≤ λb·|Fn|·R̄/4`, twisting `|Mt| ≤ λt·(2/3)·μ·|Fn|·R̄`
//!   (the swappable [`MomentLimitLaw`], field `moment_law`, default `Jiang`).
//! * `StepInput::elastic_only` suspends every limit and every failure (compression-only stays).
//!
//! ## Dashpots
//! As linear (`dp_nratio`, `dp_sratio`, `dp_mode` 0–3), with the force-unit stiffnesses
//! `kn·A`, `ks·A`. The dashpot force is added to the reported force, never to the stored
//! spring force. While bonded, the no-tension part of `dp_mode` 1/3 is ignored (a bond carries
//! tension); the slip-cut part applies to unbonded sliding only.
//!
//! ## Energies (J)
//! * `strain` (not accumulated): `Fn²/2knA + |Fs|²/2ksA + Mt²/2ksJ + |Mb|²/2knI`.
//! * `slip`, `bending`, `twisting`: unbonded friction dissipation (trapezoidal plastic work).
//! * `softening`: work not stored on the capped (descending) steps of the normal and bending
//!   springs, `½(F_old + F_new)·(Δu − ΔF/k)`. Over a full pull to breakage it is the area
//!   between the force–opening curve and the elastic unloading line, i.e. the area under the
//!   envelope plus the stored energy released along it:
//!   `(1 − γ²)·(1 + ζ)·A·σc²/(2kn)` (γ = 0: the whole triangle under the curve).
//! * `breakage`: strain energy released when the bond breaks (or is unbonded), and when an
//!   unbonded contact opens; a brittle pull books `A·σc²/(2kn)` here, a softened one
//!   `γ²·A·σc²/(2kn)`.
//! * `dashpot`: `Σ F_d·du`.
//!
//! The trapezoidal work of the spring forces and moments equals `strain + dissipated` to
//! round-off on every step without a kink inside it. Two kinds of step have one: the step an
//! unbonded contact touches (as linear) and the step a bond breaks, where the force path is
//! elastic up to the trial force and then drops, so the contact books `½(F_old + F_trial)·du`
//! while a driver's trapezoid with the post-breakage force sees `½(F_old + F_new)·du`.
//!
//! ## Extra read-only property
//! `sb_elong` reports the elongation past the tensile peak at the critical point (m), the `e`
//! of the envelope (0 unless softening).
//!
//! ## Timestep stiffness
//! Translational `kn·A`, `ks·A` (dashpot-corrected), rotational twist `ks·J`, bend `kn·I`, in
//! both states (moments are carried in both).
//!
//! ## `sb_state` codes
//! 0 unbonded (never bonded or unbonded by a method), 1 broken in tension, 2 broken in shear,
//! 3 bonded, 4 softening (see [`BondState`]).
//!
//! ```
//! use contact_api::{ContactGeometry, ContactModel, GapInterval, Method, StepInput};
//! use models::SoftBond;
//! use nalgebra::Vector3;
//!
//! let g = ContactGeometry::balls(1.25e-3, 1.25e-3);
//! let mut m = SoftBond { ten: 20e6, coh: 100e6, ..Default::default() };
//! let mut s = Default::default();
//! m.apply_method(&mut s, &g, &Method::Deformability { emod: 50e9, kratio: 2.5 }).unwrap();
//! m.apply_method(&mut s, &g, &Method::Bond { gap: GapInterval::up_to(0.0) }).unwrap();
//! // Open by 1 nm: a tensile force kn·A·1e-9.
//! let out = m.step(&mut s, &StepInput::new(g.with_gap(1e-9), Vector3::new(1e-9, 0.0, 0.0), Vector3::zeros(), 1e-7), &());
//! let a = std::f64::consts::PI * 1.25e-3_f64.powi(2);
//! assert!((out.force.x - 50e9 / 2.5e-3 * a * 1e-9).abs() < 1e-9 * out.force.x);
//! ```

mod law;
mod methods;
mod params;
mod state;

pub use params::{FrictionAngle, SoftBond};
pub use state::{BondState, SoftBondState};

use crate::common::{BondSection, MomentLimitLaw, unbonded};
use contact_api::{
    BondStatus, ContactError, ContactGeometry, ContactModel, ContactResponse, EffectiveStiffness,
    Energies, Events, Method, PropertySpec, PropertyValue, Requirements, StepInput,
    dashpot_corrected,
};

const NAME: &str = "softbond";

impl ContactModel for SoftBond {
    type State = SoftBondState;
    type Context = ();
    const NAME: &'static str = NAME;

    fn description() -> &'static str {
        "PFC soft-bond: area-based springs kn/ks (Pa/m) with force and moment; bonded: tensile \
         strength with linear softening (sb_soft, sb_cut) and Mohr-Coulomb shear strength; \
         unbonded: compression only with friction limits on shear, bending and twisting"
    }

    fn properties() -> &'static [PropertySpec] {
        params::PROPS
    }

    fn set_property(&mut self, name: &str, value: &PropertyValue) -> Result<(), ContactError> {
        self.set(name, value)
    }

    fn property(
        &self,
        state: &SoftBondState,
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
        state: &mut SoftBondState,
        geometry: &ContactGeometry,
        method: &Method,
    ) -> Result<(), ContactError> {
        self.method(state, geometry, method)
    }

    #[inline(always)]
    fn step(&self, state: &mut SoftBondState, input: &StepInput, _: &()) -> ContactResponse {
        self.law(state, input)
    }

    /// Bonded and unbonded moments: rotation in, moments out; the inertial mass only with a
    /// dashpot; no context. The energy bookkeeping runs only on slip, softening and breakage
    /// steps, so it is kept whatever `StepInput::energies` says.
    fn requirements(&self) -> Requirements {
        Requirements {
            inertial_mass: self.dashpot.is_on(),
            context: false,
            ..Requirements::ALL
        }
    }

    fn effective_stiffness(
        &self,
        _: &SoftBondState,
        geometry: &ContactGeometry,
    ) -> EffectiveStiffness {
        let q = self.section_quantities(self.section(geometry));
        EffectiveStiffness {
            normal: dashpot_corrected(q.k.normal, self.dashpot.nratio),
            shear: dashpot_corrected(q.k.shear, self.dashpot.sratio),
            twist: q.k.twist,
            bend: q.k.bend,
        }
    }

    fn energies(&self, s: &SoftBondState) -> Energies {
        let q = self.section_quantities(s.section);
        let mut e = s.dissipated;
        e.strain = unbonded::strain_energy(&q.k, &s.force, &s.moment);
        e
    }

    fn bond_status(&self, s: &SoftBondState) -> BondStatus {
        s.bond.status()
    }

    fn area(&self, geometry: &ContactGeometry) -> Option<f64> {
        Some(self.section(geometry).area)
    }

    fn current_response(&self, s: &SoftBondState) -> ContactResponse {
        ContactResponse {
            force: s.force + s.dashpot_force,
            moment: s.moment,
            active: s.active,
            events: Events::NONE,
        }
    }

    fn is_active(&self, s: &SoftBondState, geometry: &ContactGeometry) -> bool {
        s.bond.is_bonded() || geometry.gap <= self.rgap
    }
}

// Keep the docs' intra-doc links resolvable.
#[allow(unused_imports)]
use {BondSection as _, MomentLimitLaw as _};
