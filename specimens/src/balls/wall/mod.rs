//! Kinematic planar walls: named rigid sets of triangular facets that move with a prescribed
//! translational velocity (docs/assembly.md §9).
//!
//! * **Facets** are triangles `[a, b, c]` of the wall's vertices. The facet normal is
//!   `n = (b − a)×(c − a)/|…|` (vertices counter-clockwise seen from the side the normal points
//!   to). A facet is **one-sided**: it acts only on balls whose centre lies strictly on the
//!   side its normal points to (`(x − a)·n > 0`); a ball whose centre is behind the plane does
//!   not see it (a ball pushed through a wall is lost by it, as in PFC).
//! * **Closest point**: [`Wall::closest_point`] returns the point of the wall's facets nearest
//!   to a ball centre (over the facets whose active side holds it), with the Voronoi region of
//!   the triangle it lies in (face, edge or vertex; Ericson 2005, *Real-Time Collision
//!   Detection* §5.1.5). Ball–facet contacts ([`crate::contact::wall`]) take their normal from
//!   the ball centre to that point, so a ball beyond an edge or a corner is pushed along the
//!   oblique direction from the edge or vertex.
//! * **Motion**: the velocity (m/s, global) is prescribed and never changed by contact forces;
//!   every cycle the vertices move by `v·Δt`. Walls do not rotate, and they are not imaged across
//!   periodic faces: ball positions are used as stored (wrapped into the box), so a wall that
//!   covers a periodic axis's whole box width acts as an endless plane for the wrapped balls.
//!
//! ```
//! use models::Linear;
//! use nalgebra::Vector3;
//! use specimens::{Balls, ContactTemplate, Domain, Solver, SolverParams, Timestep, Wall};
//! use contact_api::Method;
//!
//! // A ball of radius 1 mm resting 10 µm into a floor at z = 0 (normal +z, 4 × 4 mm).
//! let mut balls = Balls::new();
//! balls.add(Vector3::new(0.0, 0.0, 0.99e-3), 1e-3, 2000.0)?;
//! let domain = Domain::periodic(Vector3::repeat(-0.01), Vector3::repeat(0.01))?;
//! let law = ContactTemplate::new(Linear { kn: 1e5, ..Default::default() });
//! let params = SolverParams { timestep: Timestep::Fixed(1e-6), ..Default::default() };
//! let mut s = Solver::new(balls, domain, law.clone(), params)?;
//! let floor = Wall::rectangle("floor", Vector3::zeros(), Vector3::z(), [2e-3, 2e-3])?;
//! // Ball–wall contacts: the same model type, their own template (here from E* = 1e8 Pa).
//! let w = s.add_wall(floor, law.with_method(Method::Deformability { emod: 1e8, kratio: 2.5 }))?;
//! // kn = E*·π·R (ball–facet: r = L = R): 10 µm of overlap pushes the ball up ...
//! let kn = 1e8 * std::f64::consts::PI * 1e-3;
//! assert!((s.balls().force()[0].z - kn * 1e-5).abs() < 1e-9 * kn * 1e-5);
//! // ... and the ball pushes the floor down (the reaction on the wall).
//! assert!((s.wall_force(w)?.z + kn * 1e-5).abs() < 1e-9 * kn * 1e-5);
//! // The floor starts moving up at 1 mm/s (settable between cycles).
//! s.set_wall_velocity(w, Vector3::new(0.0, 0.0, 1e-3))?;
//! s.cycle(10)?;
//! assert!((s.walls()[w].translation().z - 1e-8).abs() < 1e-20);
//! # Ok::<(), specimens::SpecimenError>(())
//! ```

use crate::error::{Result, invalid};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

mod api;

/// Where on a triangular facet the closest point lies (Voronoi region of the triangle).
/// Edge `k` runs from vertex `k` to vertex `(k + 1) % 3` of the facet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FacetRegion {
    /// The interior of the facet: the contact normal is the facet normal (reversed).
    Face,
    /// An edge (index 0–2).
    Edge(u8),
    /// A vertex (index 0–2 of the facet).
    Vertex(u8),
}

/// The result of [`Wall::closest_point`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// The closest point of the wall (m, global).
    pub point: Vector3<f64>,
    /// Distance from the query point (m), > 0.
    pub distance: f64,
    /// Index of the facet it lies on.
    pub facet: usize,
    /// Region of that facet.
    pub region: FacetRegion,
}

/// A named rigid set of planar triangular facets with a prescribed velocity (see the module
/// docs for the sign conventions and a usage example).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    name: String,
    vertices: Vec<Vector3<f64>>,
    facets: Vec<[u32; 3]>,
    normals: Vec<Vector3<f64>>,
    velocity: Vector3<f64>,
    translation: Vector3<f64>,
    /// Displacement since the last contact detection (Verlet criterion), m.
    pub(crate) moved: Vector3<f64>,
}

fn check_vec(what: &str, v: &Vector3<f64>) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(what, format!("{:?}", [v.x, v.y, v.z]), "finite"))
    }
}

impl Wall {
    /// Checks a wall read from a file (checkpoint loading): facet indices inside the vertex
    /// list, one normal per facet, every vector finite.
    pub(crate) fn check_loaded(&self) -> std::result::Result<(), String> {
        let nv = self.vertices.len();
        if self.facets.is_empty() || self.normals.len() != self.facets.len() {
            return Err(format!(
                "wall `{}`: {} facets, {} normals",
                self.name,
                self.facets.len(),
                self.normals.len()
            ));
        }
        if let Some(f) = self
            .facets
            .iter()
            .find(|f| f.iter().any(|&i| i as usize >= nv))
        {
            return Err(format!(
                "wall `{}`: facet {f:?} refers to a missing vertex ({nv} vertices)",
                self.name
            ));
        }
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        let all = self.vertices.iter().chain(&self.normals);
        if !all
            .chain([&self.velocity, &self.translation, &self.moved])
            .all(finite)
        {
            return Err(format!("wall `{}`: a vector is not finite", self.name));
        }
        Ok(())
    }

    /// A wall from its vertices (m, global) and triangular facets (indices into `vertices`,
    /// counter-clockwise seen from the active side). Errors: empty name, no facet, a non-finite
    /// vertex, an index out of range, or a degenerate facet (area below `1e-12` × the square of
    /// its longest edge: collinear or repeated vertices).
    pub fn new(name: &str, vertices: Vec<Vector3<f64>>, facets: &[[usize; 3]]) -> Result<Self> {
        if name.trim().is_empty() {
            return Err(invalid(
                "wall name",
                format!("{name:?}"),
                "a non-empty name",
            ));
        }
        if facets.is_empty() {
            return Err(invalid(
                &format!("facets of wall `{name}`"),
                "none",
                "at least one triangle",
            ));
        }
        for v in &vertices {
            check_vec(&format!("vertex of wall `{name}` (m)"), v)?;
        }
        let mut tri = Vec::with_capacity(facets.len());
        let mut normals = Vec::with_capacity(facets.len());
        for (f, idx) in facets.iter().enumerate() {
            if let Some(&k) = idx.iter().find(|&&k| k >= vertices.len()) {
                return Err(invalid(
                    &format!("vertex index of facet {f} of wall `{name}`"),
                    k,
                    &format!("< {} (the number of vertices)", vertices.len()),
                ));
            }
            let [a, b, c] = idx.map(|k| vertices[k]);
            let cross = (b - a).cross(&(c - a));
            let longest = (b - a)
                .norm_squared()
                .max((c - b).norm_squared())
                .max((a - c).norm_squared());
            let area2 = cross.norm();
            // Finite vertices (checked above), so no NaN: repeated vertices give 0 <= 0.
            if area2 <= 1e-12 * longest {
                return Err(invalid(
                    &format!("facet {f} of wall `{name}` (vertices {idx:?})"),
                    format!("area {:e} m^2", 0.5 * area2),
                    "a non-degenerate triangle (three distinct, non-collinear vertices)",
                ));
            }
            tri.push(idx.map(|k| k as u32));
            normals.push(cross / area2);
        }
        Ok(Wall {
            name: name.to_string(),
            vertices,
            facets: tri,
            normals,
            velocity: Vector3::zeros(),
            translation: Vector3::zeros(),
            moved: Vector3::zeros(),
        })
    }

    /// An axis-aligned rectangle of two triangles centred at `centre` (m) with unit normal
    /// `normal`, which must be one of `±x`, `±y`, `±z` (the active side). `half` are the half
    /// sizes (m, > 0) along the two other axes in cyclic order: for `±z` along x then y, for
    /// `±x` along y then z, for `±y` along z then x.
    pub fn rectangle(
        name: &str,
        centre: Vector3<f64>,
        normal: Vector3<f64>,
        half: [f64; 2],
    ) -> Result<Self> {
        check_vec(&format!("centre of wall `{name}` (m)"), &centre)?;
        let axis = (0..3).find(|&k| normal[k].abs() == 1.0);
        let axis = match axis {
            Some(k) if (0..3).all(|j| j == k || normal[j] == 0.0) => k,
            _ => {
                return Err(invalid(
                    &format!("normal of rectangle wall `{name}`"),
                    format!("{:?}", [normal.x, normal.y, normal.z]),
                    "one of ±x, ±y, ±z (an axis unit vector)",
                ));
            }
        };
        for h in half {
            if !(h.is_finite() && h > 0.0) {
                return Err(invalid(
                    &format!("half size of rectangle wall `{name}` (m)"),
                    h,
                    "(0, inf)",
                ));
            }
        }
        let mut u = Vector3::zeros();
        let mut v = Vector3::zeros();
        u[(axis + 1) % 3] = half[0];
        v[(axis + 2) % 3] = half[1];
        // (p1 − p0)×(p2 − p0) = 4·h0·h1·(e_u × e_v) = +e_axis: counter-clockwise seen from +axis.
        let p = vec![
            centre - u - v,
            centre + u - v,
            centre + u + v,
            centre - u + v,
        ];
        let facets: [[usize; 3]; 2] = if normal[axis] > 0.0 {
            [[0, 1, 2], [0, 2, 3]]
        } else {
            [[0, 2, 1], [0, 3, 2]]
        };
        Wall::new(name, p, &facets)
    }

    /// The wall's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Current vertex positions (m, global).
    pub fn vertices(&self) -> &[Vector3<f64>] {
        &self.vertices
    }

    /// Facets as vertex indices.
    pub fn facets(&self) -> &[[u32; 3]] {
        &self.facets
    }

    /// Unit normal of facet `f` (its active side); panics when `f` is out of range.
    pub fn facet_normal(&self, f: usize) -> Vector3<f64> {
        self.normals[f]
    }

    /// The three corners of facet `f` (m).
    pub fn facet_vertices(&self, f: usize) -> [Vector3<f64>; 3] {
        self.facets[f].map(|k| self.vertices[k as usize])
    }

    /// Total area of the facets (m²).
    pub fn area(&self) -> f64 {
        (0..self.facets.len())
            .map(|f| {
                let [a, b, c] = self.facet_vertices(f);
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum()
    }

    /// Mean of the vertices (m): the wall's reference point (a rectangle's centre).
    pub fn centroid(&self) -> Vector3<f64> {
        self.vertices.iter().sum::<Vector3<f64>>() / self.vertices.len().max(1) as f64
    }

    /// Prescribed velocity (m/s, global).
    pub fn velocity(&self) -> Vector3<f64> {
        self.velocity
    }

    /// Sets the prescribed velocity (m/s); every component must be finite.
    pub fn set_velocity(&mut self, v: Vector3<f64>) -> Result<()> {
        check_vec(&format!("velocity of wall `{}` (m/s)", self.name), &v)?;
        self.velocity = v;
        Ok(())
    }

    /// Displacement since the wall was made (m): the sum of `v·Δt` over the cycles and of the
    /// [`Wall::translate`] moves.
    pub fn translation(&self) -> Vector3<f64> {
        self.translation
    }

    /// Moves the wall by `d` (m) at once, e.g. to place a platen; inside a solver the move is
    /// taken into account by the Verlet check at the next cycle. `d` must be finite.
    pub fn translate(&mut self, d: Vector3<f64>) -> Result<()> {
        check_vec(&format!("translation of wall `{}` (m)", self.name), &d)?;
        for x in &mut self.vertices {
            *x += d;
        }
        self.translation += d;
        self.moved += d;
        Ok(())
    }

    /// Moves the wall by `v·Δt` (one cycle).
    pub(crate) fn advance(&mut self, dt: f64) {
        let step = self.velocity * dt;
        if step == Vector3::zeros() {
            return;
        }
        for x in &mut self.vertices {
            *x += step;
        }
        self.translation += step;
        self.moved += step;
    }

    /// Squared distance from `x` to the wall's axis-aligned bounding box (m²), a cheap lower
    /// bound of the squared distance to any facet.
    pub(crate) fn box_distance2(&self, x: &Vector3<f64>) -> f64 {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        let mut d2 = 0.0;
        for k in 0..3 {
            let e = (lo[k] - x[k]).max(x[k] - hi[k]).max(0.0);
            d2 += e * e;
        }
        d2
    }

    /// The point of the wall nearest to `x` over the facets whose active side holds `x`
    /// (module docs); `None` when `x` is behind (or in the plane of) every facet. Ties keep the
    /// lowest facet index.
    pub fn closest_point(&self, x: &Vector3<f64>) -> Option<ClosestPoint> {
        let mut best: Option<ClosestPoint> = None;
        for f in 0..self.facets.len() {
            let [a, b, c] = self.facet_vertices(f);
            if (x - a).dot(&self.normals[f]) <= 0.0 {
                continue;
            }
            let (p, region) = closest_on_triangle(x, &a, &b, &c);
            let distance = (p - x).norm();
            if best.is_none_or(|bst| distance < bst.distance) {
                best = Some(ClosestPoint {
                    point: p,
                    distance,
                    facet: f,
                    region,
                });
            }
        }
        best
    }
}

/// Closest point of triangle `abc` to `p` by its Voronoi regions: the vertex regions, then the
/// edge regions (`p` projects inside an edge and outside the triangle across it), else the
/// projection on the plane, from barycentric coordinates.
fn closest_on_triangle(
    p: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
) -> (Vector3<f64>, FacetRegion) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, FacetRegion::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, FacetRegion::Vertex(1));
    }
    // Barycentric weight of c (times the area): ≤ 0 beyond edge ab.
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let t = d1 / (d1 - d3);
        return (a + ab * t, FacetRegion::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, FacetRegion::Vertex(2));
    }
    // Weight of b: ≤ 0 beyond edge ca.
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = d2 / (d2 - d6);
        return (a + ac * t, FacetRegion::Edge(2));
    }
    // Weight of a: ≤ 0 beyond edge bc.
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * t, FacetRegion::Edge(1));
    }
    let inv = 1.0 / (va + vb + vc);
    (a + ab * (vb * inv) + ac * (vc * inv), FacetRegion::Face)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floor() -> Wall {
        Wall::rectangle("floor", Vector3::zeros(), Vector3::z(), [1.0, 2.0]).unwrap()
    }

    #[test]
    fn rectangle_normals_area_and_orientation() {
        let w = floor();
        assert_eq!(w.facet_normal(0), Vector3::z());
        assert_eq!(w.facet_normal(1), Vector3::z());
        assert!((w.area() - 8.0).abs() < 1e-15);
        let down = Wall::rectangle("top", Vector3::zeros(), -Vector3::z(), [1.0, 1.0]).unwrap();
        assert_eq!(down.facet_normal(0), -Vector3::z());
        let side = Wall::rectangle("x", Vector3::zeros(), -Vector3::x(), [0.5, 3.0]).unwrap();
        assert_eq!(side.facet_normal(1), -Vector3::x());
        // Half sizes along y then z for an x normal.
        let ymax = side.vertices().iter().map(|v| v.y).fold(f64::MIN, f64::max);
        let zmax = side.vertices().iter().map(|v| v.z).fold(f64::MIN, f64::max);
        assert_eq!((ymax, zmax), (0.5, 3.0));
    }

    #[test]
    fn face_edge_and_vertex_regions() {
        let w = floor();
        // Above the interior (off the diagonal): the foot of the perpendicular.
        let c = w.closest_point(&Vector3::new(0.5, -1.0, 0.3)).unwrap();
        assert_eq!(c.region, FacetRegion::Face);
        assert!((c.point - Vector3::new(0.5, -1.0, 0.0)).norm() < 1e-15);
        assert!((c.distance - 0.3).abs() < 1e-15);
        // Beyond the edge x = 1: the point on the edge.
        let c = w.closest_point(&Vector3::new(1.3, 0.5, 0.4)).unwrap();
        assert!(matches!(c.region, FacetRegion::Edge(_)));
        assert!((c.point - Vector3::new(1.0, 0.5, 0.0)).norm() < 1e-15);
        assert!((c.distance - 0.5).abs() < 1e-15);
        // Beyond the corner (1, 2): the corner.
        let c = w.closest_point(&Vector3::new(1.2, 2.1, 0.2)).unwrap();
        assert!(matches!(c.region, FacetRegion::Vertex(_)));
        assert!((c.point - Vector3::new(1.0, 2.0, 0.0)).norm() < 1e-15);
        assert!((c.distance - 0.09f64.sqrt()).abs() < 1e-15);
        // Behind the facet, or in its plane: not seen.
        assert!(w.closest_point(&Vector3::new(0.5, 0.5, -0.1)).is_none());
        assert!(w.closest_point(&Vector3::new(0.5, 0.5, 0.0)).is_none());
    }

    #[test]
    fn every_region_of_a_triangle_matches_brute_force() {
        // Dense sampling of the triangle vs. the analytic closest point, for points all around.
        let w = Wall::new(
            "tri",
            vec![
                Vector3::new(0.0, 0.0, 0.0),
                Vector3::new(2.0, 0.2, 0.1),
                Vector3::new(0.3, 1.5, -0.2),
            ],
            &[[0, 1, 2]],
        )
        .unwrap();
        let [a, b, c] = w.facet_vertices(0);
        let n = w.facet_normal(0);
        let mut seen = [false; 7];
        for i in 0..20 {
            for j in 0..20 {
                let x = Vector3::new(-1.0 + 0.2 * i as f64, -1.0 + 0.18 * j as f64, 0.0) + n;
                let cp = w.closest_point(&x).unwrap();
                let mut best = f64::INFINITY;
                let m = 200;
                for s in 0..=m {
                    for t in 0..=(m - s) {
                        let (u, v) = (s as f64 / m as f64, t as f64 / m as f64);
                        let q = a + (b - a) * u + (c - a) * v;
                        best = best.min((q - x).norm());
                    }
                }
                assert!(cp.distance <= best + 1e-12, "{x:?}");
                assert!(
                    cp.distance >= best - 0.02,
                    "{x:?}: {} vs {best}",
                    cp.distance
                );
                seen[match cp.region {
                    FacetRegion::Face => 0,
                    FacetRegion::Edge(k) => 1 + k as usize,
                    FacetRegion::Vertex(k) => 4 + k as usize,
                }] = true;
            }
        }
        assert!(seen.iter().all(|&s| s), "{seen:?}");
    }

    #[test]
    fn bad_walls_are_errors() {
        let p = vec![Vector3::zeros(), Vector3::x(), Vector3::x() * 2.0];
        let e = Wall::new("w", p.clone(), &[[0, 1, 2]]).unwrap_err();
        assert!(e.to_string().contains("non-degenerate"), "{e}");
        assert!(Wall::new("w", p.clone(), &[[0, 1, 3]]).is_err());
        assert!(Wall::new("w", p.clone(), &[[0, 0, 1]]).is_err());
        assert!(Wall::new("w", p.clone(), &[]).is_err());
        assert!(Wall::new("", p, &[[0, 1, 2]]).is_err());
        let nan = vec![
            Vector3::zeros(),
            Vector3::x(),
            Vector3::new(0.0, f64::NAN, 0.0),
        ];
        assert!(Wall::new("w", nan, &[[0, 1, 2]]).is_err());
        let e = Wall::rectangle(
            "w",
            Vector3::zeros(),
            Vector3::new(0.6, 0.8, 0.0),
            [1.0, 1.0],
        )
        .unwrap_err();
        assert!(e.to_string().contains("±x"), "{e}");
        assert!(Wall::rectangle("w", Vector3::zeros(), Vector3::z(), [0.0, 1.0]).is_err());
        assert!(Wall::rectangle("w", Vector3::zeros(), Vector3::z(), [1.0, f64::NAN]).is_err());
        let mut w = floor();
        assert!(
            w.set_velocity(Vector3::new(f64::INFINITY, 0.0, 0.0))
                .is_err()
        );
        assert_eq!(w.velocity(), Vector3::zeros());
    }

    #[test]
    fn advance_moves_every_vertex() {
        let mut w = floor();
        w.set_velocity(Vector3::new(0.0, 0.0, -2.0)).unwrap();
        let before = w.vertices().to_vec();
        w.advance(0.25);
        for (a, b) in before.iter().zip(w.vertices()) {
            assert_eq!(*b - *a, Vector3::new(0.0, 0.0, -0.5));
        }
        assert_eq!(w.translation(), Vector3::new(0.0, 0.0, -0.5));
        assert!((w.box_distance2(&Vector3::new(0.0, 0.0, 1.0)) - 2.25).abs() < 1e-15);
    }
}
