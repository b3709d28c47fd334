//! # The spring-network (RBSN) contact model (PFC `springnetwork`)
//!
//! A bonded contact between two rigid blocks (or balls) is a bed of normal and shear springs
//! spread uniformly over the contact area `A`, with rotational springs for bending and twist
//! (Bolander & Saito 1998), plus the fictitious-stress **Poisson correction** of Asahina et al.
//! (2015) that turns a zero-Poisson lattice into an isotropic elastic continuum of any
//! `ν < 0.5`. The bond fails in tension (brittle or with a softening envelope) and in shear
//! (brittle, or sliding with slip weakening and optional healing); a fully failed bond becomes a
//! new frictional surface that follows the unbonded friction-limited law shared with soft-bond
//! ([`crate::common::unbonded`]). The law and every choice below are written out, with the
//! reasons, in docs/models/springnetwork.md.
//!
//! ## Conventions
//! Contact frame `(n, t1, t2)`, `n` from end 1 to end 2; forces and moments are on end 1, in
//! frame components; **tension positive** for forces and stresses; `du` is the motion of end 2
//! relative to end 1 (`du.x > 0` opens); moments are `(twist, bend t1, bend t2)`.
//!
//! ## Stiffness (per unit area, Pa/m)
//! * `kn`, `ks` are stiffnesses per unit area: the spring force is `k·A·δ`.
//! * `krot` is the rotational stiffness per unit area, a vector `(twist, bend, bend)` in frame
//!   order; the moment increments are `krot.x·J·Δθ_t` and `krot.y·I·Δθ_b`. A scalar sets all
//!   three. The two bending components must be equal: the section is a disk and `t1` is an
//!   arbitrary axis, so unequal bending stiffness would not be objective.
//! * Section: `BondSection::of` — for faces `A` = the face area (or `user_area`), `R̄ = √(A/π)`,
//!   `I = πR̄⁴/4`, `J = πR̄⁴/2`; for balls `R̄ = sn_rmul·min(R1, R2)`, `A = πR̄²`. The area is the
//!   one the geometry reports each step (blocks: the shared face, constant); freeze it with
//!   `user_area` or [`Method::FreezeArea`](contact_api::Method::FreezeArea).
//! * `Method::ComputeStiffness { emod: E, poisson: ν }`: `kn = ks = E/h`, `krot = (ks, kn, kn)`,
//!   `sn_pois = ν`, incremental mode. `h` is `ContactEnds::Faces.length` (the driver's lattice
//!   length: seed-to-seed or centroid-to-centroid distance projected on `n`); for balls
//!   `h = R1 + R2` (ball–facet: `R`). `h` is consumed when the method runs: `kn` stores it.
//! * `Method::AssignStiffness { kn, kratio: κ }`: `ks = kn/κ`, `krot = 0`, `sn_pois = 0`,
//!   incremental mode.
//! * Reported `emod = kn·h` and `kratio = kn/ks` (0 when `ks = 0`).
//!
//! ## Bonded law, per step (order matters)
//! 1. **Springs, incremental:** `F ← F + (kn·A·du.x, ks·A·du.y, ks·A·du.z)`,
//!    `M ← M + (krot.x·J·dθ.x, krot.y·I·dθ.y, krot.z·I·dθ.z)`. A bond always updates its normal
//!    force incrementally; `sn_mode` only affects the unbonded law (bonding sets it to 1, as both
//!    stiffness methods do, so the reported value matches).
//! 2. **Poisson force** (only while bonded and `sn_pois > 0`): `F_P = ν·((tr σ̄)·I − σ̄)·n·A` in the
//!    frame, from the [`PoissonInput`] context (mean of the two blocks' stresses, previous step):
//!    normal part `ν·A·(σ̄_{t1t1} + σ̄_{t2t2})`, shear part `−ν·A·(σ̄_{nt1}, σ̄_{nt2})`. Both parts
//!    by default (`sn_non_diag = 1`); `sn_non_diag = 0` keeps the normal part only (PFC's
//!    default). It is a total (not incremental) force, recomputed every step; it is not a spring,
//!    so it stores no energy and is left out of the energy balance.
//! 3. **Peripheral stresses** (β = 1), with the total force `F + F_P`:
//!    `σ = (Fn + F_Pn)/A + |Mb|·R̄/I`, `τ = |Fs + F_Ps|/A + |Mt|·R̄/J`. Pore pressure `sn_porp`
//!    (Pa, positive = pressure) enters the failure checks as `σ' = σ + P_p` and
//!    `σ̄n' = (Fn + F_Pn)/A + P_p` (tension positive, so pressure moves toward tension).
//! 4. **Tension first.** Intact bond: when `σ' > σt` (`sn_ten`), with no softening law it breaks
//!    (brittle); otherwise it enters softening with the elongation past the peak
//!    `e = (σ' − σt)/kn` (the part of the step's trial beyond the peak). While softening,
//!    `e ← e + du.x` (normal opening only; bending does not add to `e`), `e_max = max(e_max, e)`,
//!    the envelope is `σ_env = m(e_max)·σt` and a trial above it is brought back to it by reducing
//!    the normal spring force. Unloading and reloading therefore follow the bond stiffness `kn`
//!    and meet the envelope exactly where they left it; compression is carried with full `kn`.
//!    `m` is `max(0, 1 − e/sn_tendc)` for `sn_tendc` alone, or the `sn_tentab` rows
//!    `[multiplier, distance]` piecewise-linear through `(1, 0)`, the rows and `(0, sn_tendc)` when
//!    `sn_tendc > 0`, holding the last multiplier beyond the last point. The bond breaks when
//!    `m(e_max) = 0`.
//! 5. **Shear.** `S_peak = max(0, c − σ̄n'·tan φ)` (`sn_coh`, `sn_fa`). Intact bond: when
//!    `τ > S_peak` it breaks if no weakening is defined (`sn_cohdc = 0`, no `sn_cohtab`,
//!    `sn_cohres = 0`); otherwise it **slides**: strength
//!    `S(s) = S_res + m_c(s)·(S_peak − S_res)`, `S_res = max(0, c_res − σ̄n'·μ)`, `μ = fric` or
//!    `tan φ` when `fric = 0`, `s` the accumulated plastic slip, `m_c` from `sn_cohtab`/`sn_cohdc`
//!    like the tension table. *Where PFC is silent (docs/models/springnetwork.md §10):* with `sn_cohres > 0` but neither
//!    table nor distance, `m_c ≡ 0` (the strength drops to the residual at once). The return map
//!    solves `τ_trial − ks·Δs = S(s + Δs)` exactly on the piecewise-linear curve (so the weakening
//!    curve is followed without a one-step lag), then scales the total shear force
//!    `Fs + F_Ps` so that `|Fs + F_Ps|/A = S − |Mt|·R̄/J` (the twist moment is capped at `S·J/R̄` if it
//!    alone exceeds `S`). A sliding bond keeps its tensile strength and its tension state.
//! 6. **Healing** (`sn_heal = 1`): a sliding step with no plastic slip resets `s = 0` and returns
//!    the bond to the intact state (strength back to the peak).
//! 7. **Dilation** (`sn_dil` = ψ in degrees, `sn_dilzero`): each plastic slip `Δs` (sliding bond or
//!    unbonded Coulomb slip) adds the opening `tan ψ·Δs` as a plastic normal displacement, i.e.
//!    `Fn ← Fn − kn·A·tan ψ·Δs` (more compression when the normal motion is held), until the total
//!    plastic slip of the surface reaches `sn_dilzero` (0 = no limit, the default).
//! 8. **Dashpots** (`dp_*`, [`crate::common::Dashpot`]) in parallel, with `kn·A`, `ks·A`.
//! 9. The total force on end 1 is `F + F_P + F_dashpot`.
//!
//! ## Full failure: a new frictional surface
//! At a tension or shear break the spring force, the moments and the Poisson force are reset
//! to zero; the step returns zero force and the contact then rebuilds incrementally under the
//! unbonded law (never Poisson again). Held normal motion after a shear break therefore gives
//! zero shear stress for ever. The strain energy released goes to `breakage`. A broken contact
//! behaves exactly like a never-bonded contact with zero force at the same gap (the dilation
//! counter restarts too). `Method::Unbond` does the same reset.
//!
//! ## Unbonded law (never bonded, or broken)
//! Active while `gap ≤ rgap`; when it opens beyond, force and moments drop to zero (the stored
//! energy goes to `breakage`). Normal: incremental `Fn ← Fn + c·kn·A·du.x` (`sn_mode = 1`) or
//! absolute `Fn = kn·A·(gap − rgap)` (`sn_mode = 0`), capped at `Fn ≤ 0`; `c ∈ (0, 1]` is the
//! fraction of the step spent in contact on the activation step (as the linear model). Shear and
//! moments incremental; limits from [`crate::common::unbonded::apply_limits`] with `μ` as above,
//! `sn_bmul`, `sn_tmul` and the Jiang moment limits. Pore pressure does not enter the unbonded law.
//!
//! ## Energies (J)
//! For every spring component the dissipation of a step is computed as trapezoidal work minus
//! the change of stored energy (`slip_work`), so `work = strain + dissipated` holds to round-off
//! on spring forces: tension softening and bonded sliding go to `softening`, unbonded Coulomb /
//! bending / twisting limits to `slip` / `bending` / `twisting`, breaks, separation, the tension
//! cut of the unbonded law and the activation correction to `breakage`, dashpot work
//! `F_d·du` to `dashpot`. The Poisson force is an external (fictitious) load and is not counted.
//!
//! ## `sn_state` codes
//! `0` unbonded (never bonded or unbonded by a method), `1` bonded, `2` softening in tension,
//! `3` broken in tension, `4` broken in shear, `5` sliding (slip weakening; takes precedence over
//! 2 when a bond is both).
//!
//! ## Decisions taken here where PFC is silent (docs/models/springnetwork.md §10)
//! * The [`PoissonInput`] context is the mean stress **in contact-frame components** (the law
//!   sees nothing global); [`PoissonInput::from_global`] rotates it. The driver supplies the
//!   previous step's block stresses; zero by default.
//! * Failure tests are strict: a bond fails when `σ' > σt` or `τ > S_peak` (a zero-strength bond
//!   at zero stress does not break).
//! * The shear check uses the total shear force `Fs + F_Ps` (the physical traction), like the
//!   normal check uses `Fn + F_Pn`.
//! * The tension-softening elongation counts the normal opening only (not bending).
//! * A sliding bond keeps its tensile strength and tension state; healing returns it to the
//!   intact state. With `sn_cohres > 0` and no weakening curve the strength drops to the
//!   residual at once.
//! * Strengths floor at zero (`S_peak`, `S_res ≥ 0`) when σn' is tensile.
//! * The break step returns zero force (no dashpot force either).
//! * `Method::Bond` starts the contact stress-free (stored force dropped into `breakage`) and
//!   selects the incremental mode; `Method::Unbond` is a full failure (forces reset);
//!   `Method::FreezeArea` copies the area in use into `user_area`; `Method::Deformability` is not
//!   supported (use compute- or assign-stiffness).
//! * The area is not frozen while bonded (block faces from the tessellation are constant);
//!   freeze it explicitly when the driver's area can change.
//! * `sn_dilzero = 0` means "no limit" (reported values must be finite); the dilation counter
//!   is the total plastic slip of the surface, not reset by healing, restarted at breakage.
//! * `sn_sigma`, `sn_tau`, `sn_shear` are computed when read, from the stored spring, moment
//!   and Poisson forces and the geometry given to `property` (they are not kept in the state).
//!   `sn_sigma` excludes the pore pressure.
//! * Extra read-only reports: `sn_wslip` (plastic slip `s` of the weakening law), `sn_elong`
//!   (`e_max`), `sn_slipb`, `sn_slipt`, `sn_radius`.
//!
//! ## Example
//! ```
//! use contact_api::{ContactGeometry, ContactModel, GapInterval, Method, StepInput};
//! use models::{SpringNetwork, springnetwork::PoissonInput};
//! use nalgebra::Vector3;
//!
//! let g = ContactGeometry::faces(0.25, 0.5);
//! let mut m = SpringNetwork { ten: 1e6, ..Default::default() };
//! let mut s = Default::default();
//! m.apply_method(&mut s, &g, &Method::AssignStiffness { kn: 1e11, kratio: 1.0 }).unwrap();
//! m.apply_method(&mut s, &g, &Method::Bond { gap: GapInterval::default() }).unwrap();
//! let du = Vector3::new(1e-6, 0.0, 0.0);
//! let out = m.step(&mut s, &StepInput::new(g.with_gap(1e-6), du, Vector3::zeros(), 1e-4),
//!                  &PoissonInput::default());
//! assert!((out.force.x - 1e11 * 0.25 * 1e-6).abs() < 1e-6); // tension = kn·A·δ
//! ```

mod context;
mod curve;
mod law;
mod methods;
mod params;

pub use context::PoissonInput;
pub use curve::{Softening, plastic_increment};
pub use params::Angle;

use crate::common::{Dashpot, MomentLimitLaw, SlipFlags};
use crate::linear::NormalUpdate;
use contact_api::Energies;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

pub(crate) const NAME: &str = "springnetwork";

/// Parameters of one spring-network contact. `Default` gives PFC's defaults except
/// `sn_non_diag = 1` (docs/models/springnetwork.md §10) and `sn_dilzero = 0` meaning "no limit".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpringNetwork {
    /// Normal stiffness per unit area `kn` (Pa/m), ≥ 0.
    pub kn: f64,
    /// Shear stiffness per unit area `ks` (Pa/m), ≥ 0.
    pub ks: f64,
    /// Rotational stiffness per unit area `(twist, bend, bend)` (Pa/m), ≥ 0, bending equal.
    pub krot: Vector3<f64>,
    /// Friction coefficient `fric` (-), ≥ 0: residual and unbonded friction; `tan φ` when 0.
    pub fric: f64,
    /// Tensile strength `sn_ten` σt (Pa), ≥ 0.
    pub ten: f64,
    /// Cohesion `sn_coh` c (Pa), ≥ 0.
    pub coh: f64,
    /// Bond friction angle `sn_fa` φ, in [0, 90) degrees.
    pub fa: Angle,
    /// Residual cohesion `sn_cohres` (Pa), ≥ 0.
    pub cohres: f64,
    /// Tension softening (`sn_tentab` rows, `sn_tendc` critical distance, m).
    pub tension: Softening,
    /// Slip weakening (`sn_cohtab` rows, `sn_cohdc` critical slip, m).
    pub cohesion: Softening,
    /// Healing `sn_heal`: a step without plastic slip restores the peak strength.
    pub heal: bool,
    /// Dilation angle `sn_dil` ψ, in [0, 90) degrees.
    pub dil: Angle,
    /// Plastic slip at which dilation stops, `sn_dilzero` (m), ≥ 0; 0 = never stops.
    pub dilzero: f64,
    /// Poisson's ratio of the correction `sn_pois` ν, in [0, 0.5); 0 = off.
    pub pois: f64,
    /// `sn_non_diag`: true = normal and shear Poisson parts, false = normal part only.
    pub non_diag: bool,
    /// Pore pressure `sn_porp` (Pa), used in the failure checks (positive = pressure).
    pub porp: f64,
    /// Normal update of the unbonded law (`sn_mode`: 0 absolute, 1 incremental).
    pub mode: NormalUpdate,
    /// Radius multiplier `sn_rmul` λ (-), > 0, for ball contacts.
    pub rmul: f64,
    /// Bending friction multiplier `sn_bmul` λb (-), ≥ 0.
    pub bmul: f64,
    /// Twisting friction multiplier `sn_tmul` λt (-), ≥ 0.
    pub tmul: f64,
    /// Reference gap `rgap` (m): an unbonded contact is active when `gap ≤ rgap`.
    pub rgap: f64,
    /// Fixed contact area `user_area` (m²); 0 = the geometric area.
    pub user_area: f64,
    /// Dashpots (`dp_nratio`, `dp_sratio`, `dp_mode`).
    pub dashpot: Dashpot,
    /// Moment limits of the unbonded law (not a PFC property; Jiang by default).
    pub moment_law: MomentLimitLaw,
}

impl Default for SpringNetwork {
    fn default() -> Self {
        SpringNetwork {
            kn: 0.0,
            ks: 0.0,
            krot: Vector3::zeros(),
            fric: 0.0,
            ten: 0.0,
            coh: 0.0,
            fa: Angle::default(),
            cohres: 0.0,
            tension: Softening::default(),
            cohesion: Softening::default(),
            heal: false,
            dil: Angle::default(),
            dilzero: 0.0,
            pois: 0.0,
            non_diag: true,
            porp: 0.0,
            mode: NormalUpdate::Absolute,
            rmul: 1.0,
            bmul: 1.0,
            tmul: 1.0,
            rgap: 0.0,
            user_area: 0.0,
            dashpot: Dashpot::default(),
            moment_law: MomentLimitLaw::Jiang,
        }
    }
}

/// Where a contact stands with respect to its bond.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Never bonded, or unbonded by a method.
    #[default]
    Unbonded,
    /// Bonded (intact, softening or sliding: see the state's flags).
    Bonded,
    /// The bond broke in tension.
    BrokenTension,
    /// The bond broke in shear.
    BrokenShear,
}

/// History of one spring-network contact.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SpringNetworkState {
    /// Spring force on end 1 (N), contact frame, tension positive (`sn_force`).
    pub force: Vector3<f64>,
    /// Spring moment on end 1 (N·m), `(twist, bend t1, bend t2)` (`sn_moment`).
    pub moment: Vector3<f64>,
    /// Poisson force on end 1 (N), contact frame (`sn_pois_force`).
    pub pois_force: Vector3<f64>,
    /// Dashpot force on end 1 (N), contact frame (`dp_force`).
    pub dashpot_force: Vector3<f64>,
    /// Bond phase.
    pub phase: Phase,
    /// True while a bonded contact is on its tension-softening envelope.
    pub softening: bool,
    /// True while a bonded contact slides with weakening cohesion.
    pub sliding: bool,
    /// Elongation past the tensile peak `e` (m), normal opening only.
    pub elong: f64,
    /// Largest `e` reached (m): the envelope point `m(e_max)·σt`.
    pub elong_max: f64,
    /// Plastic slip `s` of the weakening law (m); healing resets it.
    pub slip: f64,
    /// Total plastic slip of the surface (m), for `sn_dilzero`; never reset except at breakage.
    pub slip_total: f64,
    /// Accumulated dilation opening `Σ tan ψ·Δs` (m) of the unbonded surface (absolute mode).
    pub dil_disp: f64,
    /// Accumulated normal displacement `Σ du.x` (m) (`sn_ndisp`).
    pub ndisp: f64,
    /// Accumulated shear displacement magnitude `Σ |du_s|` (m) (`sn_sdisp`).
    pub sdisp: f64,
    /// Friction limits active in the last step (`sn_slip`, `sn_slipb`, `sn_slipt`).
    pub slip_flags: SlipFlags,
    /// True when the contact carried load at the end of the last step.
    pub active: bool,
    /// Area used in the last step (m²), for the energies.
    pub area: f64,
    /// Accumulated dissipation (the `strain` field is unused; see `energies`).
    pub dissipated: Energies,
}

impl SpringNetworkState {
    /// The `sn_state` code (see the module docs).
    pub fn code(&self) -> i64 {
        match self.phase {
            Phase::Unbonded => 0,
            Phase::Bonded if self.sliding => 5,
            Phase::Bonded if self.softening => 2,
            Phase::Bonded => 1,
            Phase::BrokenTension => 3,
            Phase::BrokenShear => 4,
        }
    }

    /// True while bonded (intact, softening or sliding).
    pub fn is_bonded(&self) -> bool {
        self.phase == Phase::Bonded
    }
}
