//! The ball engine: balls in a periodic or bounded box, their contacts through any
//! [`contact_api::ContactModel`], walls, and the PFC-style cycle that moves them.
//!
//! One cycle, in the order the data flows: timestep and law of motion ([`cycle`]), domain
//! update and wrap ([`domain`]), Verlet check and, when due, the broad phase ([`broadphase`])
//! merged into the contact list ([`contact`]), the force kernel of every ball–ball and
//! ball–facet contact ([`contact`], [`wall`]), and the gather of the loads on the balls
//! ([`body`]). [`solver`] runs it; [`measure`] reads stresses, porosity and energies off it;
//! [`checkpoint`], [`history`] and [`vtk`] write it out; [`guard`] stops a run that diverges.

pub mod body;
pub mod broadphase;
pub mod checkpoint;
pub mod contact;
pub mod cycle;
pub mod domain;
pub mod energy;
pub mod guard;
pub mod history;
pub mod measure;
pub mod solver;
pub mod vtk;
pub mod wall;
