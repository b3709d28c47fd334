//! The body-centred cubic (BCC) tetrahedral lattice of a box, for [`super::tetmesh::TetMesh`].
//!
//! Nodes are the grid corners, the cube centres and, on the box surface, the centres of the
//! boundary squares. Every square between two cubes with centres `C`, `C'` is cut into four
//! **disphenoids** `(C, C', P, Q)`, one per edge `PQ` of the square (volume `a³/12` on a cubic
//! grid, edges `a` twice and `a√3/2` four times); a square on the box surface with centre `F`
//! gives four **half disphenoids** `(C, F, P, Q)` (the disphenoid with a mirror image of `C`,
//! cut by the box face), so the box is tiled exactly.
//!
//! Why this lattice: every face of the unjittered mesh is a mirror plane of the two
//! tetrahedra that share it, so the line between their nodes is **perpendicular to the face**.
//! With `h` the node distance projected on the normal, `kn = ks = E/h` then carries the
//! continuum traction `E·ε·n` exactly under any uniform strain (the spring-network patch test),
//! as on Laguerre cells. On a Kuhn mesh (a cube cut into 6 tetrahedra) the centroid line of two
//! neighbours is oblique to their face, and the lattice is about 6 % too stiff for ν = 0.
//!
//! Node of a tetrahedron ([`TetNode`]): its centroid for a disphenoid; for a half disphenoid the
//! centroid of the whole disphenoid it was cut from, `(P + Q + 2·C⊥)/4` with `C⊥` the
//! projection of `C` on the box face (it lies on the boundary face of the half).

use nalgebra::Point3;

/// How the node (reference point) of a tetrahedron follows from the mesh nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TetNode {
    /// The centroid of the tetrahedron's four nodes.
    Centroid,
    /// The centroid of the whole disphenoid a half disphenoid was cut from:
    /// `(P + Q + 2·C⊥)/4`, `C⊥` the node `centre` with coordinate `axis` set to `at` (m).
    Mirrored {
        /// Mesh node of the cube centre `C`.
        centre: usize,
        /// Mesh nodes of the edge `PQ` on the box face.
        edge: [usize; 2],
        /// Axis normal to the box face.
        axis: usize,
        /// Coordinate of the box face on that axis (m).
        at: f64,
    },
}

impl TetNode {
    /// The node position (m) given the mesh nodes and the tetrahedron's own nodes.
    pub fn position(&self, nodes: &[Point3<f64>], tet: &[usize; 4]) -> Point3<f64> {
        match *self {
            TetNode::Centroid => {
                let s = tet
                    .iter()
                    .fold(nalgebra::Vector3::zeros(), |s, &i| s + nodes[i].coords);
                Point3::from(s / 4.0)
            }
            TetNode::Mirrored {
                centre,
                edge,
                axis,
                at,
            } => {
                let mut c = nodes[centre];
                c[axis] = at;
                Point3::from((nodes[edge[0]].coords + nodes[edge[1]].coords + 2.0 * c.coords) / 4.0)
            }
        }
    }
}

/// The unjittered BCC lattice of a grid with `div` cubes per axis.
pub struct BccLattice {
    /// Node grid indices: corner `(i, j, k)` has integer coordinates `2·(i, j, k)`, a cube
    /// centre `2·(i, j, k) + (1, 1, 1)`, a boundary square centre the square's midpoint; the
    /// position is `min + index·spacing/2`.
    pub index: Vec<[usize; 3]>,
    /// Tetrahedra (mesh nodes), in no particular orientation.
    pub tets: Vec<[usize; 4]>,
    /// Cube volume over the nominal volume of each tetrahedron (12 or 24).
    pub volume_scale: Vec<f64>,
    /// Node rule of each tetrahedron.
    pub node_rule: Vec<TetNode>,
    /// For each boundary half: `(axis, side)` of its box face, with side 0 at `min`, 1 at
    /// `max`; `None` for interior disphenoids. Used to place [`TetNode::Mirrored`].
    pub face: Vec<Option<(usize, usize)>>,
}

impl BccLattice {
    /// Builds the node list and the tetrahedra of a `div[0] × div[1] × div[2]` grid.
    pub fn new(div: [usize; 3]) -> BccLattice {
        let (nx, ny, nz) = (div[0] + 1, div[1] + 1, div[2] + 1);
        let mut index = Vec::with_capacity(nx * ny * nz + 4 * div[0] * div[1] * div[2]);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    index.push([2 * i, 2 * j, 2 * k]);
                }
            }
        }
        let corner = |c: [usize; 3]| c[0] + nx * (c[1] + ny * c[2]);
        let n_corner = index.len();
        for k in 0..div[2] {
            for j in 0..div[1] {
                for i in 0..div[0] {
                    index.push([2 * i + 1, 2 * j + 1, 2 * k + 1]);
                }
            }
        }
        let centre = |c: [usize; 3]| n_corner + c[0] + div[0] * (c[1] + div[1] * c[2]);
        let mut lat = BccLattice {
            index,
            tets: Vec::new(),
            volume_scale: Vec::new(),
            node_rule: Vec::new(),
            face: Vec::new(),
        };
        for k in 0..div[2] {
            for j in 0..div[1] {
                for i in 0..div[0] {
                    let c = [i, j, k];
                    for a in 0..3 {
                        let (b, d) = ((a + 1) % 3, (a + 2) % 3);
                        // The square on the + side of the cube along `a`, and on the − side
                        // when it is on the box surface.
                        let mut sides = vec![(c[a] + 1, 1usize)];
                        if c[a] == 0 {
                            sides.push((0, 0));
                        }
                        for (level, side) in sides {
                            let sq = |u: usize, v: usize| {
                                let mut p = [0usize; 3];
                                p[a] = level;
                                p[b] = c[b] + u;
                                p[d] = c[d] + v;
                                corner(p)
                            };
                            let ring = [sq(0, 0), sq(1, 0), sq(1, 1), sq(0, 1)];
                            let other = if side == 1 && level < div[a] {
                                let mut n = c;
                                n[a] += 1;
                                Some(centre(n))
                            } else {
                                None
                            };
                            let apex = match other {
                                Some(n) => n,
                                None => {
                                    let mut p = [0usize; 3];
                                    p[a] = 2 * level;
                                    p[b] = 2 * c[b] + 1;
                                    p[d] = 2 * c[d] + 1;
                                    lat.index.push(p);
                                    lat.index.len() - 1
                                }
                            };
                            for e in 0..4 {
                                let (p, q) = (ring[e], ring[(e + 1) % 4]);
                                lat.tets.push([centre(c), apex, p, q]);
                                match other {
                                    Some(_) => {
                                        lat.volume_scale.push(12.0);
                                        lat.node_rule.push(TetNode::Centroid);
                                        lat.face.push(None);
                                    }
                                    None => {
                                        lat.volume_scale.push(24.0);
                                        lat.node_rule.push(TetNode::Mirrored {
                                            centre: centre(c),
                                            edge: [p, q],
                                            axis: a,
                                            at: 0.0,
                                        });
                                        lat.face.push(Some((a, usize::from(level != 0))));
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        lat
    }
}
