//! VTK output for ParaView: XML unstructured grids (`.vtu`, ASCII) and a `.pvd` time series.
//!
//! * Balls ([`write_balls_vtu`]): one point per ball (a `VTK_VERTEX` cell each), point data
//!   `radius` (m), `velocity` (m/s), `spin` (rad/s), `force` (unbalanced, N), `group`, `fixity`.
//!   In ParaView use the Glyph filter (sphere, scale by `radius`, scale factor 2).
//! * Contacts ([`write_contacts_vtu`]): one `VTK_LINE` per active contact from the centre of
//!   ball 1 to the centre of (the periodic image of) ball 2, so lines never cross the box.
//!   Cell data: `force` (global force on ball 1, N), `normal_force` (N, tension positive),
//!   `shear_force` (magnitude, N), `gap` (m), `bond_status` (0 unbonded, 1 bonded,
//!   2 softening, 3 sliding, 4 broken in tension, 5 broken in shear), `ball1`, `ball2`.
//! * Walls ([`write_walls_vtu`]): one `VTK_POLYGON` (a triangle) per facet, with its own three
//!   points. Cell data: `wall` (index), `velocity` (the wall's, m/s), `force` (N, global: the
//!   force the balls exert on this facet, from the contacts whose closest point lies on it; a
//!   wall's facets sum to [`Solver::wall_force`]), `normal` (the facet's active side).
//!
//! Numbers are written in Rust's shortest round-trip form, so [`read_vtu`] gives back the exact
//! values. Files are written atomically (temporary file + rename).

use crate::checkpoint::atomic_write;
use crate::error::{Result, SpecimenError};
use crate::solver::Solver;
use contact_api::{BondStatus, ContactModel};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

/// Integer code of a bond status in the VTK output.
pub fn bond_status_code(s: BondStatus) -> i32 {
    match s {
        BondStatus::Unbonded => 0,
        BondStatus::Bonded => 1,
        BondStatus::Softening => 2,
        BondStatus::Sliding => 3,
        BondStatus::BrokenTension => 4,
        BondStatus::BrokenShear => 5,
    }
}

struct Grid {
    out: String,
}

impl Grid {
    fn new(n_points: usize, n_cells: usize) -> Self {
        let mut out = String::with_capacity(256 + n_points * 64);
        out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
        let _ = writeln!(
            out,
            "<Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{n_cells}\">"
        );
        Grid { out }
    }

    fn array_f64<'a>(&mut self, name: &str, comps: usize, vals: impl Iterator<Item = &'a f64>) {
        let _ = writeln!(
            self.out,
            "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">"
        );
        for (k, v) in vals.enumerate() {
            if k > 0 {
                self.out.push(if k % comps == 0 { '\n' } else { ' ' });
            }
            // Non-finite values are written as 0 so the file stays readable by VTK.
            let v = if v.is_finite() { *v } else { 0.0 };
            let _ = write!(self.out, "{v:?}");
        }
        self.out.push_str("\n</DataArray>\n");
    }

    fn array_vec(&mut self, name: &str, vals: &[Vector3<f64>]) {
        self.array_f64(name, 3, vals.iter().flat_map(|v| v.iter()));
    }

    fn array_int(&mut self, ty: &str, name: &str, vals: impl Iterator<Item = i64>) {
        let _ = writeln!(
            self.out,
            "<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">"
        );
        for (k, v) in vals.enumerate() {
            if k > 0 {
                self.out.push(if k % 16 == 0 { '\n' } else { ' ' });
            }
            let _ = write!(self.out, "{v}");
        }
        self.out.push_str("\n</DataArray>\n");
    }

    fn open(&mut self, tag: &str) {
        let _ = writeln!(self.out, "<{tag}>");
    }

    fn close(&mut self, tag: &str) {
        let _ = writeln!(self.out, "</{tag}>");
    }

    fn cells(&mut self, n_cells: usize, per_cell: usize, vtk_type: i64) {
        self.open("Cells");
        self.array_int("Int64", "connectivity", 0..(n_cells * per_cell) as i64);
        self.array_int(
            "Int64",
            "offsets",
            (1..=n_cells as i64).map(|c| c * per_cell as i64),
        );
        self.array_int("UInt8", "types", (0..n_cells).map(|_| vtk_type));
        self.close("Cells");
    }

    fn finish(mut self) -> String {
        self.out
            .push_str("</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
        self.out
    }
}

/// The balls as a VTU document (see the module docs).
pub fn balls_vtu<M: ContactModel>(s: &Solver<M>) -> String {
    let b = s.balls();
    let n = b.len();
    let mut g = Grid::new(n, n);
    g.open("Points");
    g.array_vec("points", b.pos());
    g.close("Points");
    g.cells(n, 1, 1);
    g.open("PointData Scalars=\"radius\" Vectors=\"velocity\"");
    g.array_f64("radius", 1, b.radius().iter());
    g.array_vec("velocity", b.vel());
    g.array_vec("spin", b.spin());
    g.array_vec("force", b.force());
    g.array_int("Int32", "group", b.group().iter().map(|&x| x as i64));
    g.array_int("Int32", "fixity", b.fixity().iter().map(|f| f.0 as i64));
    g.close("PointData");
    g.finish()
}

/// The active contacts as a VTU document (see the module docs).
pub fn contacts_vtu<M: ContactModel>(s: &Solver<M>) -> String {
    let c = s.contacts();
    let pos = s.balls().pos();
    let idx: Vec<usize> = (0..c.len()).filter(|&k| c.outputs()[k].active).collect();
    let n = idx.len();
    let mut g = Grid::new(2 * n, n);
    let mut pts = Vec::with_capacity(2 * n);
    for &k in &idx {
        let x1 = pos[c.pairs()[k][0] as usize];
        pts.push(x1);
        pts.push(x1 + c.outputs()[k].branch);
    }
    g.open("Points");
    g.array_vec("points", &pts);
    g.close("Points");
    g.cells(n, 2, 3);
    g.open("CellData Vectors=\"force\"");
    let forces: Vec<Vector3<f64>> = idx.iter().map(|&k| c.outputs()[k].force).collect();
    g.array_vec("force", &forces);
    let (mut fnorm, mut fshear, mut gap) = (Vec::new(), Vec::new(), Vec::new());
    for &k in &idx {
        let o = &c.outputs()[k];
        let nrm = c.frame(k).normal;
        let f_n = o.force.dot(&nrm);
        fnorm.push(f_n);
        fshear.push((o.force - nrm * f_n).norm());
        gap.push(o.gap);
    }
    g.array_f64("normal_force", 1, fnorm.iter());
    g.array_f64("shear_force", 1, fshear.iter());
    g.array_f64("gap", 1, gap.iter());
    g.array_int(
        "Int32",
        "bond_status",
        idx.iter()
            .map(|&k| bond_status_code(c.models()[k].bond_status(&c.states()[k])) as i64),
    );
    g.array_int(
        "Int64",
        "ball1",
        idx.iter().map(|&k| c.pairs()[k][0] as i64),
    );
    g.array_int(
        "Int64",
        "ball2",
        idx.iter().map(|&k| c.pairs()[k][1] as i64),
    );
    g.close("CellData");
    g.finish()
}

/// The walls' facets as a VTU document (see the module docs).
pub fn walls_vtu<M: ContactModel>(s: &Solver<M>) -> String {
    let walls = s.walls();
    let n: usize = walls.iter().map(|w| w.facets().len()).sum();
    // Facet reactions: minus the force on the balls, summed in contact order.
    let mut start = Vec::with_capacity(walls.len());
    let mut k = 0;
    for w in walls {
        start.push(k);
        k += w.facets().len();
    }
    let mut force = vec![Vector3::zeros(); n];
    let wc = s.wall_contacts();
    for (key, o) in wc.keys().iter().zip(wc.outputs()) {
        if o.active {
            force[start[key[1] as usize] + o.facet as usize] -= o.force;
        }
    }
    let mut pts = Vec::with_capacity(3 * n);
    let (mut vel, mut normal, mut id) = (Vec::new(), Vec::new(), Vec::new());
    for (w, wall) in walls.iter().enumerate() {
        for f in 0..wall.facets().len() {
            pts.extend_from_slice(&wall.facet_vertices(f));
            vel.push(wall.velocity());
            normal.push(wall.facet_normal(f));
            id.push(w as i64);
        }
    }
    let mut g = Grid::new(3 * n, n);
    g.open("Points");
    g.array_vec("points", &pts);
    g.close("Points");
    g.cells(n, 3, 7);
    g.open("CellData Vectors=\"force\"");
    g.array_int("Int32", "wall", id.into_iter());
    g.array_vec("velocity", &vel);
    g.array_vec("force", &force);
    g.array_vec("normal", &normal);
    g.close("CellData");
    g.finish()
}

/// Writes [`walls_vtu`] to `path` atomically.
pub fn write_walls_vtu<M: ContactModel>(s: &Solver<M>, path: &Path) -> Result<()> {
    atomic_write(path, walls_vtu(s).as_bytes())
}

/// Writes [`balls_vtu`] to `path` atomically.
pub fn write_balls_vtu<M: ContactModel>(s: &Solver<M>, path: &Path) -> Result<()> {
    atomic_write(path, balls_vtu(s).as_bytes())
}

/// Writes [`contacts_vtu`] to `path` atomically.
pub fn write_contacts_vtu<M: ContactModel>(s: &Solver<M>, path: &Path) -> Result<()> {
    atomic_write(path, contacts_vtu(s).as_bytes())
}

/// A ParaView `.pvd` collection: a list of `(time, file)` datasets.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Pvd {
    /// `(time (s), file name relative to the .pvd, part index)` entries in order.
    pub entries: Vec<(f64, String, u32)>,
}

impl Pvd {
    /// Adds a dataset at `time` (s); `part` distinguishes datasets at the same time (0 balls,
    /// 1 contacts, 2 walls by convention).
    pub fn push(&mut self, time: f64, file: &str, part: u32) {
        self.entries.push((time, file.to_string(), part));
    }

    /// Writes the collection to `path` atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
        );
        for (t, f, p) in &self.entries {
            let f = f
                .replace('&', "&amp;")
                .replace('"', "&quot;")
                .replace('<', "&lt;");
            let _ = writeln!(s, "<DataSet timestep=\"{t:?}\" part=\"{p}\" file=\"{f}\"/>");
        }
        s.push_str("</Collection>\n</VTKFile>\n");
        atomic_write(path, s.as_bytes())
    }
}

/// What [`read_vtu`] found in a VTU document.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VtuContents {
    /// `NumberOfPoints` of the piece.
    pub n_points: usize,
    /// `NumberOfCells` of the piece.
    pub n_cells: usize,
    /// Every `DataArray`: name, number of components, values.
    pub arrays: Vec<(String, usize, Vec<f64>)>,
}

impl VtuContents {
    /// The values of the array called `name`.
    pub fn array(&self, name: &str) -> Option<&[f64]> {
        self.arrays
            .iter()
            .find(|a| a.0 == name)
            .map(|a| a.2.as_slice())
    }
}

fn attr(tag: &str, name: &str) -> Option<String> {
    let key = format!("{name}=\"");
    let a = tag.find(&key)? + key.len();
    let b = tag[a..].find('"')? + a;
    Some(tag[a..b].to_string())
}

/// A minimal reader for ASCII VTU files as written here (for tests and tools): checks the
/// `VTKFile`/`UnstructuredGrid`/`Piece` structure and that every array has the length its
/// section implies (points, cells, connectivity), and returns the arrays.
pub fn read_vtu(text: &str) -> Result<VtuContents> {
    let bad = |why: String| SpecimenError::InvalidInput {
        what: "VTU document".into(),
        value: why,
        allowed: "an ASCII UnstructuredGrid written by bondlab".into(),
    };
    if !text.contains("<VTKFile type=\"UnstructuredGrid\"")
        || !text.trim_end().ends_with("</VTKFile>")
    {
        return Err(bad("missing VTKFile/UnstructuredGrid envelope".into()));
    }
    let piece_at = text.find("<Piece ").ok_or_else(|| bad("no Piece".into()))?;
    let piece_end = text[piece_at..]
        .find('>')
        .ok_or_else(|| bad("bad Piece".into()))?
        + piece_at;
    let piece = &text[piece_at..piece_end];
    let num = |n: &str| -> Result<usize> {
        attr(piece, n)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| bad(format!("Piece lacks {n}")))
    };
    let mut out = VtuContents {
        n_points: num("NumberOfPoints")?,
        n_cells: num("NumberOfCells")?,
        arrays: Vec::new(),
    };
    let mut rest = &text[piece_end..];
    let mut section = "";
    while let Some(a) = rest.find('<') {
        let b = rest[a..]
            .find('>')
            .ok_or_else(|| bad("unclosed tag".into()))?
            + a;
        let tag = &rest[a + 1..b];
        for s in ["Points", "Cells", "PointData", "CellData"] {
            if tag == s || tag.starts_with(&format!("{s} ")) {
                section = s;
            }
        }
        if tag.starts_with("DataArray") {
            let name = attr(tag, "Name").ok_or_else(|| bad("DataArray without Name".into()))?;
            let comps: usize = attr(tag, "NumberOfComponents")
                .map(|v| v.parse().unwrap_or(0))
                .unwrap_or(1);
            let end = rest[b..]
                .find("</DataArray>")
                .ok_or_else(|| bad(format!("array {name} not closed")))?
                + b;
            let vals: Vec<f64> = rest[b + 1..end]
                .split_whitespace()
                .map(|t| t.parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|e| bad(format!("array {name}: {e}")))?;
            let expected = match (section, name.as_str()) {
                ("Points", _) | ("PointData", _) => Some(out.n_points * comps),
                ("CellData", _) | ("Cells", "offsets") | ("Cells", "types") => {
                    Some(out.n_cells * comps)
                }
                _ => None,
            };
            if let Some(e) = expected
                && e != vals.len()
            {
                return Err(bad(format!(
                    "array {name} has {} values, expected {e}",
                    vals.len()
                )));
            }
            out.arrays.push((name, comps, vals));
            rest = &rest[end + "</DataArray>".len()..];
        } else {
            rest = &rest[b + 1..];
        }
    }
    Ok(out)
}
