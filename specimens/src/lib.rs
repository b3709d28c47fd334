//! # specimens — bondlab's assembly solver
//!
//! Balls in a box, contacts between them driven by any [`contact_api::ContactModel`], and the
//! machinery of a PFC-style cycle: broad phase with a Verlet skin, leapfrog integration with
//! local damping, automatic timestep, periodic strain-controlled domain, servo, measurements,
//! genesis of the brick specimen and checkpoints.
//!
//! Conventions (decisions.md): SI units; tension positive for contact forces and stresses;
//! contact normal from end 1 to end 2; the force a contact reports acts on end 1.

pub mod body;
pub mod broadphase;
pub mod checkpoint;
pub mod domain;
pub mod error;

pub use body::{Balls, Fixity};
pub use broadphase::{BroadPhase, Pair};
pub use domain::{Boundary, Domain};
pub use error::{Result, SpecimenError};
pub mod contact;
pub mod cycle;
pub mod solver;
pub mod vtk;

pub use contact::{ContactOutput, ContactSet, ContactTemplate};
pub use solver::{RunOptions, RunReport, Solver, SolverParams, StopReason, Timestep};
pub mod genesis;
pub mod measure;
pub mod packing;

pub use genesis::{BrickParams, GenesisReport, brick_genesis, distribute};
pub use measure::{Servo, ServoStatus};
