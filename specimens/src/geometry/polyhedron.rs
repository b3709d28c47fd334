//! Convex polyhedra with tagged faces: construction, plane clipping, measures.
//!
//! Conventions: lengths in metres (model units), every face loop is ordered counter-clockwise
//! seen from outside, so the right-hand rule gives the **outward** normal, and each face stores
//! its plane `n·x = d` with `n` pointing out of the solid.

use serde::{Deserialize, Serialize};
use std::collections::HashMap;

use nalgebra::{Point3, Vector3};

use super::error::{GeoResult, GeometryError, check_box, finite};
use super::mass::MassProperties;
use super::plane::Plane;

/// Relative tolerance of the plane classification: a vertex within `CLIP_REL_TOL · size` of a
/// cutting plane counts as lying on it (`size` = the bounding-box diagonal of the polyhedron).
pub const CLIP_REL_TOL: f64 = 1e-11;

/// Where a face came from, kept through clipping so that contacts and boundaries can be found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum FaceTag {
    /// Shared with the block of this id (a tessellation neighbour).
    Neighbour(usize),
    /// Made by the clip plane of this index (e.g. the facets of a trimming cylinder).
    Clip(usize),
    /// On the wall of this index of the generating box: `2·axis + side`, i.e. 0 = −x, 1 = +x,
    /// 2 = −y, 3 = +y, 4 = −z, 5 = +z.
    Boundary(usize),
}

/// One planar face: a vertex loop (indices into the polyhedron's vertices, counter-clockwise
/// seen from outside), its outward plane and its tag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Face {
    /// Vertex indices, counter-clockwise seen from outside; at least 3.
    pub vertices: Vec<usize>,
    /// Outward plane of the face (unit normal out of the solid).
    pub plane: Plane,
    /// Origin of the face.
    pub tag: FaceTag,
}

/// Result of [`ConvexPolyhedron::clip`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ClipOutcome {
    /// The plane misses the solid (or only touches it): nothing changed.
    Untouched,
    /// The solid was cut; a new face carries the clip tag.
    Cut,
    /// Nothing is left inside the plane: the polyhedron is now empty.
    Removed,
}

/// A convex polyhedron with tagged faces (units: m).
///
/// May be *empty* (no vertices, no faces) after clipping everything away; measures of an empty
/// polyhedron are zero.
///
/// Serialises as `{ vertices, faces }`; deserialising validates like [`Self::from_parts`]
/// (an empty polyhedron is accepted).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "PolyhedronParts")]
pub struct ConvexPolyhedron {
    vertices: Vec<Point3<f64>>,
    faces: Vec<Face>,
}

/// The raw fields of a [`ConvexPolyhedron`], checked on deserialisation.
#[derive(Deserialize)]
struct PolyhedronParts {
    vertices: Vec<Point3<f64>>,
    faces: Vec<Face>,
}

impl TryFrom<PolyhedronParts> for ConvexPolyhedron {
    type Error = GeometryError;

    fn try_from(p: PolyhedronParts) -> GeoResult<Self> {
        if p.vertices.is_empty() && p.faces.is_empty() {
            return Ok(ConvexPolyhedron::default());
        }
        ConvexPolyhedron::from_parts(p.vertices, p.faces)
    }
}

/// Area (m²), unit outward normal and area centroid of a planar vertex loop.
pub(crate) fn polygon_measures(
    vertices: &[Point3<f64>],
    lp: &[usize],
) -> (f64, Vector3<f64>, Point3<f64>) {
    let p0 = vertices[lp[0]];
    let mut area_vec = Vector3::zeros();
    for k in 1..lp.len().saturating_sub(1) {
        area_vec += (vertices[lp[k]] - p0).cross(&(vertices[lp[k + 1]] - p0));
    }
    let area2 = area_vec.norm();
    if area2 == 0.0 {
        let mean = lp
            .iter()
            .fold(Vector3::zeros(), |s, &i| s + vertices[i].coords)
            / lp.len() as f64;
        return (0.0, Vector3::zeros(), Point3::from(mean));
    }
    let n = area_vec / area2;
    let mut moment = Vector3::zeros();
    for k in 1..lp.len() - 1 {
        let a = vertices[lp[k]] - p0;
        let b = vertices[lp[k + 1]] - p0;
        let w = a.cross(&b).dot(&n);
        moment += (a + b) * (w / 3.0);
    }
    let centroid = p0 + moment / area2;
    (0.5 * area2, n, centroid)
}

/// The loop that closes an open, consistently oriented surface with a single hole: the
/// reversed boundary edges (edges whose reverse no face has), chained. `None` if the boundary
/// is empty, branches, or is not a single loop.
fn chain_boundary(faces: &[Face]) -> Option<Vec<usize>> {
    let mut directed: HashMap<(usize, usize), u32> = HashMap::new();
    for f in faces {
        let n = f.vertices.len();
        for k in 0..n {
            *directed
                .entry((f.vertices[k], f.vertices[(k + 1) % n]))
                .or_insert(0) += 1;
        }
    }
    // Cap edge v→u for every boundary edge u→v.
    let mut next: HashMap<usize, usize> = HashMap::new();
    for (&(u, v), &c) in &directed {
        if c != 1 {
            return None;
        }
        if !directed.contains_key(&(v, u)) && next.insert(v, u).is_some() {
            return None;
        }
    }
    let start = *next.keys().min()?;
    let mut lp = vec![start];
    let mut cur = next[&start];
    while cur != start {
        if lp.len() > next.len() {
            return None;
        }
        lp.push(cur);
        cur = *next.get(&cur)?;
    }
    (lp.len() == next.len()).then_some(lp)
}

/// Points `ids` ordered counter-clockwise about `plane`'s normal, around their mean.
fn angle_sorted(vertices: &[Point3<f64>], ids: &[usize], plane: &Plane) -> Vec<usize> {
    let mean = ids
        .iter()
        .fold(Vector3::zeros(), |acc, &i| acc + vertices[i].coords)
        / ids.len() as f64;
    let n = plane.normal.into_inner();
    let helper = if n.x.abs() < 0.6 {
        Vector3::x()
    } else if n.y.abs() < 0.6 {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let u = n.cross(&helper).normalize();
    let v = n.cross(&u);
    let mut keyed: Vec<(f64, usize)> = ids
        .iter()
        .map(|&i| {
            let d = vertices[i].coords - mean;
            (d.dot(&v).atan2(d.dot(&u)), i)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    keyed.into_iter().map(|(_, i)| i).collect()
}

impl ConvexPolyhedron {
    /// Builds a polyhedron from raw parts, checking indices and finiteness.
    ///
    /// Faces must be convex, planar, ordered counter-clockwise from outside, and together close
    /// the surface; only indices and loop lengths are checked here ([`Self::is_closed`] checks
    /// the edge pairing).
    pub fn from_parts(vertices: Vec<Point3<f64>>, faces: Vec<Face>) -> GeoResult<Self> {
        for v in &vertices {
            for c in v.iter() {
                finite(*c, "vertex coordinate")?;
            }
        }
        for f in &faces {
            if f.vertices.len() < 3 || f.vertices.iter().any(|&i| i >= vertices.len()) {
                return Err(GeometryError::InvalidInput(format!(
                    "face {:?} has fewer than 3 vertices or an index out of range",
                    f.tag
                )));
            }
        }
        if faces.len() < 4 {
            return Err(GeometryError::InvalidInput(format!(
                "a polyhedron needs at least 4 faces, got {}",
                faces.len()
            )));
        }
        Ok(ConvexPolyhedron { vertices, faces })
    }

    /// The axis-aligned box `[min, max]` with faces tagged `Boundary(0..6)` (see [`FaceTag`]).
    ///
    /// Errors unless `min < max` on every axis and all values are finite.
    pub fn cuboid(min: Point3<f64>, max: Point3<f64>) -> GeoResult<Self> {
        check_box(&min, &max)?;
        // Vertex index bit b0 -> x, b1 -> y, b2 -> z.
        let vertices: Vec<Point3<f64>> = (0..8)
            .map(|i| {
                Point3::new(
                    if i & 1 == 0 { min.x } else { max.x },
                    if i & 2 == 0 { min.y } else { max.y },
                    if i & 4 == 0 { min.z } else { max.z },
                )
            })
            .collect();
        let loops: [[usize; 4]; 6] = [
            [0, 4, 6, 2], // -x
            [1, 3, 7, 5], // +x
            [0, 1, 5, 4], // -y
            [2, 6, 7, 3], // +y
            [0, 2, 3, 1], // -z
            [4, 5, 7, 6], // +z
        ];
        let faces = loops
            .iter()
            .enumerate()
            .map(|(k, lp)| {
                let axis = k / 2;
                let mut n = Vector3::zeros();
                let (s, d) = if k % 2 == 0 {
                    (-1.0, -min[axis])
                } else {
                    (1.0, max[axis])
                };
                n[axis] = s;
                Face {
                    vertices: lp.to_vec(),
                    plane: Plane::new(n, d).expect("unit axis normal"),
                    tag: FaceTag::Boundary(k),
                }
            })
            .collect();
        Ok(ConvexPolyhedron { vertices, faces })
    }

    /// The tetrahedron with vertices `p` (any orientation); face `k` is the one opposite
    /// vertex `k` and gets `tags[k]`.
    ///
    /// Errors if the points are not finite or are coplanar to round-off
    /// (`|6V| ≤ 1e-14·ℓ³`, ℓ the longest edge); nearly flat tetrahedra above that are accepted.
    pub fn tetrahedron(p: [Point3<f64>; 4], tags: [FaceTag; 4]) -> GeoResult<Self> {
        for q in &p {
            for c in q.iter() {
                finite(*c, "tetrahedron vertex")?;
            }
        }
        let det = (p[1] - p[0]).dot(&(p[2] - p[0]).cross(&(p[3] - p[0])));
        let mut ell: f64 = 0.0;
        for i in 0..4 {
            for j in i + 1..4 {
                ell = ell.max((p[i] - p[j]).norm());
            }
        }
        if !(det.abs() > 1e-14 * ell.powi(3)) {
            return Err(GeometryError::Empty(format!(
                "tetrahedron is degenerate: 6V = {det:e}, longest edge {ell:e}"
            )));
        }
        // Faces opposite each vertex, ordered for a positively oriented tet (det > 0).
        let mut loops: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];
        if det < 0.0 {
            for lp in loops.iter_mut() {
                lp.swap(1, 2);
            }
        }
        let vertices = p.to_vec();
        let mut faces = Vec::with_capacity(4);
        for (k, lp) in loops.iter().enumerate() {
            let a = vertices[lp[0]];
            let n = (vertices[lp[1]] - a).cross(&(vertices[lp[2]] - a));
            let plane = Plane::from_point_normal(&a, n)?;
            faces.push(Face {
                vertices: lp.to_vec(),
                plane,
                tag: tags[k],
            });
        }
        Ok(ConvexPolyhedron { vertices, faces })
    }

    /// The intersection of the half-spaces `n·x ≤ d` of `planes` with the box `[min, max]`.
    ///
    /// Each face keeps the tag given with its plane; faces of the box that survive are tagged
    /// `Boundary(0..6)`. Errors if the box is invalid or the intersection is empty.
    pub fn from_half_spaces(
        planes: &[(Plane, FaceTag)],
        min: Point3<f64>,
        max: Point3<f64>,
    ) -> GeoResult<Self> {
        let mut p = Self::cuboid(min, max)?;
        for (plane, tag) in planes {
            if p.clip(plane, *tag) == ClipOutcome::Removed {
                return Err(GeometryError::Empty(
                    "the half-spaces have an empty intersection".into(),
                ));
            }
        }
        Ok(p)
    }

    /// Vertices (m).
    pub fn vertices(&self) -> &[Point3<f64>] {
        &self.vertices
    }

    /// Faces (loops counter-clockwise from outside, outward planes, tags).
    pub fn faces(&self) -> &[Face] {
        &self.faces
    }

    /// True when clipping removed everything.
    pub fn is_empty(&self) -> bool {
        self.faces.is_empty()
    }

    /// Bounding-box diagonal (m); 0 when empty.
    pub fn size(&self) -> f64 {
        if self.vertices.is_empty() {
            return 0.0;
        }
        let mut lo = self.vertices[0];
        let mut hi = self.vertices[0];
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        (hi - lo).norm()
    }

    /// Clips the polyhedron to the inside `n·x ≤ d` of `plane`, tagging the new cap face `tag`.
    ///
    /// Sutherland–Hodgman on each face loop (points on cut edges are shared between the two
    /// faces of the edge) plus a cap face that closes the surface: the chain of the clipped
    /// surface's boundary edges, reversed (so the result is watertight by construction), or, if
    /// round-off makes that boundary degenerate, the cap points ordered by angle about their
    /// mean. Vertices within
    /// [`CLIP_REL_TOL`]·size of the plane count as on it, so a plane through a vertex, an edge or
    /// a face never makes zero-length edges or zero-area faces; a plane that misses or only
    /// touches the solid leaves it untouched, and one with the solid wholly outside (or on it)
    /// empties it.
    pub fn clip(&mut self, plane: &Plane, tag: FaceTag) -> ClipOutcome {
        if self.is_empty() {
            return ClipOutcome::Removed;
        }
        let eps = CLIP_REL_TOL * self.size();
        let s: Vec<f64> = self
            .vertices
            .iter()
            .map(|v| plane.signed_distance(v))
            .collect();
        if !s.iter().any(|&x| x > eps) {
            return ClipOutcome::Untouched;
        }
        if !s.iter().any(|&x| x < -eps) {
            self.vertices.clear();
            self.faces.clear();
            return ClipOutcome::Removed;
        }
        let mut new_vertices = Vec::with_capacity(self.vertices.len() + 4);
        let mut map = vec![usize::MAX; self.vertices.len()];
        let mut cap = Vec::new();
        for (i, v) in self.vertices.iter().enumerate() {
            if s[i] <= eps {
                map[i] = new_vertices.len();
                if s[i] >= -eps {
                    cap.push(new_vertices.len());
                }
                new_vertices.push(*v);
            }
        }
        let mut cut_points: HashMap<(usize, usize), usize> = HashMap::new();
        let mut new_faces = Vec::with_capacity(self.faces.len() + 1);
        for face in &self.faces {
            let n = face.vertices.len();
            let mut lp = Vec::with_capacity(n + 1);
            let mut has_inside = false;
            for k in 0..n {
                let a = face.vertices[k];
                let b = face.vertices[(k + 1) % n];
                if s[a] <= eps {
                    lp.push(map[a]);
                    has_inside |= s[a] < -eps;
                }
                let crosses = (s[a] < -eps && s[b] > eps) || (s[a] > eps && s[b] < -eps);
                if crosses {
                    let key = (a.min(b), a.max(b));
                    let idx = *cut_points.entry(key).or_insert_with(|| {
                        let (i, o) = key;
                        let t = s[i] / (s[i] - s[o]);
                        let p = self.vertices[i] + (self.vertices[o] - self.vertices[i]) * t;
                        new_vertices.push(p);
                        cap.push(new_vertices.len() - 1);
                        new_vertices.len() - 1
                    });
                    lp.push(idx);
                }
            }
            lp.dedup();
            if lp.len() > 1 && lp.first() == lp.last() {
                lp.pop();
            }
            // A face with no vertex strictly inside lies in the cap plane: the cap replaces it.
            if has_inside && lp.len() >= 3 {
                new_faces.push(Face {
                    vertices: lp,
                    plane: face.plane,
                    tag: face.tag,
                });
            }
        }
        let cap_loop = match chain_boundary(&new_faces) {
            Some(lp) => Some(lp),
            None if cap.len() >= 3 => Some(angle_sorted(&new_vertices, &cap, plane)),
            None => None,
        };
        if let Some(lp) = cap_loop
            && lp.len() >= 3
        {
            new_faces.push(Face {
                vertices: lp,
                plane: *plane,
                tag,
            });
        }
        if new_faces.len() < 4 {
            self.vertices.clear();
            self.faces.clear();
            return ClipOutcome::Removed;
        }
        self.vertices = new_vertices;
        self.faces = new_faces;
        self.compact();
        ClipOutcome::Cut
    }

    /// A clipped copy (see [`Self::clip`]); `None` when nothing is left.
    pub fn clipped(&self, plane: &Plane, tag: FaceTag) -> Option<Self> {
        let mut p = self.clone();
        match p.clip(plane, tag) {
            ClipOutcome::Removed => None,
            _ => Some(p),
        }
    }

    /// Drops vertices that no face uses and renumbers the loops.
    fn compact(&mut self) {
        let mut used = vec![usize::MAX; self.vertices.len()];
        let mut verts = Vec::with_capacity(self.vertices.len());
        for f in &mut self.faces {
            for i in f.vertices.iter_mut() {
                if used[*i] == usize::MAX {
                    used[*i] = verts.len();
                    verts.push(self.vertices[*i]);
                }
                *i = used[*i];
            }
        }
        self.vertices = verts;
    }

    /// Moves the polyhedron rigidly by `offset` (m); planes move with it.
    pub fn translate(&mut self, offset: &Vector3<f64>) {
        for v in &mut self.vertices {
            *v += offset;
        }
        for f in &mut self.faces {
            f.plane = f.plane.translated(offset);
        }
    }

    /// Rewrites every face tag through `f` (e.g. renumbering neighbour ids after replication).
    pub fn map_tags(&mut self, mut f: impl FnMut(FaceTag) -> FaceTag) {
        for face in &mut self.faces {
            face.tag = f(face.tag);
        }
    }

    /// Area (m²) of face `k`.
    pub fn face_area(&self, k: usize) -> f64 {
        polygon_measures(&self.vertices, &self.faces[k].vertices).0
    }

    /// Unit outward normal of face `k`, from its stored plane.
    pub fn face_normal(&self, k: usize) -> Vector3<f64> {
        self.faces[k].plane.normal.into_inner()
    }

    /// Area centroid (m) of face `k`.
    pub fn face_centroid(&self, k: usize) -> Point3<f64> {
        polygon_measures(&self.vertices, &self.faces[k].vertices).2
    }

    /// Total surface area (m²).
    pub fn surface_area(&self) -> f64 {
        (0..self.faces.len()).map(|k| self.face_area(k)).sum()
    }

    /// Volume (m³), centroid, and second moments per unit density (see [`MassProperties`]).
    pub fn mass_properties(&self) -> MassProperties {
        MassProperties::of(self)
    }

    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        self.mass_properties().volume
    }

    /// Volume centroid (m); the vertex mean for an empty or flat solid.
    pub fn centroid(&self) -> Point3<f64> {
        self.mass_properties().centroid
    }

    /// Aspect ratio (≥ 1, dimensionless): `√(λmax/λmin)` of the volume covariance
    /// `C = (1/V)∫(x−c)(x−c)ᵀ dV`, i.e. the ratio of the longest to the shortest axis of the
    /// solid's equivalent ellipsoid. 1 for a cube or a regular tetrahedron, `a/t` for an
    /// `a×a×t` slab; `f64::INFINITY` for an empty or flat solid. See
    /// [`MassProperties::aspect_ratio`].
    pub fn aspect_ratio(&self) -> f64 {
        self.mass_properties().aspect_ratio()
    }

    /// Largest distance (m) from `p` to a vertex: the solid lies in the ball of this radius.
    pub fn max_vertex_distance(&self, p: &Point3<f64>) -> f64 {
        self.vertices
            .iter()
            .map(|v| (v - p).norm())
            .fold(0.0, f64::max)
    }

    /// True when `p` is inside or on the solid, within `tol` (m) of every face plane.
    pub fn contains(&self, p: &Point3<f64>, tol: f64) -> bool {
        !self.is_empty() && self.faces.iter().all(|f| f.plane.signed_distance(p) <= tol)
    }

    /// True when every directed edge `a→b` of the face loops is matched by exactly one `b→a`
    /// (a closed, consistently oriented surface).
    pub fn is_closed(&self) -> bool {
        let mut edges: HashMap<(usize, usize), i32> = HashMap::new();
        for f in &self.faces {
            let n = f.vertices.len();
            for k in 0..n {
                let a = f.vertices[k];
                let b = f.vertices[(k + 1) % n];
                *edges.entry((a, b)).or_insert(0) += 1;
            }
        }
        edges
            .iter()
            .all(|(&(a, b), &c)| c == 1 && edges.get(&(b, a)) == Some(&1))
    }
}
