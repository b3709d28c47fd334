//! The solver's wall API: adding walls, driving them, and reading their reactions.
//!
//! Each wall has its own [`ContactTemplate`] of the solver's model type `M`: its ball–facet
//! contacts are made from it (e.g. soft-bond, unbonded, with `Method::Deformability`, for the
//! platens of docs/protocols.md §1.4 `ucs`). Walls are numbered in the order they were added; names
//! are unique. Walls cannot be removed (give a wall that is no longer needed a velocity of zero
//! and move it out of reach with [`Wall::translate`]).

use crate::contact::ContactTemplate;
use crate::error::{Result, invalid};
use crate::solver::{Solver, Timestep};
use crate::wall::Wall;
use contact_api::{ContactModel, Events, GapInterval, Method};
use nalgebra::Vector3;

impl<M: ContactModel> Solver<M> {
    fn check_wall(&self, w: usize) -> Result<()> {
        if w < self.walls.len() {
            Ok(())
        } else {
            Err(invalid(
                "wall index",
                w,
                &format!("< {} (the number of walls)", self.walls.len()),
            ))
        }
    }

    /// Adds `wall`, whose ball–facet contacts are made from `template`; returns its index.
    /// Finds its contacts at once (gap up to skin + proximity), computes their forces from the
    /// geometry (zero increments), adds them to the balls' loads and, with an automatic
    /// timestep, recomputes the timestep. Errors: a duplicate name or an invalid template.
    pub fn add_wall(&mut self, wall: Wall, template: ContactTemplate<M>) -> Result<usize> {
        template.model.validate()?;
        if self.walls.iter().any(|w| w.name() == wall.name()) {
            return Err(invalid(
                "wall name",
                format!("`{}`", wall.name()),
                "a name not used by another wall",
            ));
        }
        let w = self.walls.len();
        self.walls.push(wall);
        self.wall_contacts.push_template(template);
        if let Err(e) = self.detect_wall_contacts() {
            self.walls.pop();
            self.wall_contacts.pop_template();
            return Err(e);
        }
        let dt = if self.dt > 0.0 { self.dt } else { 1.0 };
        self.wall_contacts
            .compute_forces(&self.walls, &self.balls, dt, true, Some(w as u32));
        self.gather_loads();
        if matches!(self.params.timestep, Timestep::Auto { .. }) {
            self.recompute_timestep()?;
        }
        Ok(w)
    }

    /// Ball–facet detection for every wall (the wall part of [`Solver::rebuild`]).
    pub(crate) fn detect_wall_contacts(&mut self) -> Result<()> {
        let extra = self.skin + self.params.proximity;
        self.wall_contacts.detect(&self.walls, &self.balls, extra)?;
        for w in &mut self.walls {
            w.moved = Vector3::zeros();
        }
        Ok(())
    }

    /// The walls, in the order they were added.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Wall `w`, mutable (velocity, [`Wall::translate`]); an error when out of range. A move
    /// is taken into account by the Verlet check at the next cycle.
    pub fn wall_mut(&mut self, w: usize) -> Result<&mut Wall> {
        self.check_wall(w)?;
        Ok(&mut self.walls[w])
    }

    /// Index of the wall called `name`.
    pub fn wall_id(&self, name: &str) -> Option<usize> {
        self.walls.iter().position(|w| w.name() == name)
    }

    /// Sets the prescribed velocity of wall `w` (m/s, global), used from the next cycle on.
    pub fn set_wall_velocity(&mut self, w: usize, v: Vector3<f64>) -> Result<()> {
        self.wall_mut(w)?.set_velocity(v)
    }

    /// Force the balls exert on wall `w` at the last step (N, global): minus the sum of its
    /// contacts' forces on the balls, summed in contact order. A floor under a resting ball of
    /// mass m gets `m·g` (pointing down with gravity).
    pub fn wall_force(&self, w: usize) -> Result<Vector3<f64>> {
        self.check_wall(w)?;
        Ok(self.wall_contacts.wall_force(w))
    }

    /// The ball–facet contacts.
    pub fn wall_contacts(&self) -> &crate::contact::wall::WallContactSet<M> {
        &self.wall_contacts
    }

    /// The ball–facet contacts, mutable (properties).
    pub fn wall_contacts_mut(&mut self) -> &mut crate::contact::wall::WallContactSet<M> {
        &mut self.wall_contacts
    }

    /// Replaces the template of wall `w`'s contacts created from now on.
    pub fn set_wall_template(&mut self, w: usize, template: ContactTemplate<M>) -> Result<()> {
        self.check_wall(w)?;
        template.model.validate()?;
        self.wall_contacts.set_template(w, template);
        Ok(())
    }

    /// Applies `method` to the ball–facet contacts (of wall `wall`, or of all walls) whose last
    /// gap lies in `gaps`; returns how many were changed.
    pub fn apply_wall_method(
        &mut self,
        method: &Method,
        gaps: GapInterval,
        wall: Option<usize>,
    ) -> Result<usize> {
        if let Some(w) = wall {
            self.check_wall(w)?;
        }
        self.wall_contacts
            .apply_method(method, self.balls.radius(), gaps, wall)
    }

    /// Number of ball–facet contacts in each bond status (indexed as
    /// [`Solver::bond_counts`], which counts ball–ball contacts only).
    pub fn wall_bond_counts(&self) -> [usize; 6] {
        let c = &self.wall_contacts;
        let mut n = [0usize; 6];
        for (m, st) in c.models().iter().zip(c.states()) {
            n[crate::vtk::bond_status_code(m.bond_status(st)) as usize] += 1;
        }
        n
    }

    /// Number of ball–facet contacts whose last step raised every event of `events`
    /// ([`Solver::count_events`] counts ball–ball contacts only).
    pub fn count_wall_events(&self, events: Events) -> usize {
        self.wall_contacts
            .outputs()
            .iter()
            .filter(|o| o.events.contains(events))
            .count()
    }
}
