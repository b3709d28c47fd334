//! The divergence guard of [`Solver::run`]: a run that goes unstable stops at once, with an
//! error that says where and why, before a diverged number reaches a file.
//!
//! Two tests, and a third with energy bookkeeping on:
//! 1. **Non-finite state**, every cycle: the law of motion already reduces every ball's
//!    displacement to one number for the Verlet check, and a NaN or infinite position,
//!    velocity or force makes it non-finite ([`crate::cycle`]); so this costs no extra pass.
//! 2. **Energy budget**, every [`CHECK_EVERY`] cycles: the energy of the assembly cannot grow
//!    past what it held at the start of the run plus the work done on it,
//!    `K + U ≤ K₀ + U₀ + W` (K kinetic energy of the free degrees of freedom, U the strain
//!    energy in the contacts, W the boundary work; friction, damping and breakage only take
//!    energy out). W is integrated by the trapezoid rule from the boundary power `P` sampled at
//!    each check: `P = Σ_c F_c·(ε̇ ∘ S_c)` over the contacts that cross a periodic cell
//!    under a strain rate (S_c their image shift, [`Solver::cell_power`]) `− Σ F_c·v` over the fixed velocity components of balls (F_c their contact
//!    load), `− F_w·v_w` over walls (F_w the balls' force on the wall) and `+ Σ (F_app + m·g)·v`
//!    over the free components. The run stops when `K > FACTOR·(K₀ + U₀ + |W|)`.
//!
//! Why these numbers: an unstable leapfrog mode (timestep above its critical value) grows by
//! a constant factor per cycle, so its energy multiplies by orders of magnitude within a few
//! dozen cycles; [`FACTOR`] = 10 leaves room for the trapezoid's error on W when the power
//! changes between samples (the loading of the lab tests and the genesis servo are smooth on
//! the scale of [`CHECK_EVERY`] = 50 cycles) and still trips within a few checks of an
//! instability. The check is a pass over the balls and one over the contacts (strain energy,
//! and the cell stress under a strain rate) every 50 cycles: about 2 % of one cycle's work
//! spread over 50 cycles, well under the 2 % budget (measured: docs/stability.md).
//!
//! 3. **Energy balance**, at the same checks, when `energies = true`
//!    ([`Solver::set_energies`]): the budget then uses the book's boundary work, integrated
//!    every cycle, and the run also stops when the assembly holds more energy than the work
//!    put in by more than the balance's own bound, `−(W − ΔU − ΔK − D) > 2|W|/N + D_bonds +
//!    D_friction` (docs/stability.md §4.2). A timestep a little past the critical one creates
//!    energy too slowly to trip the budget in a short run, but not this.
//!
//! The error ([`SpecimenError::Diverged`]) names the cycle, the ball (fastest, or first
//! non-finite) or contact (first non-finite force), the timestep and the knob most likely at
//! fault: the timestep when it exceeds the current stable estimate, the loading rate when the
//! fastest ball moves more than a tenth of its radius per cycle, else the contact law's
//! stiffness and damping. The state is not saved: the checkpoints on disk are those of the
//! last good step.

use crate::body::Fixity;
use crate::cycle;
use crate::energy::EnergyBalance;
use crate::error::{Result, SpecimenError};
use crate::solver::{Solver, Timestep};
use contact_api::ContactModel;

/// Cycles between two energy checks.
pub const CHECK_EVERY: u64 = 50;
/// How far the kinetic energy may exceed the energy budget `K₀ + U₀ + |W|` before the run
/// is stopped (see the module docs).
pub const FACTOR: f64 = 10.0;

/// The energy budget of one run (start energy, work so far, the last power sample).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Guard {
    /// Cycle count of the next energy check.
    next: u64,
    /// `K₀ + U₀` (J).
    start: f64,
    /// Boundary work since the start (J).
    work: f64,
    /// Power at the last sample (W) and its time (s).
    power: f64,
    time: f64,
}

impl<M: ContactModel> Solver<M> {
    /// Kinetic energy of the free degrees of freedom (J): `½·m·v_k²` over free velocity
    /// components and `½·I·ω_k²` over free spin components. Fixed components move as they
    /// are told; their energy is not the assembly's to gain.
    pub fn kinetic_energy(&self) -> f64 {
        let b = &self.balls;
        let mut k = 0.0;
        for i in 0..b.len() {
            let (f, v, w) = (b.fixity()[i], b.vel()[i], b.spin()[i]);
            for c in 0..3 {
                if !f.velocity(c) {
                    k += 0.5 * b.mass()[i] * v[c] * v[c];
                }
                if !f.spin(c) {
                    k += 0.5 * b.inertia()[i] * w[c] * w[c];
                }
            }
        }
        k
    }

    /// Power of the boundary on the assembly now (W, positive when it feeds energy in): see
    /// the module docs for the terms.
    pub fn boundary_power(&self) -> f64 {
        let b = &self.balls;
        let g = self.params.gravity;
        let mut p = 0.0;
        for i in 0..b.len() {
            let f = b.fixity()[i];
            let (v, w) = (b.vel()[i], b.spin()[i]);
            let ext = b.applied_force()[i] + g * b.mass()[i];
            let contact = b.force()[i] - ext;
            for c in 0..3 {
                if f.velocity(c) {
                    p -= contact[c] * v[c];
                } else {
                    p += ext[c] * v[c];
                }
                if f.spin(c) {
                    p -= (b.moment()[i][c] - b.applied_moment()[i][c]) * w[c];
                } else {
                    p += b.applied_moment()[i][c] * w[c];
                }
            }
        }
        if self.domain.has_strain_rate() {
            p += self.cell_power();
        }
        for (k, wall) in self.walls.iter().enumerate() {
            if let Ok(f) = self.wall_force(k) {
                p -= f.dot(&wall.velocity());
            }
        }
        p
    }

    /// Power of a periodic cell under a strain rate on the contacts that cross it (W): the
    /// image of end 2 of such a contact moves with the cell, at `ε̇_k·S_k` on periodic axis k
    /// (S the image shift, whole cell lengths, of the branch vector), so the cell feeds
    /// `Σ_c F_c·(ε̇ ∘ S_c)` in (F_c the force on end 1). Not `V·σ:ε̇`, which also counts the
    /// affine part of every ball's unbalanced force: the balls are not moved affinely. Stop
    /// axes give nothing here (their boundary balls are loaded as fixed components). The
    /// shift is rounded to whole lengths, so the sum is right between a ball's move and the
    /// next force computation too.
    pub(crate) fn cell_power(&self) -> f64 {
        let rate = self.domain.strain_rate();
        let l = self.domain.lengths();
        let axes: Vec<usize> = (0..3)
            .filter(|&k| self.domain.is_periodic(k) && rate[k] != 0.0)
            .collect();
        if axes.is_empty() {
            return 0.0;
        }
        let pos = self.balls.pos();
        let mut p = 0.0;
        for (o, pair) in self.contacts.outputs().iter().zip(self.contacts.pairs()) {
            if !o.active {
                continue;
            }
            let d = pos[pair[1] as usize] - pos[pair[0] as usize];
            for &k in &axes {
                let shift = ((o.branch[k] - d[k]) / l[k]).round() * l[k];
                p += o.force[k] * rate[k] * shift;
            }
        }
        p
    }

    /// Starts the energy budget of a run at the current state.
    pub(crate) fn guard_start(&mut self) {
        self.guard = Guard {
            next: self.cycles + CHECK_EVERY,
            start: self.kinetic_energy() + self.contact_energies().strain,
            work: 0.0,
            power: self.boundary_power(),
            time: self.time,
        };
    }

    /// The energy check when it is due (see the module docs).
    #[inline]
    pub(crate) fn guard_check(&mut self) -> Result<()> {
        if self.cycles < self.guard.next {
            return Ok(());
        }
        self.guard_energy()
    }

    /// The energy check at the end of a run, when a cycle ran since the last one: a run
    /// shorter than [`CHECK_EVERY`] cycles (a fast loading at a large timestep reaches its
    /// strain in a few dozen) would otherwise end unchecked, whatever it did.
    pub(crate) fn guard_finish(&mut self) -> Result<()> {
        if self.cycles + CHECK_EVERY > self.guard.next {
            self.guard_energy()
        } else {
            Ok(())
        }
    }

    #[inline(never)]
    fn guard_energy(&mut self) -> Result<()> {
        let g = &mut self.guard;
        g.next = self.cycles + CHECK_EVERY;
        let kinetic = self.kinetic_energy();
        let power = self.boundary_power();
        let g = &mut self.guard;
        g.work += 0.5 * (g.power + power) * (self.time - g.time);
        g.power = power;
        g.time = self.time;
        // With bookkeeping on, its work is integrated every cycle: exact where the samples
        // every 50 cycles miss a burst of power (a loading fast enough to tear the grips off
        // between two samples would otherwise leave a budget of zero).
        let balance = self.energy_balance();
        let budget = match &balance {
            Some(e) => {
                (e.kinetic - e.kinetic_change)
                    + (e.strain - e.strain_change)
                    + e.boundary_work.abs()
            }
            None => self.guard.start + self.guard.work.abs(),
        };
        if kinetic.is_finite() && budget.is_finite() && kinetic <= FACTOR * budget {
            return match balance {
                Some(e) => self.guard_balance(&e),
                None => Ok(()),
            };
        }
        if !kinetic.is_finite() || !power.is_finite() {
            return Err(self.non_finite_error());
        }
        Err(self.diverged(format!(
            "kinetic energy {kinetic:.3e} J is more than {FACTOR} times the energy budget \
             {budget:.3e} J (start energy + boundary work)"
        )))
    }

    /// A [`SpecimenError::Diverged`] at this cycle for `why`, naming the fastest ball and the
    /// knob most likely to blame.
    fn diverged(&self, why: String) -> SpecimenError {
        let (ball, speed) = self.fastest_ball();
        SpecimenError::Diverged {
            cycle: self.cycles,
            at: format!("ball {ball} (fastest, {speed:.3e} m/s)"),
            timestep: self.dt,
            why,
            knob: self.likely_knob(ball, speed),
        }
    }

    /// With energy bookkeeping on, the sharper test: the assembly may not hold more energy
    /// than the work put in, `−(W − ΔU − ΔK − D) ≤ 2|W|/N + D_bonds + D_friction` (N cycles
    /// since bookkeeping started). The bound is the one the balance is checked against
    /// (docs/stability.md §4.2): the scheme's error on W plus the terms booked once per event.
    /// A timestep a little past the critical one creates energy slowly, never enough to
    /// trip the kinetic-energy budget in a short run, but it shows here.
    fn guard_balance(&self, e: &EnergyBalance) -> Result<()> {
        let Some(n) = self.energy_cycles() else {
            return Ok(());
        };
        let bound = e.bound(n);
        // Round-off of the sums themselves (terms of up to the largest one's size).
        let scale = e.term_scale();
        if e.residual >= -(bound + 1e-9 * scale) {
            return Ok(());
        }
        Err(self.diverged(format!(
            "the assembly created {:.3e} J of energy over {n} cycles (boundary work {:.3e} J, \
             strain change {:.3e} J, kinetic change {:.3e} J, dissipation {:.3e} J), more than \
             the balance's bound {bound:.3e} J",
            -e.residual, e.boundary_work, e.strain_change, e.kinetic_change, e.dissipation
        )))
    }

    /// The error of a state that became non-finite: the first ball with a non-finite
    /// position, velocity, spin, force or moment, or the first contact with a non-finite
    /// force.
    pub(crate) fn non_finite_error(&self) -> SpecimenError {
        let b = &self.balls;
        let bad = |v: &nalgebra::Vector3<f64>| !v.iter().all(|x| x.is_finite());
        let quantities: [(&str, &[nalgebra::Vector3<f64>]); 5] = [
            ("position", b.pos()),
            ("velocity", b.vel()),
            ("spin", b.spin()),
            ("force", b.force()),
            ("moment", b.moment()),
        ];
        let mut at = None;
        for (what, q) in quantities {
            if let Some(i) = q.iter().position(bad) {
                at = Some(format!("ball {i} ({what} not finite)"));
                break;
            }
        }
        let contact = self
            .contacts
            .outputs()
            .iter()
            .position(|o| bad(&o.force) || bad(&o.torque1) || bad(&o.torque2));
        let at = match (at, contact) {
            (Some(a), Some(c)) => {
                let p = self.contacts.pairs()[c];
                format!(
                    "{a}, contact {c} (balls {}–{}, force not finite)",
                    p[0], p[1]
                )
            }
            (Some(a), None) => a,
            (None, Some(c)) => {
                let p = self.contacts.pairs()[c];
                format!("contact {c} (balls {}–{}, force not finite)", p[0], p[1])
            }
            (None, None) => "the Verlet displacement bookkeeping".into(),
        };
        let (ball, speed) = self.fastest_ball();
        SpecimenError::Diverged {
            cycle: self.cycles,
            at,
            timestep: self.dt,
            why: "the state became non-finite (NaN or infinite)".into(),
            knob: self.likely_knob(ball, speed),
        }
    }

    /// The free ball with the largest finite speed (index, m/s); (0, 0) when none.
    fn fastest_ball(&self) -> (usize, f64) {
        let b = &self.balls;
        let mut best = (0, 0.0);
        for (i, v) in b.vel().iter().enumerate() {
            let s = v.norm();
            if b.fixity()[i] != Fixity::ALL && s.is_finite() && s > best.1 {
                best = (i, s);
            }
        }
        best
    }

    /// The setting most likely at fault (see the module docs).
    fn likely_knob(&self, ball: usize, speed: f64) -> String {
        let est = cycle::stable_timestep(&self.balls, &self.contacts, &self.wall_contacts, false);
        if let Some(est) = est
            && self.dt > est
        {
            return match self.params.timestep {
                Timestep::Fixed(dt) => format!(
                    "the fixed timestep {dt:.3e} s, above the stable estimate {est:.3e} s \
                     (use an automatic timestep, safety <= 1)"
                ),
                Timestep::Auto { safety, interval } => format!(
                    "the timestep: {:.3e} s is above the stable estimate {est:.3e} s \
                     (safety {safety}, recomputed every {interval} cycles: lower the safety \
                     or the interval)",
                    self.dt
                ),
            };
        }
        let r = self.balls.radius().get(ball).copied().unwrap_or(0.0);
        if r > 0.0 && speed * self.dt > 0.1 * r {
            return format!(
                "the loading rate: ball {ball} moves {:.3e} of its radius per cycle (lower the \
                 strain rate or the platen/wall velocity)",
                speed * self.dt / r
            );
        }
        "the contact law's stiffness or damping (the timestep is within its stable estimate)".into()
    }
}
