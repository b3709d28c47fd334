//! ConvexPolyhedron: closed forms, divergence theorem, clipping (generic and degenerate).

use nalgebra::{Matrix3, Point3, Vector3};
use specimens::geometry::rng::SplitMix64;
use specimens::geometry::{ClipOutcome, ConvexPolyhedron, FaceTag, Plane};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

fn unit_box() -> ConvexPolyhedron {
    ConvexPolyhedron::cuboid(Point3::origin(), Point3::new(1.0, 1.0, 1.0)).unwrap()
}

const NO_TAGS: [FaceTag; 4] = [
    FaceTag::Boundary(0),
    FaceTag::Boundary(1),
    FaceTag::Boundary(2),
    FaceTag::Boundary(3),
];

/// Volume and centroid from face data only: `V = Σ A_f·(d_f − n_f·o)/3` (the stored planes) and
/// the pyramid centroids `o + ¾(x_f − o)`: an independent check of the tetrahedral integration.
fn divergence_check(p: &ConvexPolyhedron) -> (f64, Point3<f64>) {
    let o = p.vertices()[0];
    let mut v = 0.0;
    let mut m = Vector3::zeros();
    for (k, f) in p.faces().iter().enumerate() {
        let a = p.face_area(k);
        let hgt = f.plane.offset - f.plane.normal.dot(&o.coords);
        let vf = a * hgt / 3.0;
        v += vf;
        m += (p.face_centroid(k) - o) * 0.75 * vf;
    }
    (v, o + m / v)
}

/// Every vertex is inside every face plane (convexity) and the surface is closed.
fn assert_valid(p: &ConvexPolyhedron) {
    assert!(p.is_closed(), "surface not closed");
    let tol = 1e-9 * p.size();
    for f in p.faces() {
        for v in p.vertices() {
            assert!(
                f.plane.signed_distance(v) <= tol,
                "vertex outside a face plane"
            );
        }
        for &i in &f.vertices {
            assert!(
                f.plane.signed_distance(&p.vertices()[i]).abs() <= tol,
                "face not planar"
            );
        }
    }
    // Closure: Σ A·n = 0.
    let s: Vector3<f64> = (0..p.faces().len())
        .map(|k| p.face_normal(k) * p.face_area(k))
        .sum();
    assert!(s.norm() <= 1e-9 * p.surface_area(), "Σ A n = {s:?}");
    // Orientation of the loops agrees with the stored outward normals.
    for k in 0..p.faces().len() {
        let f = &p.faces()[k];
        let v = p.vertices();
        let mut av = Vector3::zeros();
        for q in 1..f.vertices.len() - 1 {
            av += (v[f.vertices[q]] - v[f.vertices[0]])
                .cross(&(v[f.vertices[q + 1]] - v[f.vertices[0]]));
        }
        assert!(
            av.dot(&f.plane.normal) >= 0.0,
            "loop orientation disagrees with normal"
        );
    }
}

#[test]
fn box_closed_forms() {
    let (a, b, c) = (2.0, 3.0, 5.0);
    let p = ConvexPolyhedron::cuboid(
        Point3::new(-1.0, 1.0, 2.0),
        Point3::new(-1.0 + a, 1.0 + b, 2.0 + c),
    )
    .unwrap();
    assert_valid(&p);
    let m = p.mass_properties();
    let v = a * b * c;
    assert!(close(m.volume, v, 1e-14));
    assert!((m.centroid - Point3::new(0.0, 2.5, 4.5)).norm() < 1e-13);
    let want = Matrix3::from_diagonal(&Vector3::new(
        v * (b * b + c * c) / 12.0,
        v * (a * a + c * c) / 12.0,
        v * (a * a + b * b) / 12.0,
    ));
    assert!((m.inertia - want).norm() < 1e-12 * want.norm());
    assert!(close(
        p.surface_area(),
        2.0 * (a * b + b * c + a * c),
        1e-14
    ));
    assert!(close(p.aspect_ratio(), 5.0 / 2.0, 1e-12));
    assert!(close(unit_box().aspect_ratio(), 1.0, 1e-12));
    for (k, f) in p.faces().iter().enumerate() {
        assert_eq!(f.tag, FaceTag::Boundary(k));
    }
}

#[test]
fn tetrahedron_closed_forms() {
    // Unit right tetrahedron: V = 1/6, c = (¼,¼,¼), ∫x² = 1/60, ∫xy = 1/120.
    let p = ConvexPolyhedron::tetrahedron(
        [
            Point3::origin(),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
        ],
        NO_TAGS,
    )
    .unwrap();
    assert_valid(&p);
    let m = p.mass_properties();
    assert!(close(m.volume, 1.0 / 6.0, 1e-14));
    assert!((m.centroid - Point3::new(0.25, 0.25, 0.25)).norm() < 1e-14);
    let (sxx, sxy) = (1.0 / 160.0, -1.0 / 480.0);
    let s = Matrix3::new(sxx, sxy, sxy, sxy, sxx, sxy, sxy, sxy, sxx);
    assert!((m.second_moment - s).norm() < 1e-14);
    // Face k is opposite vertex k, and keeps its tag.
    for (k, f) in p.faces().iter().enumerate() {
        assert!(!f.vertices.contains(&k));
        assert_eq!(f.tag, NO_TAGS[k]);
    }
    // Either orientation of the input.
    let q = ConvexPolyhedron::tetrahedron(
        [
            Point3::origin(),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
        ],
        NO_TAGS,
    )
    .unwrap();
    assert_valid(&q);
    assert!(close(q.volume(), 1.0 / 6.0, 1e-14));
    // Regular tetrahedron: aspect ratio 1.
    let r = ConvexPolyhedron::tetrahedron(
        [
            Point3::new(1.0, 1.0, 1.0),
            Point3::new(1.0, -1.0, -1.0),
            Point3::new(-1.0, 1.0, -1.0),
            Point3::new(-1.0, -1.0, 1.0),
        ],
        NO_TAGS,
    )
    .unwrap();
    assert!(close(r.aspect_ratio(), 1.0, 1e-12));
    // Kuhn tetrahedron of the unit cube: aspect ratio 1 + √2.
    let k = ConvexPolyhedron::tetrahedron(
        [
            Point3::origin(),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(1.0, 1.0, 1.0),
        ],
        NO_TAGS,
    )
    .unwrap();
    assert!(close(k.aspect_ratio(), 1.0 + 2f64.sqrt(), 1e-12));
    assert!(close(r.volume(), 8.0 / 3.0, 1e-14));
}

#[test]
fn random_tetrahedra_match_determinant_and_divergence() {
    let mut rng = SplitMix64::new(7);
    for _ in 0..200 {
        let p: [Point3<f64>; 4] = std::array::from_fn(|_| {
            Point3::new(
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
            )
        });
        let det = (p[1] - p[0]).dot(&(p[2] - p[0]).cross(&(p[3] - p[0])));
        let Ok(t) = ConvexPolyhedron::tetrahedron(p, NO_TAGS) else {
            continue;
        };
        assert_valid(&t);
        let m = t.mass_properties();
        assert!(close(m.volume, det.abs() / 6.0, 1e-12));
        let mean = Point3::from((p[0].coords + p[1].coords + p[2].coords + p[3].coords) / 4.0);
        assert!((m.centroid - mean).norm() < 1e-12 * 6.0);
        let (v, c) = divergence_check(&t);
        assert!(close(v, m.volume, 1e-11));
        assert!((c - m.centroid).norm() < 1e-10);
    }
}

#[test]
fn nearly_flat_tetrahedra() {
    for &eps in &[1e-3, 1e-6, 1e-9, 1e-12] {
        let p = [
            Point3::origin(),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.3, 0.3, eps),
        ];
        let t = ConvexPolyhedron::tetrahedron(p, NO_TAGS).unwrap();
        let m = t.mass_properties();
        assert!(
            close(m.volume, eps / 6.0, 1e-6),
            "eps {eps}: V = {}",
            m.volume
        );
        assert!(m.aspect_ratio() > 0.1 / eps.sqrt().max(eps), "eps {eps}");
        assert!(t.is_closed());
    }
    // Exactly coplanar: an error, not a panic.
    let flat = [
        Point3::origin(),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(0.0, 1.0, 0.0),
        Point3::new(0.3, 0.3, 0.0),
    ];
    assert!(ConvexPolyhedron::tetrahedron(flat, NO_TAGS).is_err());
    let nan = [Point3::new(f64::NAN, 0.0, 0.0), flat[1], flat[2], flat[3]];
    assert!(ConvexPolyhedron::tetrahedron(nan, NO_TAGS).is_err());
}

#[test]
fn invalid_inputs_are_errors() {
    assert!(ConvexPolyhedron::cuboid(Point3::origin(), Point3::new(1.0, 0.0, 1.0)).is_err());
    assert!(
        ConvexPolyhedron::cuboid(Point3::origin(), Point3::new(1.0, f64::INFINITY, 1.0)).is_err()
    );
    assert!(Plane::new(Vector3::zeros(), 1.0).is_err());
    assert!(Plane::new(Vector3::x(), f64::NAN).is_err());
    let p = Plane::new(Vector3::new(0.0, 0.0, 2.0), 4.0).unwrap();
    assert!(close(p.offset, 2.0, 1e-15));
    let planes = [
        (p, FaceTag::Clip(0)),
        (
            p.flipped().translated(&Vector3::new(0.0, 0.0, 1.0)),
            FaceTag::Clip(1),
        ),
    ];
    // z ≤ 2 and z ≥ 3: empty.
    assert!(
        ConvexPolyhedron::from_half_spaces(
            &planes,
            Point3::new(-5.0, -5.0, -5.0),
            Point3::new(5.0, 5.0, 5.0)
        )
        .is_err()
    );
}

#[test]
fn clip_half_box_keeps_tags() {
    let mut p = unit_box();
    let plane = Plane::new(Vector3::x(), 0.5).unwrap();
    assert_eq!(p.clip(&plane, FaceTag::Clip(7)), ClipOutcome::Cut);
    assert_valid(&p);
    assert!(close(p.volume(), 0.5, 1e-14));
    assert!((p.centroid() - Point3::new(0.25, 0.5, 0.5)).norm() < 1e-14);
    let tags: Vec<FaceTag> = p.faces().iter().map(|f| f.tag).collect();
    assert_eq!(tags.len(), 6);
    assert!(tags.contains(&FaceTag::Clip(7)));
    assert!(!tags.contains(&FaceTag::Boundary(1)));
    for w in [0, 2, 3, 4, 5] {
        assert!(tags.contains(&FaceTag::Boundary(w)));
    }
    let cap = p
        .faces()
        .iter()
        .position(|f| f.tag == FaceTag::Clip(7))
        .unwrap();
    assert!(close(p.face_area(cap), 1.0, 1e-14));
    assert!((p.face_normal(cap) - Vector3::x()).norm() < 1e-15);
}

#[test]
fn clip_degenerate_planes() {
    let b = unit_box();
    let d = |n: Vector3<f64>, off: f64| Plane::new(n, off).unwrap();
    // Misses; touches a face; touches an edge; touches a vertex: untouched.
    for plane in [
        d(Vector3::x(), 2.0),
        d(Vector3::x(), 1.0),
        d(Vector3::new(1.0, 1.0, 0.0), 2.0),
        d(Vector3::new(1.0, 1.0, 1.0), 3.0),
        d(Vector3::x(), 1.0 + 1e-14),
    ] {
        let mut p = b.clone();
        assert_eq!(p.clip(&plane, FaceTag::Clip(0)), ClipOutcome::Untouched);
        assert_eq!(p, b);
    }
    // Removes all (including a plane on a face with the box outside, and one through a vertex).
    for plane in [
        d(Vector3::x(), -1.0),
        d(-Vector3::x(), -1.0),
        d(-Vector3::new(1.0, 1.0, 1.0), -3.0),
        d(-Vector3::x(), -1.0 + 1e-14),
    ] {
        let mut p = b.clone();
        assert_eq!(p.clip(&plane, FaceTag::Clip(0)), ClipOutcome::Removed);
        assert!(p.is_empty());
        assert_eq!(p.volume(), 0.0);
        assert!(b.clipped(&plane, FaceTag::Clip(0)).is_none());
    }
    // Through two opposite edges (x + y ≤ 1): a triangular prism of volume ½.
    let mut p = b.clone();
    assert_eq!(
        p.clip(&d(Vector3::new(1.0, 1.0, 0.0), 1.0), FaceTag::Clip(1)),
        ClipOutcome::Cut
    );
    assert_valid(&p);
    assert_eq!(p.vertices().len(), 6);
    assert_eq!(p.faces().len(), 5);
    assert!(close(p.volume(), 0.5, 1e-14));
    // Through three vertices (x + y + z ≤ 1): the corner tetrahedron.
    let mut p = b.clone();
    assert_eq!(
        p.clip(&d(Vector3::new(1.0, 1.0, 1.0), 1.0), FaceTag::Clip(1)),
        ClipOutcome::Cut
    );
    assert_valid(&p);
    assert_eq!((p.vertices().len(), p.faces().len()), (4, 4));
    assert!(close(p.volume(), 1.0 / 6.0, 1e-14));
    // Nearly through vertices (within the tolerance, 1e-14 off): same topology, no slivers.
    let mut p = b.clone();
    p.clip(
        &d(Vector3::new(1.0, 1.0, 1.0), 1.0 + 1e-14),
        FaceTag::Clip(1),
    );
    assert_valid(&p);
    assert_eq!((p.vertices().len(), p.faces().len()), (4, 4));
    // Just outside the tolerance (1e-9 off a vertex): a tiny extra facet, still valid.
    let mut p = b.clone();
    p.clip(
        &d(Vector3::new(1.0, 1.0, 1.0), 1.0 + 1e-9),
        FaceTag::Clip(1),
    );
    assert_valid(&p);
    assert!(close(p.volume(), 1.0 / 6.0, 1e-8));
    // Shaving a tiny corner.
    let mut p = b.clone();
    assert_eq!(
        p.clip(
            &d(Vector3::new(1.0, 1.0, 1.0), 3.0 - 1e-8),
            FaceTag::Clip(2)
        ),
        ClipOutcome::Cut
    );
    assert_valid(&p);
    assert!(close(p.volume(), 1.0 - (1e-8f64).powi(3) / 6.0, 1e-14));
}

#[test]
fn random_clips_conserve_volume_and_satisfy_divergence() {
    let mut rng = SplitMix64::new(42);
    for trial in 0..300 {
        let mut p =
            ConvexPolyhedron::cuboid(Point3::new(-1.0, -2.0, -0.5), Point3::new(2.0, 1.0, 0.5))
                .unwrap();
        for k in 0..8 {
            let n = Vector3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            if n.norm() < 1e-3 {
                continue;
            }
            // A plane through a random point near the centroid, sometimes through a vertex.
            let through = if trial % 5 == 0 {
                p.vertices()[k % p.vertices().len()]
            } else {
                let c = p.centroid();
                c + Vector3::new(
                    rng.range(-0.4, 0.4),
                    rng.range(-0.4, 0.4),
                    rng.range(-0.2, 0.2),
                )
            };
            let plane = Plane::from_point_normal(&through, n).unwrap();
            let v0 = p.volume();
            let keep = p.clipped(&plane, FaceTag::Clip(k));
            let rest = p.clipped(&plane.flipped(), FaceTag::Clip(100 + k));
            let vk = keep.as_ref().map_or(0.0, |q| q.volume());
            let vr = rest.as_ref().map_or(0.0, |q| q.volume());
            assert!(
                close(vk + vr, v0, 1e-11),
                "trial {trial}: {vk} + {vr} != {v0}"
            );
            if let Some(q) = keep {
                if q.volume() < 1e-6 {
                    continue;
                }
                p = q;
                assert_valid(&p);
                let m = p.mass_properties();
                let (v, c) = divergence_check(&p);
                assert!(close(v, m.volume, 1e-11));
                assert!((c - m.centroid).norm() < 1e-10);
                assert!(p.contains(&m.centroid, 1e-12));
                let e = m.principal_second_moments();
                assert!(e[0] > 0.0 && m.aspect_ratio() >= 1.0);
            }
        }
    }
}

#[test]
fn half_spaces_octahedron_and_translation() {
    let mut planes = Vec::new();
    for (k, s) in [
        (1.0, 1.0, 1.0),
        (1.0, 1.0, -1.0),
        (1.0, -1.0, 1.0),
        (1.0, -1.0, -1.0),
    ]
    .into_iter()
    .enumerate()
    {
        let n = Vector3::new(s.0, s.1, s.2);
        planes.push((Plane::new(n, 1.0).unwrap(), FaceTag::Clip(2 * k)));
        planes.push((Plane::new(-n, 1.0).unwrap(), FaceTag::Clip(2 * k + 1)));
    }
    let mut p = ConvexPolyhedron::from_half_spaces(
        &planes,
        Point3::new(-2.0, -2.0, -2.0),
        Point3::new(2.0, 2.0, 2.0),
    )
    .unwrap();
    assert_valid(&p);
    assert_eq!((p.vertices().len(), p.faces().len()), (6, 8));
    assert!(close(p.volume(), 4.0 / 3.0, 1e-14));
    assert!(p.faces().iter().all(|f| matches!(f.tag, FaceTag::Clip(_))));
    let i0 = p.mass_properties().inertia;
    // Translation moves the centroid and the planes, not the inertia.
    let off = Vector3::new(10.0, -3.0, 7.0);
    p.translate(&off);
    assert_valid(&p);
    assert!((p.centroid() - Point3::from(off)).norm() < 1e-12);
    assert!((p.mass_properties().inertia - i0).norm() < 1e-11);
}

#[test]
fn near_coincident_planes_stay_valid() {
    // Many planes within 1e-13..1e-7 of each other (in angle and offset), as in a Laguerre cell
    // with nearly degenerate neighbours: the result stays closed, convex and consistent.
    let mut rng = SplitMix64::new(99);
    for trial in 0..200 {
        let scale = [1e-13, 1e-11, 1e-9, 1e-7][trial % 4];
        let mut p = unit_box();
        let base = Vector3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        if base.norm() < 0.1 {
            continue;
        }
        let through = Point3::new(
            rng.range(0.2, 0.8),
            rng.range(0.2, 0.8),
            rng.range(0.2, 0.8),
        );
        let v_ref = unit_box().clipped(
            &Plane::from_point_normal(&through, base).unwrap(),
            FaceTag::Clip(0),
        );
        for k in 0..6 {
            let n = base
                + Vector3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                ) * scale;
            let q = through
                + Vector3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                ) * scale;
            p.clip(&Plane::from_point_normal(&q, n).unwrap(), FaceTag::Clip(k));
            if p.is_empty() {
                break;
            }
            assert!(p.is_closed(), "trial {trial} clip {k}");
            let s: Vector3<f64> = (0..p.faces().len())
                .map(|f| p.face_normal(f) * p.face_area(f))
                .sum();
            assert!(s.norm() <= 1e-9, "trial {trial}: Σ A n = {s:?}");
        }
        // The volume is that of the single reference cut, to the perturbation size.
        let v = p.volume();
        let want = v_ref.map_or(0.0, |r| r.volume());
        assert!(
            (v - want).abs() < 1e-6_f64.max(100.0 * scale),
            "trial {trial}: {v} vs {want}"
        );
    }
}

#[test]
fn from_parts_validates() {
    let b = unit_box();
    let again = ConvexPolyhedron::from_parts(b.vertices().to_vec(), b.faces().to_vec()).unwrap();
    assert_eq!(again, b);
    let mut bad = b.faces().to_vec();
    bad[0].vertices[0] = 99;
    assert!(ConvexPolyhedron::from_parts(b.vertices().to_vec(), bad).is_err());
    assert!(ConvexPolyhedron::from_parts(b.vertices().to_vec(), b.faces()[..3].to_vec()).is_err());
    let mut nan = b.vertices().to_vec();
    nan[0].x = f64::NAN;
    assert!(ConvexPolyhedron::from_parts(nan, b.faces().to_vec()).is_err());
}
