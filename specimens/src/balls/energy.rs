//! The energy balance of a whole ball assembly (scene key `energies = true`, PFC's `model
//! energy on`): boundary work `W` against the change of strain energy `ΔU` and kinetic
//! energy `ΔK` and the dissipation `D`, `W = ΔU + ΔK + D`.
//!
//! Terms, from the moment bookkeeping starts ([`Solver::set_energies`]):
//! * `W`, boundary work (J, positive when the boundary feeds energy in): per cycle,
//!   `½·(P_a + P_b)·Δt`, with `P` the boundary power of [`Solver::boundary_power`] (fixed
//!   velocity and spin components of balls, walls, the periodic cell under a strain rate,
//!   applied loads and gravity on the free components) sampled twice with the velocities of
//!   the step: `P_a` with the forces the step starts from, `P_b` with the forces it ends with.
//!   That is the trapezoid rule in force over the displacement of the step, the rule the
//!   contact laws' strain energy follows, so the two agree to round-off for a linear spring.
//! * `U`, strain energy stored in the ball–ball and ball–facet contacts now
//!   ([`Solver::contact_energies`]).
//! * `K`, kinetic energy of the free degrees of freedom ([`Solver::kinetic_energy`]), at the
//!   half step where the leapfrog keeps its velocities.
//! * `D`, dissipation: what the contact laws booked (friction slip, rolling and twisting
//!   friction, viscous dashpots, bond softening, bond breakage) since the start, including
//!   the totals of contacts the list dropped since (counted at each rebuild), plus local
//!   damping (the work of the damping force, integrated in the law of motion,
//!   [`crate::cycle`]), plus the kinetic energy removed by `calm` and by stop faces.
//!
//! Relative balance error: `|W − ΔU − ΔK − D| / max(|W|, |ΔU|, |ΔK|, |D|)` (0 when all four
//! are 0). Leapfrog kinetic energy at half steps and trapezoid work differ by terms that
//! telescope over the run, so the residual does not grow with the cycle count: it is of
//! order `P·Δt`, the boundary power times one step, plus what a contact law's own booking
//! misses on a step where its branch changes (a slip or break inside the step is booked
//! with the force at one end). docs/stability.md derives the tolerances of the tests.
//!
//! Off by default, and then free: one `Option` test per cycle.

use crate::cycle;
use crate::error::Result;
use crate::solver::Solver;
use contact_api::{ContactModel, Energies};
use serde::{Deserialize, Serialize};

/// The running totals of the balance (J), kept by the solver while bookkeeping is on.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct EnergyBook {
    /// Strain and kinetic energy when bookkeeping started.
    strain0: f64,
    kinetic0: f64,
    /// The contact laws' dissipation totals when it started (they may carry totals booked
    /// by an earlier run).
    contacts0: Energies,
    /// Dissipation totals of contacts dropped from the list since.
    dropped: Energies,
    /// Boundary work.
    work: f64,
    /// Local damping's dissipation.
    damping: f64,
    /// Kinetic energy removed by `calm` and stop faces.
    removed: f64,
    /// The cycle count when bookkeeping started.
    cycle0: u64,
}

/// The energy balance of an assembly (J; see the module docs). Serialised into a lab run's
/// `summary.json` as `energy`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyBalance {
    /// Boundary work W done on the assembly since bookkeeping started (J, positive in).
    pub boundary_work: f64,
    /// Strain energy in the contacts now (J, ≥ 0).
    pub strain: f64,
    /// Change of strain energy ΔU since the start (J).
    pub strain_change: f64,
    /// Kinetic energy of the free degrees of freedom now (J, ≥ 0).
    pub kinetic: f64,
    /// Change of kinetic energy ΔK since the start (J).
    pub kinetic_change: f64,
    /// Frictional slip (shear) dissipation, rolling and twisting friction included (J).
    pub friction: f64,
    /// Viscous dashpot dissipation (J).
    pub dashpot: f64,
    /// Bond softening and bond breakage (strain energy a break released) (J).
    pub bonds: f64,
    /// Local damping dissipation (J).
    pub damping: f64,
    /// Kinetic energy removed by `calm` and stop faces (J).
    pub removed: f64,
    /// Total dissipation D (J): the five terms above.
    pub dissipation: f64,
    /// `W − ΔU − ΔK − D` (J).
    pub residual: f64,
    /// `|residual| / max(|W|, |ΔU|, |ΔK|, |D|)` (-), 0 when all are 0.
    pub relative_error: f64,
}

impl EnergyBalance {
    /// The balance from its terms (J): W, (U, ΔU), (K, ΔK), the contact laws' dissipation
    /// and `[local damping, removed]`.
    fn of(work: f64, u: [f64; 2], k: [f64; 2], d: &Energies, other: [f64; 2]) -> Self {
        let ([u, du], [k, dk], [damping, removed]) = (u, k, other);
        let friction = d.slip + d.bending + d.twisting;
        let bonds = d.softening + d.breakage;
        let dissipation = friction + d.dashpot + bonds + damping + removed;
        let residual = work - du - dk - dissipation;
        let mut b = EnergyBalance {
            boundary_work: work,
            strain: u,
            strain_change: du,
            kinetic: k,
            kinetic_change: dk,
            friction,
            dashpot: d.dashpot,
            bonds,
            damping,
            removed,
            dissipation,
            residual,
            relative_error: 0.0,
        };
        let scale = b.term_scale();
        if scale > 0.0 {
            b.relative_error = residual.abs() / scale;
        }
        b
    }

    /// The residual the time scheme allows over `cycles` cycles (J, ≥ 0):
    /// `2·|W|/N + D_bonds + D_friction` (docs/stability.md §4.2). Velocity Verlet books the
    /// boundary power at half steps, which errs by up to `|W|/N` at each end of the run;
    /// softening, breakage and slip release energy within one cycle, booked in full.
    pub fn bound(&self, cycles: u64) -> f64 {
        2.0 * self.boundary_work.abs() / cycles.max(1) as f64 + self.bonds + self.friction
    }

    /// The largest of `|W|`, `|ΔU|`, `|ΔK|`, `|D|` (J): the size of the terms the residual is
    /// summed from, so `1e-9 ×` it is the sums' own round-off.
    pub fn term_scale(&self) -> f64 {
        self.boundary_work
            .abs()
            .max(self.strain_change.abs())
            .max(self.kinetic_change.abs())
            .max(self.dissipation.abs())
    }

    /// True when every term is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.boundary_work,
            self.strain,
            self.kinetic,
            self.dissipation,
            self.residual,
        ]
        .iter()
        .all(|x| x.is_finite())
    }
}

/// `a − b` per dissipation field (the strain field too).
fn minus(a: &Energies, b: &Energies) -> Energies {
    Energies {
        strain: a.strain - b.strain,
        slip: a.slip - b.slip,
        bending: a.bending - b.bending,
        twisting: a.twisting - b.twisting,
        dashpot: a.dashpot - b.dashpot,
        softening: a.softening - b.softening,
        breakage: a.breakage - b.breakage,
    }
}

impl<M: ContactModel> Solver<M> {
    /// Turns the energy bookkeeping on or off (PFC's `model energy`; off by default): the
    /// contact laws book their dissipation ([`Solver::contact_energies`]) and the solver
    /// keeps the balance of the whole assembly ([`Solver::energy_balance`], see
    /// [`crate::energy`]), starting from the current state. Forces, motion and every other
    /// result are the same bits either way. A run setting: a state restored from a
    /// checkpoint starts with it off. Turning it on when it is on keeps the running totals.
    pub fn set_energies(&mut self, on: bool) {
        self.contacts.set_energies(on);
        self.wall_contacts.set_energies(on);
        if !on {
            self.book = None;
        } else if self.book.is_none() {
            let e = self.contact_energies();
            self.book = Some(EnergyBook {
                strain0: e.strain,
                kinetic0: self.kinetic_energy(),
                contacts0: e,
                cycle0: self.cycles,
                ..Default::default()
            });
        }
    }

    /// Whether energy bookkeeping is on ([`Solver::set_energies`]).
    pub fn energies(&self) -> bool {
        self.book.is_some()
    }

    /// The energy balance since bookkeeping started; `None` while it is off.
    pub fn energy_balance(&self) -> Option<EnergyBalance> {
        let book = self.book.as_ref()?;
        let now = self.contact_energies();
        let mut d = minus(&now, &book.contacts0);
        d += book.dropped;
        let k = self.kinetic_energy();
        Some(EnergyBalance::of(
            book.work,
            [now.strain, now.strain - book.strain0],
            [k, k - book.kinetic0],
            &d,
            [book.damping, book.removed],
        ))
    }

    /// Cycles run since energy bookkeeping started; `None` while it is off.
    pub fn energy_cycles(&self) -> Option<u64> {
        Some(self.cycles - self.book.as_ref()?.cycle0)
    }

    /// The law of motion of one cycle, with the book when it is on (see [`crate::cycle`]).
    #[inline]
    pub(crate) fn integrate(&mut self, field: cycle::AffineField, dt: f64) -> f64 {
        if self.book.is_none() {
            return cycle::integrate_wrap(
                &mut self.balls,
                field,
                &self.domain,
                dt,
                self.params.damping,
                &mut self.disp,
            );
        }
        self.integrate_booked(field, dt)
    }

    #[inline(never)]
    fn integrate_booked(&mut self, field: cycle::AffineField, dt: f64) -> f64 {
        let (max_d2, lost) = cycle::integrate_wrap_energy(
            &mut self.balls,
            field,
            &self.domain,
            dt,
            self.params.damping,
            &mut self.disp,
        );
        // The boundary power with the step's velocities and the forces it starts from.
        let p = self.boundary_power();
        if let Some(b) = self.book.as_mut() {
            b.damping += lost[0];
            b.removed += lost[1];
            b.work += 0.5 * p * dt;
        }
        max_d2
    }

    /// The end of a booked cycle: the boundary power with the forces the step ends with.
    #[inline(never)]
    pub(crate) fn book_step_end(&mut self, dt: f64) {
        let p = self.boundary_power();
        if let Some(b) = self.book.as_mut() {
            b.work += 0.5 * p * dt;
        }
    }

    /// The contact laws' dissipation totals now (for the rebuild's dropped-contact count).
    pub(crate) fn book_contacts(&self) -> Option<Energies> {
        self.book.as_ref().map(|_| self.contact_energies())
    }

    /// After a rebuild: what the list dropped is `before − after` (new contacts start at 0).
    pub(crate) fn book_rebuilt(&mut self, before: Option<Energies>) {
        if let Some(before) = before {
            let after = self.contact_energies();
            if let Some(b) = self.book.as_mut() {
                let mut gone = minus(&before, &after);
                // The strain of a dropped contact is 0 (it is dropped only when apart).
                gone.strain = 0.0;
                b.dropped += gone;
            }
        }
    }

    /// Before a `calm`: the kinetic energy it removes.
    pub(crate) fn book_calm(&mut self) {
        if self.book.is_some() {
            let k = self.kinetic_energy();
            if let Some(b) = self.book.as_mut() {
                b.removed += k;
            }
        }
    }

    /// The balance as a check: `Ok` when its relative error is at most `tolerance`.
    pub fn check_energy_balance(&self, tolerance: f64) -> Result<EnergyBalance> {
        let e = self
            .energy_balance()
            .ok_or_else(|| crate::error::invalid("energies", "off", "on to check the balance"))?;
        if e.relative_error <= tolerance && e.is_finite() {
            Ok(e)
        } else {
            Err(crate::error::invalid(
                "energy balance relative error",
                format!("{:.3e} (tolerance {tolerance:e}; {e:?})", e.relative_error),
                "at most the tolerance",
            ))
        }
    }
}
