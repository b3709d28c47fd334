//! Measurements on a solver: cell stress, porosity, coordination number, and the stress servo
//! of docs/protocols.md §1.1.

use crate::error::{Result, check_range};
use crate::solver::Solver;
use contact_api::{ContactModel, Energies};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

impl<M: ContactModel> Solver<M> {
    /// Average stress of the whole cell (Pa), **tension positive**:
    /// `σ = (1/V)·Σ_c F_c ⊗ l_c`, with `F_c` the force on ball 1 (global), `l_c` the branch
    /// vector from ball 1 to (the minimum image of) ball 2, V the domain volume. A compressed
    /// packing gives negative diagonal terms. Summed sequentially in contact order.
    ///
    /// Ball–ball contacts only: a ball–facet contact has no branch vector to a body of the
    /// cell, and the walls' load is a boundary traction on the assembly, not a stress carried
    /// across the periodic cell. For a wall-loaded specimen use [`Solver::sphere_stress`] or
    /// [`Solver::wall_force`] over the wall area.
    pub fn cell_stress(&self) -> Matrix3<f64> {
        let mut s = Matrix3::zeros();
        for o in self.contacts.outputs() {
            if o.active {
                s += o.force * o.branch.transpose();
            }
        }
        s / self.domain.volume()
    }

    /// Measurement-sphere stress (Pa, tension positive; docs/assembly.md §6): over the balls whose
    /// centre lies inside the sphere (centre `c`, radius `radius`, minimum image),
    /// `σ = ((1 − n)/ΣV_b)·Σ_b Σ_c (x_c − x_b) ⊗ F_c`, with `F_c` the force on ball b and `n`
    /// the sphere's porosity from the exact ball–sphere intersection volumes (overlaps between
    /// balls not subtracted). The contacts `c` of a ball are its ball–ball and its ball–facet
    /// contacts (a platen's load on the balls inside the sphere counts). Returns `(σ, n)`; zero
    /// stress when no ball is inside.
    pub fn sphere_stress(&self, centre: Vector3<f64>, radius: f64) -> Result<(Matrix3<f64>, f64)> {
        check_range(
            "measurement sphere radius (m)",
            radius,
            f64::MIN_POSITIVE,
            f64::MAX,
            "(0, inf)",
        )?;
        let b = &self.balls;
        let c = &self.contacts;
        let v_sphere = sphere_volume(radius);
        let mut v_in = 0.0;
        let mut v_cut = 0.0;
        let mut sum = Matrix3::zeros();
        for k in 0..b.len() {
            let (d, _) = self.domain.min_image(b.pos()[k] - centre);
            let dist = d.norm();
            let r = b.radius()[k];
            v_cut += lens_volume(radius, r, dist);
            if dist >= radius {
                continue;
            }
            v_in += sphere_volume(r);
            for &e in c.ball_contacts(k) {
                let ci = (e >> 1) as usize;
                let o = &c.outputs()[ci];
                if !o.active {
                    continue;
                }
                let p = c.pairs()[ci];
                let n = c.frame(ci).normal;
                let arm1 = n * (b.radius()[p[0] as usize] + 0.5 * o.gap);
                let (arm, f) = if e & 1 == 0 {
                    (arm1, o.force)
                } else {
                    (arm1 - o.branch, -o.force)
                };
                sum += f * arm.transpose();
            }
            let wc = &self.wall_contacts;
            for ci in wc.ball_range(k) {
                let o = &wc.outputs()[ci];
                if o.active {
                    sum += o.force * (o.point - b.pos()[k]).transpose();
                }
            }
        }
        let porosity = 1.0 - v_cut / v_sphere;
        if v_in <= 0.0 {
            return Ok((Matrix3::zeros(), porosity));
        }
        Ok((sum * ((1.0 - porosity) / v_in), porosity))
    }

    /// Number of contacts whose last step raised every event of `events` (e.g.
    /// `Events::BOND_BROKE_TENSION`). Call after each cycle to accumulate totals.
    pub fn count_events(&self, events: contact_api::Events) -> usize {
        self.contacts
            .outputs()
            .iter()
            .filter(|o| o.events.contains(events))
            .count()
    }

    /// Number of contacts in each bond status, indexed by [`crate::vtk::bond_status_code`]
    /// (unbonded, bonded, softening, sliding, broken in tension, broken in shear).
    pub fn bond_counts(&self) -> [usize; 6] {
        let c = &self.contacts;
        let mut n = [0usize; 6];
        for (m, st) in c.models().iter().zip(c.states()) {
            n[crate::vtk::bond_status_code(m.bond_status(st)) as usize] += 1;
        }
        n
    }

    /// Energies of every ball–ball and ball–facet contact summed (J): the strain energy stored
    /// now and what each mechanism dissipated so far. The dissipation totals grow only while
    /// energy bookkeeping is on ([`Solver::set_energies`](crate::energy)); the strain energy is read from the
    /// forces and is right either way. Contacts that were removed took their totals with them.
    pub fn contact_energies(&self) -> Energies {
        let mut sum = Energies::default();
        let c = &self.contacts;
        for (m, st) in c.models().iter().zip(c.states()) {
            sum += m.energies(st);
        }
        let w = &self.wall_contacts;
        for (m, st) in w.models().iter().zip(w.states()) {
            sum += m.energies(st);
        }
        sum
    }

    /// Porosity of the domain `1 − Σ V_ball / V` (overlaps not subtracted, as the genesis
    /// target is defined).
    pub fn porosity(&self) -> f64 {
        1.0 - self.balls.solid_volume() / self.domain.volume()
    }

    /// Coordination number: `2 × (active contacts) / (number of balls)`.
    pub fn coordination_number(&self) -> f64 {
        if self.balls.is_empty() {
            return 0.0;
        }
        2.0 * self.contacts.active_count() as f64 / self.balls.len() as f64
    }
}

/// Volume (m³) of the intersection of a sphere of radius `big` with a ball of radius `r`
/// whose centre is `d` away.
pub fn lens_volume(big: f64, r: f64, d: f64) -> f64 {
    if d >= big + r {
        0.0
    } else if d <= (big - r).abs() {
        sphere_volume(big.min(r))
    } else {
        PI * (big + r - d).powi(2)
            * (d * d + 2.0 * d * r - 3.0 * r * r + 2.0 * d * big + 6.0 * r * big - 3.0 * big * big)
            / (12.0 * d)
    }
}

/// Solid volume fraction helper: volume of a sphere of radius `r` (m³).
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * PI * r * r * r
}

/// The isotropic/axial stress servo of docs/protocols.md §1.1: the domain is the loading device.
///
/// Every call measures the cell stress and sets each axial strain rate of a *controlled* axis to
/// `ε̇_k = gain·(target_k − σ_kk)` (1/s; gain in 1/(Pa·s)). Targets are tension positive, so a
/// compressive target (negative) shrinks the box while the measured stress is above it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    /// Target diagonal stress (Pa), tension positive.
    pub target: Vector3<f64>,
    /// Which axes are controlled (uncontrolled axes keep their strain rate).
    pub controlled: [bool; 3],
    /// Gain (1/(Pa·s)), > 0.
    pub gain: f64,
    /// Relative tolerance on each controlled component, > 0.
    pub tolerance: f64,
    /// Average-ratio limit for "reached".
    pub ratio_limit: f64,
}

/// What one servo update saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoStatus {
    /// Measured diagonal cell stress (Pa).
    pub stress: Vector3<f64>,
    /// Average mechanical ratio.
    pub ratio: f64,
    /// True when every controlled component is within tolerance and the ratio is at or
    /// below the limit.
    pub reached: bool,
}

impl Servo {
    /// An isotropic servo to `target` (Pa) on all three axes.
    pub fn isotropic(target: f64, gain: f64, tolerance: f64, ratio_limit: f64) -> Result<Self> {
        let s = Servo {
            target: Vector3::repeat(target),
            controlled: [true; 3],
            gain,
            tolerance,
            ratio_limit,
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        for k in 0..3 {
            check_range(
                "servo target (Pa)",
                self.target[k],
                f64::MIN,
                f64::MAX,
                "finite",
            )?;
        }
        check_range(
            "servo gain",
            self.gain,
            f64::MIN_POSITIVE,
            f64::MAX,
            "(0, inf)",
        )?;
        check_range(
            "servo tolerance",
            self.tolerance,
            f64::MIN_POSITIVE,
            f64::MAX,
            "(0, inf)",
        )?;
        check_range(
            "servo ratio limit",
            self.ratio_limit,
            0.0,
            f64::MAX,
            "[0, inf)",
        )?;
        Ok(())
    }

    /// True when every controlled component of `stress` is within the tolerance of its target
    /// (relative; absolute `tolerance` Pa when the target is 0).
    pub fn within_tolerance(&self, stress: &Vector3<f64>) -> bool {
        (0..3).all(|k| {
            !self.controlled[k] || {
                let t = self.target[k];
                let scale = if t != 0.0 { t.abs() } else { 1.0 };
                (stress[k] - t).abs() <= self.tolerance * scale
            }
        })
    }

    /// Measures, sets the strain rates of the controlled axes, and reports.
    pub fn update<M: ContactModel>(&self, solver: &mut Solver<M>) -> Result<ServoStatus> {
        let s = solver.cell_stress();
        let stress = Vector3::new(s[(0, 0)], s[(1, 1)], s[(2, 2)]);
        let ratio = solver.average_ratio();
        let mut rate = solver.domain().strain_rate();
        for k in 0..3 {
            if self.controlled[k] {
                rate[k] = self.gain * (self.target[k] - stress[k]);
            }
        }
        solver.domain_mut().set_strain_rate(rate)?;
        Ok(ServoStatus {
            stress,
            ratio,
            reached: self.within_tolerance(&stress) && ratio <= self.ratio_limit,
        })
    }
}
