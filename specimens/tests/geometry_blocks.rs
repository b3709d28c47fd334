//! Block generators (Kuhn tet mesh, ball packing, Laguerre cells), cylinder trimming,
//! replication, face contacts and the cylinder specimens, on small boxes.

use std::collections::HashSet;

use nalgebra::{Point3, Vector3};
use specimens::geometry::contacts::{ContactStats, contact_counts};
use specimens::geometry::laguerre::{
    BruteForcePowerCells, GridPowerCells, Tessellator, laguerre_blocks,
};
use specimens::geometry::packing::{PackingOptions, Site, random_packing};
use specimens::geometry::specimen::{CylinderSpecimenOptions, cylinder_laguerre, cylinder_tet};
use specimens::geometry::tetmesh::{
    TetLattice, TetMesh, TetMeshOptions, edge_ratio_bound, kuhn_volume_bound,
};
use specimens::geometry::trim::{Cylinder, SliverRule, ids_with_centroid_inside, trim_to_cylinder};
use specimens::geometry::{BlockSet, ContactOptions, FaceTag, LengthRule, face_contacts};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

fn mesh(min: Point3<f64>, max: Point3<f64>, edge: f64, jitter: f64, seed: u64) -> TetMesh {
    TetMesh::generate(&TetMeshOptions {
        jitter,
        ..TetMeshOptions::new(min, max, edge, seed)
    })
    .unwrap()
}

fn closure(set: &BlockSet) {
    for b in &set.blocks {
        let s: Vector3<f64> = (0..b.shape.faces().len())
            .map(|k| b.shape.face_normal(k) * b.shape.face_area(k))
            .sum();
        assert!(
            s.norm() < 1e-11 * b.shape.surface_area(),
            "block {}: Σ A n = {s:?}",
            b.id
        );
        assert!(b.shape.is_closed());
    }
}

#[test]
fn kuhn_bounds() {
    assert!(close(kuhn_volume_bound(0.0), 1.0, 1e-15));
    let b1 = kuhn_volume_bound(0.1);
    let b2 = kuhn_volume_bound(0.2);
    println!(
        "Kuhn 6V/h³ bounds: J=0.1 {b1:.4}, J=0.2 {b2:.4}, J=0.25 {:.4}",
        kuhn_volume_bound(0.25)
    );
    for j in [0.0, 0.05, 0.1, 0.15, 0.2, 0.25] {
        assert!(close(kuhn_volume_bound(j), 1.0 - 6.0 * j, 1e-12));
    }
    assert!(b1 > 0.0 && b2 < 0.0, "the worst case inverts from J = 1/6");
    assert!(close(
        edge_ratio_bound(0.2, &Vector3::new(1.0, 1.0, 1.0)),
        1.4 * 3f64.sqrt() / 0.6,
        1e-14
    ));
}

#[test]
fn tet_mesh_properties() {
    let (min, max) = (Point3::new(-1.0, 0.0, 2.0), Point3::new(3.0, 3.5, 7.0));
    let box_vol = 4.0 * 3.5 * 5.0;
    for seed in 0..4 {
        let m = mesh(min, max, 1.0, 0.2, seed);
        assert_eq!(m.divisions, [4, 4, 5]);
        assert_eq!(m.tets.len(), 6 * 80);
        let cell = m.spacing.x * m.spacing.y * m.spacing.z;
        let bound = 0.1;
        let mut sum = 0.0;
        for t in 0..m.tets.len() {
            let v = m.tet_volume(t);
            assert!(
                6.0 * v / cell >= bound - 1e-12,
                "tet {t}: {} < {bound}",
                6.0 * v / cell
            );
            sum += v;
        }
        assert!(close(sum, box_vol, 1e-13), "Σ V = {sum}");
        let q = m.quality();
        assert!(q.min_volume_ratio >= bound && q.min_volume_ratio > 0.0);
        assert!(q.max_edge / q.min_edge <= edge_ratio_bound(0.2, &m.spacing));
        assert!(q.max_edge <= 1.4 * m.spacing.norm() && q.min_edge >= 0.6 * m.spacing.min());
        // Nodes stay in the box; boundary nodes stay exactly on it.
        for p in &m.nodes {
            for a in 0..3 {
                assert!(p[a] >= min[a] && p[a] <= max[a]);
            }
        }
        // Adjacency: interior faces shared by exactly two tets, symmetric; boundary counts.
        let tags = m.face_tags().unwrap();
        let mut interior = 0;
        let mut boundary = [0usize; 6];
        for (t, tg) in tags.iter().enumerate() {
            for tag in tg {
                match *tag {
                    FaceTag::Neighbour(u) => {
                        interior += 1;
                        assert_eq!(
                            tags[u]
                                .iter()
                                .filter(|x| **x == FaceTag::Neighbour(t))
                                .count(),
                            1
                        );
                    }
                    FaceTag::Boundary(w) => boundary[w] += 1,
                    FaceTag::Clip(_) => panic!("no clip tags in a fresh mesh"),
                }
            }
        }
        let [nx, ny, nz] = m.divisions;
        assert_eq!(
            boundary,
            [
                2 * ny * nz,
                2 * ny * nz,
                2 * nx * nz,
                2 * nx * nz,
                2 * nx * ny,
                2 * nx * ny
            ]
        );
        assert_eq!(interior + boundary.iter().sum::<usize>(), 4 * m.tets.len());
        // Blocks and contacts: one contact per interior face, symmetric areas, closure.
        let set = m.blocks().unwrap();
        closure(&set);
        assert!(close(set.total_volume(), box_vol, 1e-13));
        let (contacts, stats) = face_contacts(&set, &ContactOptions::default()).unwrap();
        assert_eq!(contacts.len(), interior / 2);
        assert_eq!(stats.one_sided, 0);
        assert!(stats.max_area_mismatch < 1e-12, "{stats:?}");
        for c in &contacts {
            assert!(c.i < c.j && c.h > 0.0 && c.area > 0.0);
            let (ci, cj) = (
                set.blocks[c.i].shape.centroid(),
                set.blocks[c.j].shape.centroid(),
            );
            assert!(close(c.h, (cj - ci).dot(&c.normal), 1e-12));
            assert!((c.normal.norm() - 1.0).abs() < 1e-14);
        }
    }
    // Repair: a large jitter (0.24) with a demanding minimum (0.5) still meets it.
    let m = TetMesh::generate(&TetMeshOptions {
        jitter: 0.24,
        min_volume_ratio: 0.5,
        ..TetMeshOptions::new(min, max, 0.5, 1)
    })
    .unwrap();
    let q = m.quality();
    println!(
        "J=0.24, q_min 0.5: {q:?}, {} nodes repaired of {}",
        m.repaired_nodes,
        m.nodes.len()
    );
    assert!(q.min_volume_ratio >= 0.5 && m.repaired_nodes > 0);
    let q = mesh(min, max, 0.5, 0.2, 1).quality();
    println!("J=0.2: {q:?}");
    // Deterministic given the seed; another seed differs.
    assert_eq!(mesh(min, max, 1.0, 0.2, 9), mesh(min, max, 1.0, 0.2, 9));
    assert_ne!(
        mesh(min, max, 1.0, 0.2, 9).nodes,
        mesh(min, max, 1.0, 0.2, 10).nodes
    );
}

#[test]
fn tet_mesh_bad_input() {
    let (min, max) = (Point3::origin(), Point3::new(1.0, 1.0, 1.0));
    let opts = |edge, jitter| TetMeshOptions {
        jitter,
        ..TetMeshOptions::new(min, max, edge, 0)
    };
    assert!(TetMesh::generate(&opts(0.0, 0.1)).is_err());
    assert!(TetMesh::generate(&opts(f64::NAN, 0.1)).is_err());
    assert!(TetMesh::generate(&opts(0.1, 0.3)).is_err());
    assert!(TetMesh::generate(&opts(1e-5, 0.1)).is_err());
    assert!(
        TetMesh::generate(&TetMeshOptions {
            max: min,
            ..opts(0.5, 0.1)
        })
        .is_err()
    );
    assert!(
        TetMesh::generate(&TetMeshOptions {
            min_volume_ratio: 0.95,
            ..opts(0.5, 0.1)
        })
        .is_err()
    );
}

fn small_packing(seed: u64) -> Vec<Site> {
    random_packing(&PackingOptions {
        max_attempts: 200_000,
        max_consecutive_failures: 20_000,
        ..PackingOptions::protocol(Point3::origin(), Point3::new(5.0, 5.0, 6.0), seed)
    })
    .unwrap()
}

#[test]
fn packing_is_valid_and_deterministic() {
    let s = small_packing(3);
    let (min, max) = (Point3::origin(), Point3::new(5.0, 5.0, 6.0));
    let frac: f64 = s
        .iter()
        .map(|b| 4.0 / 3.0 * std::f64::consts::PI * b.radius.powi(3))
        .sum::<f64>()
        / 150.0;
    println!("{} balls, solid fraction {frac:.3}", s.len());
    assert!(s.len() > 40, "{}", s.len());
    for (i, a) in s.iter().enumerate() {
        assert!((0.5..=0.6).contains(&a.radius));
        for k in 0..3 {
            assert!(a.centre[k] - a.radius >= min[k] && a.centre[k] + a.radius <= max[k]);
        }
        for b in &s[i + 1..] {
            assert!((a.centre - b.centre).norm() >= a.radius + b.radius);
        }
    }
    assert_eq!(s, small_packing(3));
    assert_ne!(s, small_packing(4));
    // Caps and errors.
    let capped = random_packing(&PackingOptions {
        max_balls: 10,
        ..PackingOptions::protocol(min, max, 1)
    })
    .unwrap();
    assert_eq!(capped.len(), 10);
    assert!(
        random_packing(&PackingOptions::protocol(
            min,
            Point3::new(1.0, 5.0, 5.0),
            1
        ))
        .is_err()
    );
    assert!(
        random_packing(&PackingOptions {
            r_min: 0.7,
            ..PackingOptions::protocol(min, max, 1)
        })
        .is_err()
    );
}

fn power(s: &Site, x: &Point3<f64>) -> f64 {
    (x - s.centre).norm_squared() - s.radius * s.radius
}

#[test]
fn laguerre_grid_matches_brute_force() {
    let (min, max) = (Point3::origin(), Point3::new(5.0, 5.0, 6.0));
    let sites = small_packing(11);
    let grid = GridPowerCells.power_cells(&sites, min, max).unwrap();
    let brute = BruteForcePowerCells.power_cells(&sites, min, max).unwrap();
    let mut sum = 0.0;
    for (i, (g, b)) in grid.iter().zip(&brute).enumerate() {
        let (g, b) = (g.as_ref().unwrap(), b.as_ref().unwrap());
        assert!(close(g.volume(), b.volume(), 1e-12), "cell {i}");
        let ng: HashSet<FaceTag> = g.faces().iter().map(|f| f.tag).collect();
        let nb: HashSet<FaceTag> = b.faces().iter().map(|f| f.tag).collect();
        assert_eq!(ng, nb, "cell {i}");
        sum += g.volume();
        // Seeds lie in their own cells (radii 0.5–0.6, no overlap).
        assert!(g.contains(&sites[i].centre, 1e-12));
        // Faces lie on the radical planes: equal power on every face vertex.
        for f in g.faces() {
            if let FaceTag::Neighbour(j) = f.tag {
                for &v in &f.vertices {
                    let x = g.vertices()[v];
                    assert!((power(&sites[i], &x) - power(&sites[j], &x)).abs() < 1e-12);
                }
            }
        }
    }
    assert!(close(sum, 150.0, 1e-12), "Σ V = {sum}");
    // Neighbour symmetry (faces above round-off) and the blocks' closure.
    let (set, empty) = laguerre_blocks(&sites, min, max, &GridPowerCells).unwrap();
    assert_eq!(empty, 0);
    closure(&set);
    for b in &set.blocks {
        for (k, f) in b.shape.faces().iter().enumerate() {
            if let FaceTag::Neighbour(j) = f.tag
                && b.shape.face_area(k) > 1e-9
            {
                assert!(
                    set.blocks[j]
                        .shape
                        .faces()
                        .iter()
                        .any(|g| g.tag == FaceTag::Neighbour(b.id))
                );
            }
        }
    }
    // Contacts: h is the seed distance (n ∥ p_j − p_i), symmetric areas.
    let (contacts, stats) = face_contacts(&set, &ContactOptions::default()).unwrap();
    assert!(stats.max_area_mismatch < 1e-9, "{stats:?}");
    for c in &contacts {
        let (p, q) = (set.blocks[c.i].seed.unwrap(), set.blocks[c.j].seed.unwrap());
        assert!(close(c.h, (q - p).norm(), 1e-12));
        assert!((q - p).normalize().dot(&c.normal) > 1.0 - 1e-12);
    }
    // The filter removes some tiny faces; no filter keeps every pair.
    let (all, s0) = face_contacts(
        &set,
        &ContactOptions {
            min_area_fraction: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(s0.below_area_filter, 0);
    assert_eq!(all.len(), contacts.len() + stats.below_area_filter);
    println!(
        "{} sites, {} contacts, {} filtered out",
        sites.len(),
        contacts.len(),
        stats.below_area_filter
    );
    // Length rules.
    let (cp, _) = face_contacts(
        &set,
        &ContactOptions {
            length_rule: LengthRule::CentroidProjected,
            ..Default::default()
        },
    )
    .unwrap();
    let (cd, _) = face_contacts(
        &set,
        &ContactOptions {
            length_rule: LengthRule::CentroidDistance,
            ..Default::default()
        },
    )
    .unwrap();
    for (a, b) in cp.iter().zip(&cd) {
        assert!(a.h <= b.h * (1.0 + 1e-12));
    }
}

#[test]
fn laguerre_empty_cell_and_bad_sites() {
    let (min, max) = (Point3::origin(), Point3::new(2.0, 2.0, 2.0));
    let sites = [
        Site {
            centre: Point3::new(1.0, 1.0, 1.0),
            radius: 1.0,
        },
        Site {
            centre: Point3::new(1.1, 1.0, 1.0),
            radius: 0.01,
        },
        Site {
            centre: Point3::new(1.5, 1.5, 1.5),
            radius: 0.2,
        },
    ];
    for t in [&GridPowerCells as &dyn Tessellator, &BruteForcePowerCells] {
        let cells = t.power_cells(&sites, min, max).unwrap();
        assert!(cells[1].is_none());
        let (set, empty) = laguerre_blocks(&sites, min, max, t).unwrap();
        assert_eq!(
            (set.len(), empty),
            (cells.iter().filter(|c| c.is_some()).count(), 1)
        );
        assert!(close(set.total_volume(), 8.0, 1e-12));
    }
    let dup = [sites[0], sites[0]];
    assert!(GridPowerCells.power_cells(&dup, min, max).is_err());
    let out = [Site {
        centre: Point3::new(3.0, 1.0, 1.0),
        radius: 0.5,
    }];
    assert!(GridPowerCells.power_cells(&out, min, max).is_err());
    let nan = [Site {
        centre: Point3::new(1.0, 1.0, 1.0),
        radius: f64::NAN,
    }];
    assert!(BruteForcePowerCells.power_cells(&nan, min, max).is_err());
}

#[test]
fn trimming_reproduces_the_faceted_cylinder() {
    let cyl = Cylinder {
        facets: 32,
        ..Cylinder::along_z(Point3::new(2.0, 2.0, 3.0), 1.8, 4.0)
    };
    let keep_all = SliverRule {
        min_volume: 0.0,
        max_aspect_ratio: f64::INFINITY,
        min_volume_fraction: 0.0,
        only_cut: false,
        keep_cap_pieces: false,
    };
    let (min, max) = (Point3::origin(), Point3::new(4.0, 4.0, 6.0));
    // Tets.
    let mut set = mesh(min, max, 0.8, 0.2, 5).blocks().unwrap();
    let n0 = set.len();
    let r = trim_to_cylinder(&mut set, &cyl, &keep_all).unwrap();
    assert_eq!(r.kept + r.outside, n0);
    assert!(
        close(set.total_volume(), cyl.faceted_volume(), 1e-11),
        "{} vs {}",
        set.total_volume(),
        cyl.faceted_volume()
    );
    closure(&set);
    // Surface faces on the cylinder carry its clip tags; their area adds up to the prism surface.
    let side: f64 = set
        .blocks
        .iter()
        .flat_map(|b| (0..b.shape.faces().len()).map(move |k| (b, k)))
        .filter(|(b, k)| matches!(b.shape.faces()[*k].tag, FaceTag::Clip(c) if c < 32))
        .map(|(b, k)| b.shape.face_area(k))
        .sum();
    let perimeter = 32.0 * 2.0 * 1.8 * (std::f64::consts::PI / 32.0).sin();
    assert!(close(side, perimeter * 4.0, 1e-11));
    // Default sliver rule removes some; what is left satisfies it.
    let mut set2 = mesh(min, max, 0.8, 0.2, 5).blocks().unwrap();
    let r2 = trim_to_cylinder(&mut set2, &cyl, &SliverRule::default()).unwrap();
    assert_eq!(r2.kept + r2.outside + r2.slivers, n0);
    for b in &set2.blocks {
        assert!(b.shape.volume() >= 1e-5 && b.shape.aspect_ratio() <= 10.0);
    }
    // A relative threshold removes the small cut pieces as well.
    let mut set3 = mesh(min, max, 0.8, 0.2, 5).blocks().unwrap();
    let vols: std::collections::HashMap<usize, f64> = set3
        .blocks
        .iter()
        .map(|b| (b.id, b.shape.volume()))
        .collect();
    let rel = SliverRule {
        min_volume_fraction: 0.05,
        ..SliverRule::default()
    };
    let r3 = trim_to_cylinder(&mut set3, &cyl, &rel).unwrap();
    assert!(r3.slivers > r2.slivers);
    for b in &set3.blocks {
        assert!(b.shape.volume() >= 0.05 * vols[&b.id] * (1.0 - 1e-12));
    }
    // Laguerre.
    let sites = small_packing(2);
    let (mut lset, _) = laguerre_blocks(
        &sites,
        Point3::origin(),
        Point3::new(5.0, 5.0, 6.0),
        &GridPowerCells,
    )
    .unwrap();
    let cyl2 = Cylinder::along_z(Point3::new(2.5, 2.5, 3.0), 2.0, 5.0);
    trim_to_cylinder(&mut lset, &cyl2, &keep_all).unwrap();
    assert!(close(lset.total_volume(), cyl2.faceted_volume(), 1e-11));
    closure(&lset);
    // Bad cylinders are errors.
    let bad = Cylinder {
        radius: -1.0,
        ..cyl
    };
    assert!(trim_to_cylinder(&mut lset, &bad, &keep_all).is_err());
    assert!(trim_to_cylinder(&mut lset, &Cylinder { facets: 2, ..cyl }, &keep_all).is_err());
    // Selection by centroid (a hole).
    let hole = Cylinder {
        axis: Vector3::y_axis(),
        ..Cylinder::along_z(Point3::new(2.5, 2.5, 3.0), 1.0, 10.0)
    };
    let ids = ids_with_centroid_inside(&lset, &hole);
    assert!(!ids.is_empty() && ids.len() < lset.len());
}

#[test]
fn replication_and_contact_counts() {
    let mut set = mesh(Point3::origin(), Point3::new(3.0, 3.0, 3.0), 1.0, 0.15, 1)
        .blocks()
        .unwrap();
    let (c1, s1) = face_contacts(&set, &ContactOptions::default()).unwrap();
    let n = set.len();
    let copy = set.replica(&Vector3::new(10.0, 0.0, 0.0), 1);
    assert!(set.append(copy.clone()).is_ok());
    assert!(set.append(copy).is_err(), "duplicate ids must be refused");
    assert_eq!(set.len(), 2 * n);
    let (c2, s2) = face_contacts(&set, &ContactOptions::default()).unwrap();
    assert_eq!(c2.len(), 2 * c1.len());
    assert_eq!(s2.below_area_filter, 2 * s1.below_area_filter);
    for c in &c2 {
        assert_eq!(
            set.blocks[c.i].group, set.blocks[c.j].group,
            "no contact across copies"
        );
    }
    for (a, b) in c1.iter().zip(&c2[c1.len()..]) {
        assert!(close(a.area, b.area, 1e-12) && close(a.h, b.h, 1e-12));
        assert!((b.centroid - a.centroid - Vector3::new(10.0, 0.0, 0.0)).norm() < 1e-12);
    }
    let counts = contact_counts(set.len(), &c2);
    assert!(counts.iter().all(|&k| (1..=4).contains(&k)));
    assert!(
        face_contacts(
            &set,
            &ContactOptions {
                min_area_fraction: f64::NAN,
                ..Default::default()
            }
        )
        .is_err()
    );
    assert!(
        face_contacts(
            &set,
            &ContactOptions {
                length_rule: LengthRule::Seed,
                ..Default::default()
            }
        )
        .is_err()
    );
}

#[test]
fn small_cylinder_specimens() {
    let opts = CylinderSpecimenOptions {
        min: Point3::new(-4.0, -4.0, -5.0),
        max: Point3::new(4.0, 4.0, 5.0),
        cylinder: Cylinder::along_z(Point3::origin(), 3.0, 8.0),
        replica: Some((Vector3::new(10.0, 0.0, 0.0), 1)),
        ..CylinderSpecimenOptions::protocol()
    };
    let check = |name: &str, sp: &specimens::geometry::specimen::Specimen| {
        let stats: ContactStats = sp.report.contacts;
        println!("{name}: {:?}", sp.report);
        let n = sp.report.blocks_per_copy;
        assert_eq!(sp.blocks.len(), 2 * n);
        assert_eq!(stats.contacts, sp.contacts.len());
        let counts = contact_counts(sp.blocks.len(), &sp.contacts);
        assert!(counts.iter().all(|&k| k > 0), "isolated blocks left");
        let v: f64 = sp.blocks.blocks[..n].iter().map(|b| b.shape.volume()).sum();
        assert!(v <= opts.cylinder.faceted_volume() * (1.0 + 1e-12));
        assert!(v > 0.97 * opts.cylinder.faceted_volume(), "{v}");
        for c in &sp.contacts {
            assert!(c.ends().is_valid());
        }
    };
    let tet = cylinder_tet(&opts, 1.5, 0.2, TetLattice::Kuhn, 1).unwrap();
    check("tet", &tet);
    let lag = cylinder_laguerre(
        &opts,
        &PackingOptions {
            max_attempts: 300_000,
            max_consecutive_failures: 30_000,
            ..PackingOptions::protocol(opts.min, opts.max, 1)
        },
    )
    .unwrap();
    check("laguerre", &lag);
    assert!(lag.blocks.blocks.iter().all(|b| b.seed.is_some()));
    assert_eq!(
        lag,
        cylinder_laguerre(
            &opts,
            &PackingOptions {
                max_attempts: 300_000,
                max_consecutive_failures: 30_000,
                ..PackingOptions::protocol(opts.min, opts.max, 1)
            }
        )
        .unwrap()
    );
}

#[test]
fn laguerre_cells_locate_points_by_least_power() {
    // Independent oracle: a random point belongs to the cell of the site of least power.
    let (min, max) = (Point3::origin(), Point3::new(5.0, 5.0, 6.0));
    let sites = small_packing(21);
    let (set, _) = laguerre_blocks(&sites, min, max, &GridPowerCells).unwrap();
    let index = set.index_of_ids();
    let mut rng = specimens::geometry::rng::SplitMix64::new(5);
    for _ in 0..2000 {
        let x = Point3::new(
            rng.range(0.0, 5.0),
            rng.range(0.0, 5.0),
            rng.range(0.0, 6.0),
        );
        let pw: Vec<f64> = sites.iter().map(|s| power(s, &x)).collect();
        let best = (0..sites.len())
            .min_by(|&a, &b| pw[a].total_cmp(&pw[b]))
            .unwrap();
        let second = (0..sites.len())
            .filter(|&k| k != best)
            .map(|k| pw[k])
            .fold(f64::INFINITY, f64::min);
        let cell = &set.blocks[index[&best]].shape;
        assert!(
            cell.contains(&x, 1e-12),
            "{x:?} not in the cell of site {best}"
        );
        if second - pw[best] > 1e-9 {
            for (k, b) in set.blocks.iter().enumerate() {
                if k != index[&best] {
                    assert!(
                        !b.shape.contains(&x, -1e-10),
                        "{x:?} also inside cell {}",
                        b.id
                    );
                }
            }
        }
    }
}

#[test]
fn tag_queries_and_plate_specimen() {
    let cyl = Cylinder::along_z(Point3::new(2.0, 2.0, 3.0), 1.8, 4.0);
    let mut set = mesh(Point3::origin(), Point3::new(4.0, 4.0, 6.0), 0.8, 0.2, 5)
        .blocks()
        .unwrap();
    trim_to_cylinder(&mut set, &cyl, &SliverRule::default()).unwrap();
    let n = cyl.facets;
    let top = set.ids_with_tag(FaceTag::Clip(n + 1));
    let bottom = set.ids_with_tag(FaceTag::Clip(n));
    let outer = set.ids_where_any_face(|t| matches!(t, FaceTag::Clip(k) if k < n));
    assert!(!top.is_empty() && !bottom.is_empty() && outer.len() > top.len());
    // Cap cross-section: the faceted disk less the slivers cut off at its rim.
    let disk = cyl.faceted_volume() / cyl.height;
    let a_top = set.tagged_area(FaceTag::Clip(n + 1));
    assert!(
        a_top <= disk * (1.0 + 1e-12) && a_top > 0.97 * disk,
        "{a_top} vs {disk}"
    );

    use specimens::geometry::specimen::{PlateSpecimenOptions, plate_with_hole_tet};
    let p = PlateSpecimenOptions::protocol();
    let small = PlateSpecimenOptions {
        min: Point3::new(-10.0, -1.0, -10.0),
        max: Point3::new(10.0, 1.0, 10.0),
        edge: 2.0,
        hole: Cylinder {
            axis: Vector3::y_axis(),
            ..Cylinder::along_z(Point3::origin(), 3.0, 4.0)
        },
        replica: Some((Vector3::new(30.0, 0.0, 0.0), 1)),
        ..p
    };
    let plate = plate_with_hole_tet(&small).unwrap();
    let blocks = &plate.specimen.blocks;
    let per = plate.specimen.report.blocks_per_copy;
    assert_eq!(blocks.len(), 2 * per);
    assert!(close(blocks.total_volume(), 2.0 * 800.0, 1e-12));
    let index = blocks.index_of_ids();
    let hole_vol: f64 = plate
        .hole_ids
        .iter()
        .map(|id| blocks.blocks[index[id]].shape.volume())
        .sum();
    // The hole blocks approximate the hole volume (π·3²·2 per copy).
    let want = 2.0 * std::f64::consts::PI * 9.0 * 2.0;
    assert!(
        (hole_vol - want).abs() < 0.25 * want,
        "{hole_vol} vs {want}"
    );
    assert_eq!(plate.hole_ids.len() % 2, 0);
}

#[test]
fn saturation_phase_fills_the_box() {
    let (min, max) = (Point3::origin(), Point3::new(5.0, 5.0, 6.0));
    let base = PackingOptions {
        max_consecutive_failures: 20_000,
        ..PackingOptions::protocol(min, max, 8)
    };
    let plain = random_packing(&PackingOptions {
        saturate: false,
        ..base
    })
    .unwrap();
    let full = random_packing(&base).unwrap();
    // Where could a ball of radius r_min still go? Sample candidate centres.
    let mut rng = specimens::geometry::rng::SplitMix64::new(1);
    let free = |s: &[Site], rng: &mut specimens::geometry::rng::SplitMix64| {
        (0..100_000)
            .filter(|_| {
                let c = Point3::new(
                    rng.range(0.5, 4.5),
                    rng.range(0.5, 4.5),
                    rng.range(0.5, 5.5),
                );
                s.iter().all(|b| (b.centre - c).norm() >= b.radius + 0.5)
            })
            .count()
    };
    let (f_plain, f_full) = (free(&plain, &mut rng), free(&full, &mut rng));
    println!(
        "plain {} balls ({f_plain} free samples), saturated {} balls ({f_full} free)",
        plain.len(),
        full.len()
    );
    assert!(full.len() > plain.len());
    assert!(f_full * 10 < f_plain.max(10), "{f_full} vs {f_plain}");
}

#[test]
fn a_bcc_mesh_tiles_its_box_with_quality_and_seeds_on_node_lines_normal_to_faces() {
    let (min, max) = (Point3::new(-1.0, 0.0, 2.0), Point3::new(3.0, 3.0, 7.0));
    for (jitter, seed) in [(0.0, 1), (0.05, 2), (0.2, 3)] {
        let m = TetMesh::generate(&TetMeshOptions {
            jitter,
            lattice: TetLattice::Bcc,
            ..TetMeshOptions::new(min, max, 1.0, seed)
        })
        .unwrap();
        let [nx, ny, nz] = m.divisions;
        assert_eq!([nx, ny, nz], [4, 3, 5]);
        // 4 tetrahedra per square: interior squares give whole disphenoids, surface squares
        // halves.
        let interior = (nx - 1) * ny * nz + nx * (ny - 1) * nz + nx * ny * (nz - 1);
        let surface = 2 * (ny * nz + nx * nz + nx * ny);
        assert_eq!(m.tets.len(), 4 * (interior + surface));
        let vol: f64 = (0..m.tets.len()).map(|t| m.tet_volume(t)).sum();
        assert!((vol / 60.0 - 1.0).abs() < 1e-12, "volume {vol}");
        let q = m.quality();
        assert!(q.min_volume_ratio >= 0.1, "{q:?}");
        if jitter == 0.0 {
            assert!((q.min_volume_ratio - 1.0).abs() < 1e-12, "{q:?}");
            // Edges a (axis) and a√3/2 (centre to corner); halves add a/2 and a/√2.
            assert!((q.max_edge - 1.0).abs() < 1e-12 && (q.min_edge - 0.5).abs() < 1e-12);
        }
        let set = m.blocks().unwrap();
        assert!(set.blocks.iter().all(|b| b.seed.is_some()));
        let (list, stats) = face_contacts(
            &set,
            &ContactOptions {
                min_area_fraction: 0.0,
                length_rule: LengthRule::Seed,
            },
        )
        .unwrap();
        assert_eq!(stats.non_positive_length, 0);
        assert_eq!(stats.contacts, 2 * m.tets.len() - surface * 2);
        let mut worst: f64 = 0.0;
        for c in &list {
            let d = set.blocks[c.j].seed.unwrap() - set.blocks[c.i].seed.unwrap();
            worst = worst.max(d.cross(&c.normal).norm() / d.norm());
        }
        if jitter == 0.0 {
            // Every face a mirror plane of its two blocks: node lines along the normal.
            assert!(worst < 1e-12, "worst sin(angle) {worst}");
        } else {
            // Jitter tilts them (h stays positive: checked above).
            assert!(worst > 1e-3, "jitter {jitter}: {worst}");
        }
    }
}

#[test]
fn kuhn_meshes_are_unchanged_by_the_lattice_option() {
    // The default lattice is Kuhn and its nodes are drawn in the same order as before the BCC
    // lattice existed: a fixed seed gives the same first node as always.
    let opts = TetMeshOptions::new(Point3::origin(), Point3::new(2.0, 2.0, 2.0), 1.0, 9);
    assert_eq!(opts.lattice, TetLattice::Kuhn);
    let m = TetMesh::generate(&opts).unwrap();
    assert_eq!(m.tets.len(), 48);
    assert!(m.node(0).is_none());
    assert!(m.blocks().unwrap().blocks.iter().all(|b| b.seed.is_none()));
}

/// `SliverRule::keep_cap_pieces`: every piece with a face on a cap and a volume of at least
/// the floor survives the trim, so the caps are covered (their area is the faceted polygon's
/// to 1e-4), while the deck's rule deletes the thin cap pieces and leaves holes; side slivers
/// go either way.
#[test]
fn keeping_the_cap_pieces_covers_the_caps_exactly() {
    use specimens::geometry::delaunay::{BlockSeeds, DelaunayOptions, UnstructuredMesh};
    let (min, max) = (Point3::new(-4.0, -4.0, -5.0), Point3::new(4.0, 4.0, 5.0));
    let mesh = UnstructuredMesh::generate(&DelaunayOptions::with_edge(min, max, 1.5, 3)).unwrap();
    let cyl = Cylinder::along_z(Point3::origin(), 3.2, 8.0);
    let nf = cyl.facets;
    // The faceted cap: n triangles of circumradius R.
    let polygon =
        0.5 * nf as f64 * cyl.radius.powi(2) * (2.0 * std::f64::consts::PI / nf as f64).sin();
    let mut deck = mesh.blocks(BlockSeeds::default()).unwrap();
    let mut kept = deck.clone();
    let r_deck = trim_to_cylinder(&mut deck, &cyl, &SliverRule::default()).unwrap();
    let rule = SliverRule {
        keep_cap_pieces: true,
        ..SliverRule::default()
    };
    let r_kept = trim_to_cylinder(&mut kept, &cyl, &rule).unwrap();
    for tag in [FaceTag::Clip(nf), FaceTag::Clip(nf + 1)] {
        // Only pieces below the absolute volume floor (1e-5) still go: a cap covered to 1e-4.
        let gap_kept = 1.0 - kept.tagged_area(tag) / polygon;
        let gap_deck = 1.0 - deck.tagged_area(tag) / polygon;
        assert!(
            (0.0..1e-4).contains(&gap_kept),
            "cap {tag:?}: kept gap {gap_kept}"
        );
        assert!(
            gap_deck > 10.0 * gap_kept.max(1e-6),
            "cap {tag:?}: deck gap {gap_deck}"
        );
    }
    assert!(r_kept.slivers < r_deck.slivers);
    assert!(r_kept.slivers > 0, "side slivers still go");
}
