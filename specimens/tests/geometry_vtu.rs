//! Polyhedral VTU and PVD writers, checked by parsing the files back.

use std::path::PathBuf;

use nalgebra::{Point3, Vector3};
use specimens::geometry::tetmesh::{TetMesh, TetMeshOptions};
use specimens::geometry::vtu::{PolyhedraVtu, VTK_POLYHEDRON, write_pvd};
use specimens::geometry::{ConvexPolyhedron, FaceTag, Plane};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bondlab-geometry-vtu-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The whitespace-separated contents of the `DataArray` named `name` (or the first unnamed one
/// inside `<Points>` when `name` is "Points").
fn array(xml: &str, name: &str) -> Vec<String> {
    let start = if name == "Points" {
        let p = xml.find("<Points>").expect("Points");
        p + xml[p..].find("<DataArray").unwrap()
    } else {
        xml.find(&format!("Name=\"{name}\""))
            .unwrap_or_else(|| panic!("no array {name}"))
    };
    let open = start + xml[start..].find('>').unwrap() + 1;
    let close = open + xml[open..].find("</DataArray>").unwrap();
    xml[open..close]
        .split_whitespace()
        .map(str::to_string)
        .collect()
}

fn ints(xml: &str, name: &str) -> Vec<i64> {
    array(xml, name)
        .iter()
        .map(|s| s.parse().unwrap())
        .collect()
}

fn attr(xml: &str, key: &str) -> usize {
    let p = xml.find(&format!("{key}=\"")).unwrap() + key.len() + 2;
    xml[p..p + xml[p..].find('"').unwrap()].parse().unwrap()
}

#[test]
fn vtu_structure_round_trips() {
    let mesh = TetMesh::generate(&TetMeshOptions::new(
        Point3::origin(),
        Point3::new(2.0, 2.0, 2.0),
        1.0,
        3,
    ))
    .unwrap();
    let mut set = mesh.blocks().unwrap();
    // Make some blocks non-tetrahedral.
    let plane = Plane::new(Vector3::new(1.0, 0.3, 0.2), 1.1).unwrap();
    for b in &mut set.blocks {
        b.shape.clip(&plane, FaceTag::Clip(0));
    }
    set.retain(|b| !b.shape.is_empty());
    let mut v = PolyhedraVtu::from_blocks(&set).unwrap();
    let n = set.len();
    let npts: usize = set.blocks.iter().map(|b| b.shape.vertices().len()).sum();
    assert_eq!((v.n_cells(), v.n_points()), (n, npts));
    v.add_cell_vectors("displacement", vec![Vector3::new(1.0, 2.0, 3.0); n])
        .unwrap();
    v.add_point_vectors("u", vec![Vector3::new(0.5, 0.0, -0.5); npts])
        .unwrap();
    assert!(v.add_cell_scalars("bad", vec![0.0; n + 1]).is_err());
    assert!(v.add_cell_scalars("bad name", vec![0.0; n]).is_err());
    let dir = temp_dir("round");
    let path = dir.join("blocks.vtu");
    v.write(&path).unwrap();
    let xml = std::fs::read_to_string(&path).unwrap();
    assert!(xml.starts_with("<?xml") && xml.trim_end().ends_with("</VTKFile>"));
    assert_eq!(attr(&xml, "NumberOfCells"), n);
    assert_eq!(attr(&xml, "NumberOfPoints"), npts);
    let pts = array(&xml, "Points");
    assert_eq!(pts.len(), 3 * npts);
    let pts: Vec<f64> = pts.iter().map(|s| s.parse().unwrap()).collect();
    let conn = ints(&xml, "connectivity");
    let offs = ints(&xml, "offsets");
    let types = ints(&xml, "types");
    let faces = ints(&xml, "faces");
    let foffs = ints(&xml, "faceoffsets");
    assert_eq!((offs.len(), types.len(), foffs.len()), (n, n, n));
    assert!(types.iter().all(|&t| t == VTK_POLYHEDRON as i64));
    assert_eq!(*offs.last().unwrap() as usize, conn.len());
    assert_eq!(*foffs.last().unwrap() as usize, faces.len());
    // Walk each cell's face stream: ids within the cell's points; loops match the shapes.
    let (mut c0, mut f0) = (0usize, 0usize);
    for (k, b) in set.blocks.iter().enumerate() {
        let cell_pts: Vec<i64> = conn[c0..offs[k] as usize].to_vec();
        assert_eq!(cell_pts.len(), b.shape.vertices().len());
        let stream = &faces[f0..foffs[k] as usize];
        assert_eq!(stream[0] as usize, b.shape.faces().len());
        let mut q = 1;
        for f in b.shape.faces() {
            let m = stream[q] as usize;
            assert_eq!(m, f.vertices.len());
            for (t, &id) in stream[q + 1..q + 1 + m].iter().enumerate() {
                assert!(cell_pts.contains(&id));
                let p = &pts[3 * id as usize..3 * id as usize + 3];
                let want = b.shape.vertices()[f.vertices[t]];
                assert!((Point3::new(p[0], p[1], p[2]) - want).norm() < 1e-12);
            }
            q += 1 + m;
        }
        assert_eq!(q, stream.len());
        c0 = offs[k] as usize;
        f0 = foffs[k] as usize;
    }
    // Cell and point data.
    let ids = ints(&xml, "block_id");
    assert_eq!(
        ids,
        set.blocks.iter().map(|b| b.id as i64).collect::<Vec<_>>()
    );
    assert_eq!(ints(&xml, "group").len(), n);
    let vol: Vec<f64> = array(&xml, "volume")
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    for (a, b) in vol.iter().zip(&set.blocks) {
        assert!((a - b.shape.volume()).abs() < 1e-12 * a.abs().max(1.0));
    }
    assert_eq!(array(&xml, "displacement").len(), 3 * n);
    assert_eq!(array(&xml, "u").len(), 3 * npts);
    // No temporary file left behind.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "{left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn vtu_cell_checks_and_pvd() {
    let mut v = PolyhedraVtu::new();
    let cube = ConvexPolyhedron::cuboid(Point3::origin(), Point3::new(1.0, 1.0, 1.0)).unwrap();
    let loops: Vec<Vec<usize>> = cube.faces().iter().map(|f| f.vertices.clone()).collect();
    v.add_cell(cube.vertices(), &loops).unwrap();
    assert!(v.add_cell(cube.vertices(), &loops[..3]).is_err());
    assert!(v.add_cell(&cube.vertices()[..4], &loops).is_err());
    assert!(
        v.add_cell(&[Point3::new(f64::NAN, 0.0, 0.0); 8], &loops)
            .is_err()
    );
    let dir = temp_dir("pvd");
    v.write(&dir.join("a_0.vtu")).unwrap();
    let entries = vec![
        (0.0, "a_0.vtu".to_string()),
        (1.5e-3, "a_1.vtu".to_string()),
    ];
    write_pvd(&dir.join("a.pvd"), &entries).unwrap();
    let pvd = std::fs::read_to_string(dir.join("a.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet ").count(), 2);
    assert!(pvd.contains("file=\"a_1.vtu\"") && pvd.contains("timestep=\"1.5e-3\""));
    assert!(write_pvd(&dir.join("b.pvd"), &[(f64::NAN, "x".into())]).is_err());
    assert!(v.write(&dir.join("no/such/dir/x.vtu")).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
