//! ASCII XML VTU writer for polyhedral blocks (VTK_POLYHEDRON = 42 cells) and a `.pvd`
//! collection writer for time series. Files are written atomically (temporary file + rename).
//!
//! Layout: every cell has its own points (blocks move independently), `connectivity` lists a
//! cell's points, `faces` holds per cell `[n_faces, n_0, ids…, n_1, ids…]` with point ids global
//! to the file, and `faceoffsets` the end offset of each cell's run in `faces`. Face loops are
//! counter-clockwise seen from outside (outward normals), as VTK expects.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::block::BlockSet;
use super::error::{GeoResult, GeometryError};

/// VTK cell type of a polyhedron.
pub const VTK_POLYHEDRON: u8 = 42;

/// A set of polyhedral cells and their data, written by [`PolyhedraVtu::write`].
#[derive(Debug, Clone, Default)]
pub struct PolyhedraVtu {
    points: Vec<Point3<f64>>,
    /// Per cell: first point index and face loops (global point ids).
    cells: Vec<(usize, usize, Vec<Vec<usize>>)>,
    cell_scalars: Vec<(String, Vec<f64>)>,
    cell_ints: Vec<(String, Vec<i64>)>,
    cell_vectors: Vec<(String, Vec<Vector3<f64>>)>,
    point_vectors: Vec<(String, Vec<Vector3<f64>>)>,
}

fn check_name(name: &str) -> GeoResult<()> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
    {
        return Err(GeometryError::InvalidInput(format!(
            "data array name {name:?} must be non-empty ASCII [A-Za-z0-9_.-]"
        )));
    }
    Ok(())
}

impl PolyhedraVtu {
    /// An empty file description.
    pub fn new() -> Self {
        Self::default()
    }

    /// Cells of a block set at their stored positions, with cell data `block_id`, `group` and
    /// `volume` (m³).
    pub fn from_blocks(set: &BlockSet) -> GeoResult<Self> {
        let mut v = Self::new();
        for b in &set.blocks {
            let loops: Vec<Vec<usize>> =
                b.shape.faces().iter().map(|f| f.vertices.clone()).collect();
            v.add_cell(b.shape.vertices(), &loops)?;
        }
        v.add_cell_ints("block_id", set.blocks.iter().map(|b| b.id as i64).collect())?;
        v.add_cell_ints("group", set.blocks.iter().map(|b| b.group as i64).collect())?;
        v.add_cell_scalars(
            "volume",
            set.blocks.iter().map(|b| b.shape.volume()).collect(),
        )?;
        Ok(v)
    }

    /// Number of cells.
    pub fn n_cells(&self) -> usize {
        self.cells.len()
    }

    /// Number of points.
    pub fn n_points(&self) -> usize {
        self.points.len()
    }

    /// Adds a polyhedral cell with its own `vertices` (m) and face loops indexing them
    /// (counter-clockwise from outside). Errors on out-of-range ids, short loops or
    /// non-finite points.
    pub fn add_cell(&mut self, vertices: &[Point3<f64>], faces: &[Vec<usize>]) -> GeoResult<()> {
        if vertices.iter().any(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(GeometryError::InvalidInput("non-finite cell vertex".into()));
        }
        if faces.len() < 4 {
            return Err(GeometryError::InvalidInput(format!(
                "a polyhedral cell needs ≥ 4 faces, got {}",
                faces.len()
            )));
        }
        if faces
            .iter()
            .any(|f| f.len() < 3 || f.iter().any(|&i| i >= vertices.len()))
        {
            return Err(GeometryError::InvalidInput(
                "face loop too short or index out of range".into(),
            ));
        }
        let base = self.points.len();
        self.points.extend_from_slice(vertices);
        let loops = faces
            .iter()
            .map(|f| f.iter().map(|&i| i + base).collect())
            .collect();
        self.cells.push((base, vertices.len(), loops));
        Ok(())
    }

    fn check_len(&self, n: usize, want: usize, name: &str) -> GeoResult<()> {
        check_name(name)?;
        if n != want {
            return Err(GeometryError::InvalidInput(format!(
                "array {name} has {n} values, expected {want}"
            )));
        }
        Ok(())
    }

    /// Adds a per-cell Float64 array (one value per cell added so far).
    pub fn add_cell_scalars(&mut self, name: &str, values: Vec<f64>) -> GeoResult<()> {
        self.check_len(values.len(), self.cells.len(), name)?;
        self.cell_scalars.push((name.to_string(), values));
        Ok(())
    }

    /// Adds a per-cell Int64 array.
    pub fn add_cell_ints(&mut self, name: &str, values: Vec<i64>) -> GeoResult<()> {
        self.check_len(values.len(), self.cells.len(), name)?;
        self.cell_ints.push((name.to_string(), values));
        Ok(())
    }

    /// Adds a per-cell 3-vector array (e.g. block displacement, m).
    pub fn add_cell_vectors(&mut self, name: &str, values: Vec<Vector3<f64>>) -> GeoResult<()> {
        self.check_len(values.len(), self.cells.len(), name)?;
        self.cell_vectors.push((name.to_string(), values));
        Ok(())
    }

    /// Adds a per-point 3-vector array, in point order (cell by cell, each cell's vertices in
    /// order), e.g. the displacement of every block vertex (m).
    pub fn add_point_vectors(&mut self, name: &str, values: Vec<Vector3<f64>>) -> GeoResult<()> {
        self.check_len(values.len(), self.points.len(), name)?;
        self.point_vectors.push((name.to_string(), values));
        Ok(())
    }

    /// The XML document.
    pub fn to_xml(&self) -> String {
        let mut s = String::with_capacity(64 * self.points.len() + 1024);
        let _ = writeln!(s, "<?xml version=\"1.0\"?>");
        let _ = writeln!(
            s,
            "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        );
        let _ = writeln!(s, "<UnstructuredGrid>");
        let _ = writeln!(
            s,
            "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
            self.points.len(),
            self.cells.len()
        );
        // Points.
        let _ = writeln!(s, "<Points>");
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">"
        );
        for p in &self.points {
            let _ = writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z);
        }
        let _ = writeln!(s, "</DataArray>\n</Points>");
        // Cells.
        let _ = writeln!(s, "<Cells>");
        let _ = writeln!(
            s,
            "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
        );
        for (base, n, _) in &self.cells {
            let ids: Vec<String> = (*base..base + n).map(|i| i.to_string()).collect();
            let _ = writeln!(s, "{}", ids.join(" "));
        }
        let _ = writeln!(s, "</DataArray>");
        let _ = writeln!(
            s,
            "<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
        );
        let mut off = 0;
        for (_, n, _) in &self.cells {
            off += n;
            let _ = write!(s, "{off} ");
        }
        let _ = writeln!(s, "\n</DataArray>");
        let _ = writeln!(
            s,
            "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">"
        );
        for _ in &self.cells {
            let _ = write!(s, "{VTK_POLYHEDRON} ");
        }
        let _ = writeln!(s, "\n</DataArray>");
        let _ = writeln!(
            s,
            "<DataArray type=\"Int64\" Name=\"faces\" format=\"ascii\">"
        );
        let mut face_offsets = Vec::with_capacity(self.cells.len());
        let mut foff = 0;
        for (_, _, loops) in &self.cells {
            let mut row = vec![loops.len().to_string()];
            for l in loops {
                row.push(l.len().to_string());
                row.extend(l.iter().map(|i| i.to_string()));
            }
            foff += row.len();
            face_offsets.push(foff);
            let _ = writeln!(s, "{}", row.join(" "));
        }
        let _ = writeln!(s, "</DataArray>");
        let _ = writeln!(
            s,
            "<DataArray type=\"Int64\" Name=\"faceoffsets\" format=\"ascii\">"
        );
        for o in face_offsets {
            let _ = write!(s, "{o} ");
        }
        let _ = writeln!(s, "\n</DataArray>\n</Cells>");
        // Cell data.
        let _ = writeln!(s, "<CellData>");
        for (name, v) in &self.cell_ints {
            let _ = writeln!(
                s,
                "<DataArray type=\"Int64\" Name=\"{name}\" format=\"ascii\">"
            );
            for x in v {
                let _ = write!(s, "{x} ");
            }
            let _ = writeln!(s, "\n</DataArray>");
        }
        for (name, v) in &self.cell_scalars {
            let _ = writeln!(
                s,
                "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
            );
            for x in v {
                let _ = write!(s, "{x:e} ");
            }
            let _ = writeln!(s, "\n</DataArray>");
        }
        for (name, v) in &self.cell_vectors {
            write_vectors(&mut s, name, v);
        }
        let _ = writeln!(s, "</CellData>");
        let _ = writeln!(s, "<PointData>");
        for (name, v) in &self.point_vectors {
            write_vectors(&mut s, name, v);
        }
        let _ = writeln!(s, "</PointData>");
        let _ = writeln!(s, "</Piece>\n</UnstructuredGrid>\n</VTKFile>");
        s
    }

    /// Writes the document to `path` atomically.
    pub fn write(&self, path: &Path) -> GeoResult<()> {
        write_atomic(path, self.to_xml().as_bytes())
    }
}

fn write_vectors(s: &mut String, name: &str, v: &[Vector3<f64>]) {
    let _ = writeln!(
        s,
        "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for x in v {
        let _ = writeln!(s, "{:e} {:e} {:e}", x.x, x.y, x.z);
    }
    let _ = writeln!(s, "</DataArray>");
}

/// Writes `bytes` to `path` via a temporary file in the same directory and a rename, so a
/// reader never sees a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> GeoResult<()> {
    let io = |e: std::io::Error| GeometryError::Io(format!("{}: {e}", path.display()));
    let name = path.file_name().ok_or_else(|| {
        GeometryError::InvalidInput(format!("{} has no file name", path.display()))
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Writes a ParaView collection (`.pvd`) listing `(time, file)` pairs, file names relative to
/// the `.pvd` (written as given, XML-escaped), atomically.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> GeoResult<()> {
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
    );
    let _ = writeln!(s, "<Collection>");
    for (t, file) in entries {
        if !t.is_finite() {
            return Err(GeometryError::InvalidInput(format!(
                "pvd time {t} is not finite"
            )));
        }
        let esc = file
            .replace('&', "&amp;")
            .replace('"', "&quot;")
            .replace('<', "&lt;")
            .replace('>', "&gt;");
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{esc}\"/>"
        );
    }
    let _ = writeln!(s, "</Collection>\n</VTKFile>");
    write_atomic(path, s.as_bytes())
}
