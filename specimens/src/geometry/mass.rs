//! Volume, centroid and inertia of a convex polyhedron (per unit density).

use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use super::polyhedron::ConvexPolyhedron;

/// Mass properties of a solid of unit density (multiply by the density ρ in kg/m³ for mass and
/// inertia).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MassProperties {
    /// Volume V (m³); numerically mass per unit density.
    pub volume: f64,
    /// Volume centroid c (m).
    pub centroid: Point3<f64>,
    /// Second moment about the centroid, `∫(x−c)(x−c)ᵀ dV` (m⁵).
    pub second_moment: Matrix3<f64>,
    /// Inertia tensor about the centroid per unit density, `tr(S)·1 − S` with `S` the second
    /// moment (m⁵; times ρ gives kg·m²).
    pub inertia: Matrix3<f64>,
}

impl MassProperties {
    /// Computes the properties by fanning every face into triangles and summing the closed-form
    /// integrals of the tetrahedra they make with the vertex mean `o`
    /// (`∫x xᵀ dV = V/20·(Σ vₖvₖᵀ + s sᵀ)` over a tetrahedron `(0, a, b, c)`, `s = a+b+c`), then
    /// shifting to the centroid (parallel-axis theorem).
    pub fn of(p: &ConvexPolyhedron) -> MassProperties {
        let verts = p.vertices();
        if p.is_empty() || verts.is_empty() {
            return MassProperties {
                volume: 0.0,
                centroid: Point3::origin(),
                second_moment: Matrix3::zeros(),
                inertia: Matrix3::zeros(),
            };
        }
        let o = verts.iter().fold(Vector3::zeros(), |s, v| s + v.coords) / verts.len() as f64;
        let mut vol = 0.0;
        let mut first = Vector3::zeros();
        let mut second = Matrix3::zeros();
        for f in p.faces() {
            let lp = &f.vertices;
            let a = verts[lp[0]].coords - o;
            for k in 1..lp.len() - 1 {
                let b = verts[lp[k]].coords - o;
                let c = verts[lp[k + 1]].coords - o;
                let v = a.dot(&b.cross(&c)) / 6.0;
                let s = a + b + c;
                vol += v;
                first += s * (v / 4.0);
                second +=
                    (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose())
                        * (v / 20.0);
            }
        }
        if !(vol > 0.0) {
            return MassProperties {
                volume: vol.max(0.0),
                centroid: Point3::from(o),
                second_moment: Matrix3::zeros(),
                inertia: Matrix3::zeros(),
            };
        }
        let d = first / vol;
        let s = second - d * d.transpose() * vol;
        let s = (s + s.transpose()) * 0.5;
        let inertia = Matrix3::identity() * s.trace() - s;
        MassProperties {
            volume: vol,
            centroid: Point3::from(o + d),
            second_moment: s,
            inertia,
        }
    }

    /// Principal second moments (ascending, m⁵) of [`Self::second_moment`].
    pub fn principal_second_moments(&self) -> Vector3<f64> {
        let mut e = SymmetricEigen::new(self.second_moment).eigenvalues;
        e.as_mut_slice().sort_by(f64::total_cmp);
        e
    }

    /// Aspect ratio `√(λmax/λmin)` of the second moment (≥ 1; `INFINITY` if `λmin ≤ 0`).
    ///
    /// It is the ratio of the longest to the shortest semi-axis of the ellipsoid with the same
    /// second moments, unique even when the principal axes are not (cube, regular tetrahedron:
    /// 1; `a×b×c` box: `max/min` of the edges; Kuhn tetrahedron of a cube: `1 + √2`).
    pub fn aspect_ratio(&self) -> f64 {
        let e = self.principal_second_moments();
        if !(e[0] > 0.0) || !e[2].is_finite() {
            return f64::INFINITY;
        }
        (e[2] / e[0]).sqrt()
    }
}
