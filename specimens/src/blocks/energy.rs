//! The divergence guard and the energy balance of a block assembly, as the ball solver's
//! ([`crate::guard`], [`crate::energy`]).
//!
//! Energies (J), with the inertial masses (under density scaling the scaled ones and Δt = 1,
//! so the energies are those of the scaled dynamics the cycle integrates):
//! * `K`, kinetic: `½·m·v_k²` over free velocity components, and `½·ω·L` for blocks whose
//!   spin is free on every axis (a block with a fixed spin axis moves as it is told about it;
//!   its rotation is not counted);
//! * `U`, strain: the contact models' stored energy, summed;
//! * `W`, boundary work: per cycle `½·(P_a + P_b)·Δt`, the power
//!   `P = − Σ F_c,k·v_k` over fixed velocity components (F_c the contact load on the block)
//!   `− Σ M_c,k·ω_k` over fixed spin components `+ Σ F_a·v + M_a·ω` over free ones (F_a, M_a
//!   the applied loads) sampled with the step's velocities and the forces it starts from
//!   (`P_a`) and ends with (`P_b`);
//! * `D`, dissipation: the contact models' totals (slip, dashpot, softening, breakage; the
//!   block contacts always book them) and local damping, the work of the damping force over
//!   the step, `−f_d·½(v_old + v_new)·Δt` per free component (the rotation with the moment and
//!   ω the same way).
//!
//! The guard checks every cycle that the motion is finite (one sum the law of motion makes,
//! [`super::motion::integrate`]) and every [`crate::guard::CHECK_EVERY`] cycles that
//! `K ≤ FACTOR·(K₀ + U₀ + |W|)` (K₀, U₀ at the start of the [`BlockAssembly::cycle`] call,
//! W since then), with [`crate::guard::FACTOR`]: the ball solver's reasons hold unchanged
//! for the leapfrog of the blocks.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::assembly::BlockAssembly;
use super::context::BlockModel;
use super::error::{BlockError, BlockResult};
use super::motion::sign;
use crate::guard::{CHECK_EVERY, FACTOR};

/// The running state of the guard and (when on) the energy balance; not saved, and not part
/// of an assembly's equality (a restored assembly equals the saved one).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct BlockWatch {
    /// Guard: next check, `K₀ + U₀`, work since the start, last power and its time.
    next: u64,
    start: f64,
    work: f64,
    power: f64,
    time: f64,
    /// Energy balance, while on.
    book: Option<BlockBook>,
}

impl PartialEq for BlockWatch {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct BlockBook {
    strain0: f64,
    kinetic0: f64,
    dissipated0: f64,
    work: f64,
    damping: f64,
}

/// The energy balance of a block assembly (J; module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BlockEnergyBalance {
    /// Boundary work W since bookkeeping started (J, positive in).
    pub boundary_work: f64,
    /// Change of strain energy ΔU (J).
    pub strain_change: f64,
    /// Change of kinetic energy ΔK (J).
    pub kinetic_change: f64,
    /// The contact models' dissipation (slip, dashpot, softening, breakage) (J).
    pub contacts: f64,
    /// Local damping (J).
    pub damping: f64,
    /// `W − ΔU − ΔK − D` (J).
    pub residual: f64,
    /// `|residual| / max(|W|, |ΔU|, |ΔK|, |D|)` (-), 0 when all are 0.
    pub relative_error: f64,
}

impl<M: BlockModel> BlockAssembly<M> {
    /// Kinetic energy of the free degrees of freedom (J; module docs).
    pub fn free_kinetic_energy(&self) -> f64 {
        let b = &self.blocks;
        let mut k = 0.0;
        for i in 0..b.len() {
            let f = b.fixity[i];
            for c in 0..3 {
                if !f.velocity(c) {
                    k += 0.5 * b.inertial_mass[i] * b.vel[i][c] * b.vel[i][c];
                }
            }
            if !(f.spin(0) || f.spin(1) || f.spin(2)) {
                k += 0.5 * b.omega[i].dot(&b.ang_mom[i]);
            }
        }
        k
    }

    /// Strain energy in the contacts and what they dissipated so far (J).
    fn contact_energy(&self) -> (f64, f64) {
        let c = &self.contacts;
        let mut e = contact_api::Energies::default();
        for (m, s) in c.model.iter().zip(&c.state) {
            e += m.energies(s);
        }
        (e.strain, e.total_dissipated())
    }

    /// Boundary power on the assembly now (W, positive in; module docs).
    pub fn boundary_power(&self) -> f64 {
        let b = &self.blocks;
        let mut p = 0.0;
        for i in 0..b.len() {
            let f = b.fixity[i];
            let (mut fa, mut ma) = (Vector3::zeros(), Vector3::zeros());
            for (force, arm) in &b.applied[i] {
                fa += force;
                ma += arm.cross(force);
            }
            let (fc, mc) = (b.force[i] - fa, b.moment[i] - ma);
            for c in 0..3 {
                if f.velocity(c) {
                    p -= fc[c] * b.vel[i][c];
                } else {
                    p += fa[c] * b.vel[i][c];
                }
                if f.spin(c) {
                    p -= mc[c] * b.omega[i][c];
                } else {
                    p += ma[c] * b.omega[i][c];
                }
            }
        }
        p
    }

    /// Turns the energy balance on (from the current state) or off; off by default. The
    /// motion is the same bits either way.
    pub fn set_energies(&mut self, on: bool) {
        if !on {
            self.watch.book = None;
        } else if self.watch.book.is_none() {
            let (strain0, dissipated0) = self.contact_energy();
            self.watch.book = Some(BlockBook {
                strain0,
                kinetic0: self.free_kinetic_energy(),
                dissipated0,
                ..Default::default()
            });
        }
    }

    /// The energy balance since [`Self::set_energies`]`(true)`; `None` while off.
    pub fn energy_balance(&self) -> Option<BlockEnergyBalance> {
        let book = self.watch.book?;
        let (u, d) = self.contact_energy();
        let (du, dk) = (u - book.strain0, self.free_kinetic_energy() - book.kinetic0);
        let contacts = d - book.dissipated0;
        let dissipation = contacts + book.damping;
        let residual = book.work - du - dk - dissipation;
        let scale = book
            .work
            .abs()
            .max(du.abs())
            .max(dk.abs())
            .max(dissipation.abs());
        Some(BlockEnergyBalance {
            boundary_work: book.work,
            strain_change: du,
            kinetic_change: dk,
            contacts,
            damping: book.damping,
            residual,
            relative_error: if scale > 0.0 {
                residual.abs() / scale
            } else {
                0.0
            },
        })
    }

    pub(crate) fn booking(&self) -> bool {
        self.watch.book.is_some()
    }

    /// Before the law of motion of a booked cycle: the velocities it starts from.
    pub(crate) fn book_before(&self) -> Vec<[Vector3<f64>; 2]> {
        let b = &self.blocks;
        (0..b.len()).map(|i| [b.vel[i], b.omega[i]]).collect()
    }

    /// After the law of motion: local damping's work, and the power with the old forces.
    pub(crate) fn book_after_motion(&mut self, old: &[[Vector3<f64>; 2]]) {
        let (dt, alpha) = (self.dt, self.params.damping);
        let b = &self.blocks;
        let mut damping = 0.0;
        for i in 0..b.len() {
            let f = b.fixity[i];
            let [v0, w0] = old[i];
            for c in 0..3 {
                if !f.velocity(c) {
                    let fd = -alpha * b.force[i][c].abs() * sign(v0[c]);
                    damping -= fd * 0.5 * (v0[c] + b.vel[i][c]) * dt;
                }
            }
            if !(f.spin(0) || f.spin(1) || f.spin(2)) {
                for c in 0..3 {
                    let md = -alpha * b.moment[i][c].abs() * sign(w0[c]);
                    damping -= md * 0.5 * (w0[c] + b.omega[i][c]) * dt;
                }
            }
        }
        let p = self.boundary_power();
        if let Some(book) = self.watch.book.as_mut() {
            book.damping += damping;
            book.work += 0.5 * p * dt;
        }
    }

    /// After the gather: the power with the new forces.
    pub(crate) fn book_after_gather(&mut self) {
        let p = self.boundary_power();
        let dt = self.dt;
        if let Some(book) = self.watch.book.as_mut() {
            book.work += 0.5 * p * dt;
        }
    }

    /// Starts the guard's energy budget for a call of `n` cycles (only when a check falls in
    /// it: the start costs a pass over the contacts).
    pub(crate) fn guard_start(&mut self, n: u64) {
        let next = (self.cycles / CHECK_EVERY + 1) * CHECK_EVERY;
        if self.cycles + n < next {
            self.watch.next = u64::MAX;
            return;
        }
        let (u, _) = self.contact_energy();
        self.watch.next = next;
        self.watch.start = self.free_kinetic_energy() + u;
        self.watch.work = 0.0;
        self.watch.power = self.boundary_power();
        self.watch.time = self.cycles as f64 * self.dt;
    }

    /// The guard after a cycle: `motion` is the law of motion's finite-state sum.
    #[inline]
    pub(crate) fn guard_check(&mut self, motion: f64) -> BlockResult<()> {
        if !motion.is_finite() {
            return Err(self.non_finite());
        }
        if self.cycles < self.watch.next {
            return Ok(());
        }
        self.guard_energy()
    }

    #[inline(never)]
    fn guard_energy(&mut self) -> BlockResult<()> {
        self.watch.next = self.cycles + CHECK_EVERY;
        let k = self.free_kinetic_energy();
        let p = self.boundary_power();
        let t = self.cycles as f64 * self.dt;
        let w = &mut self.watch;
        w.work += 0.5 * (w.power + p) * (t - w.time);
        w.power = p;
        w.time = t;
        let budget = w.start + w.work.abs();
        if k.is_finite() && budget.is_finite() && k <= FACTOR * budget {
            return Ok(());
        }
        if !k.is_finite() || !p.is_finite() {
            return Err(self.non_finite());
        }
        let (block, speed) = (0..self.blocks.len())
            .map(|i| (i, self.blocks.vel[i].norm()))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        Err(BlockError::Diverged {
            cycle: self.cycles,
            block,
            timestep: self.dt,
            why: format!(
                "kinetic energy {k:.3e} J is more than {FACTOR} times the energy budget \
                 {budget:.3e} J (start {:.3e} J + boundary work {:.3e} J); fastest block \
                 {block} at {speed:.3e}",
                self.watch.start, self.watch.work
            ),
        })
    }

    /// The error of a non-finite state: the first block with a non-finite position,
    /// velocity or spin.
    pub(crate) fn non_finite(&self) -> BlockError {
        let b = &self.blocks;
        let block = (0..b.len())
            .find(|&k| {
                !b.pos[k]
                    .iter()
                    .chain(b.vel[k].iter())
                    .chain(b.omega[k].iter())
                    .all(|x| x.is_finite())
            })
            .unwrap_or(0);
        BlockError::NonFinite {
            cycle: self.cycles,
            block,
        }
    }
}
