//! Rigid-block geometry: convex polyhedra with tagged faces, block generators (a jittered Kuhn
//! tetrahedral mesh of a box, a random ball packing and its Laguerre tessellation), trimming to a
//! faceted cylinder, face-adjacency contacts, and a polyhedral VTU writer.
//!
//! Conventions:
//! * units are model units (m in SI runs); inertia is per unit density;
//! * every face loop runs counter-clockwise seen from outside and every face plane `n·x = d` has
//!   its unit normal `n` pointing **out** of its block; a contact normal points from block `i`
//!   to block `j`;
//! * the contact length `h` follows docs/models/springnetwork.md §1: the seed-to-seed distance projected on the
//!   normal for blocks built from seeds (Laguerre), the centroid-to-centroid distance projected
//!   on the normal otherwise ([`LengthRule`]);
//! * faces carry a [`FaceTag`] (`Neighbour(id)`, `Clip(k)`, `Boundary(wall)`) through every
//!   clip, so contacts come from the tessellation, never from a geometric search;
//! * every generator is deterministic given its seed ([`rng::SplitMix64`]); bad input gives a
//!   [`GeometryError`], never a panic.
//!
//! Layout (one concept per file):
//! * [`plane`], [`polyhedron`], [`mass`]: [`Plane`], [`ConvexPolyhedron`] (box, tetrahedron,
//!   half-spaces, [`ConvexPolyhedron::clip`]), [`MassProperties`] (volume, centroid, inertia,
//!   aspect ratio);
//! * [`block`]: [`Block`] (id, group, shape, optional seed) and [`BlockSet`] (replication, tag
//!   queries);
//! * [`tetmesh`], [`bcc`]: [`tetmesh::TetMesh`], the jittered Kuhn or BCC mesh with guaranteed
//!   quality;
//! * [`delaunay`]: [`delaunay::UnstructuredMesh`], a Delaunay mesh of a well-spaced random
//!   point set with sliver perturbation (the unstructured tetrahedral variant);
//! * [`packing`], [`laguerre`]: random ball packing ([`packing::random_packing`]) and power
//!   cells ([`laguerre::Tessellator`], [`laguerre::GridPowerCells`], with
//!   [`laguerre::BruteForcePowerCells`] as a reference);
//! * [`trim`]: [`trim::Cylinder`], [`trim::trim_to_cylinder`], [`trim::SliverRule`];
//! * [`contacts`]: [`face_contacts`] → [`BlockContact`] (area, centroid, normal, `h`;
//!   [`BlockContact::ends`] gives the model's `ContactEnds::Faces`);
//! * [`specimen`]: the docs/protocols.md §3 cylinders ([`specimen::cylinder_tet`],
//!   [`specimen::cylinder_laguerre`]) and the §4 plate ([`specimen::plate_with_hole_tet`]);
//! * [`vtu`]: [`vtu::PolyhedraVtu`] (VTK_POLYHEDRON cells) and [`vtu::write_pvd`].

#![deny(missing_docs)]
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > 0.0)` is deliberate: it also rejects NaN"
)]

pub mod bcc;
pub mod block;
pub mod contacts;
pub mod delaunay;
pub mod error;
pub mod laguerre;
pub mod mass;
pub mod packing;
pub mod plane;
pub mod polyhedron;
pub mod rng;
pub mod specimen;
pub mod tetmesh;
pub mod trim;
pub mod vtu;

pub use block::{Block, BlockSet};
pub use contacts::{BlockContact, ContactOptions, LengthRule, face_contacts};
pub use error::{GeoResult, GeometryError};
pub use mass::MassProperties;
pub use plane::Plane;
pub use polyhedron::{ClipOutcome, ConvexPolyhedron, Face, FaceTag};
