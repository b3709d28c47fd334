//! Reading ball packings in the benchmark CSV format (`specimens/data/README.md`): `#` comment
//! lines (the first gives the cube edge as `[0, L]^3`), a header line, then
//! `x,y,z,radius,vx,vy,vz` per ball (SI units).
//!
//! The two benchmark packings of `specimens/data/` are compiled into the library
//! ([`BUILTIN_PACKINGS`]), so a binary finds them wherever it runs, with no working directory,
//! no environment variable and no source tree beside it (2.6 MB of text in the binary).

use crate::body::Balls;
use crate::domain::Domain;
use crate::error::{Result, SpecimenError, invalid};
use nalgebra::Vector3;

/// A packing read from CSV: balls (with velocities) and the periodic cube they live in.
#[derive(Debug, Clone)]
pub struct Packing {
    /// The balls.
    pub balls: Balls,
    /// The periodic cube `[0, L]³`.
    pub domain: Domain,
}

/// Parses the CSV text; `density` (kg/m³) sets the masses. `name` is used in error messages.
pub fn parse_packing(text: &str, density: f64, name: &str) -> Result<Packing> {
    let mut edge = None;
    let mut balls = Balls::new();
    let mut header_seen = false;
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(c) = line.strip_prefix('#') {
            if edge.is_none()
                && let Some(a) = c.find(", ")
                && let Some(b) = c[a..].find(']')
            {
                edge = c[a + 2..a + b].trim().parse::<f64>().ok();
            }
            continue;
        }
        if !header_seen {
            header_seen = true;
            if line.starts_with('x') {
                continue;
            }
        }
        let vals: Vec<f64> = line
            .split(',')
            .map(|t| t.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| invalid(&format!("{name}:{} number", ln + 1), e, "a float"))?;
        if vals.len() != 7 {
            return Err(invalid(
                &format!("{name}:{} column count", ln + 1),
                vals.len(),
                "7 (x,y,z,radius,vx,vy,vz)",
            ));
        }
        let i = balls
            .add(Vector3::new(vals[0], vals[1], vals[2]), vals[3], density)
            .map_err(|e| at_line(e, &format!("{name}:{}", ln + 1)))?;
        if !(vals[4].is_finite() && vals[5].is_finite() && vals[6].is_finite()) {
            return Err(invalid(
                &format!("{name}:{} ball velocity (m/s)", ln + 1),
                format!("[{}, {}, {}]", vals[4], vals[5], vals[6]),
                "finite",
            ));
        }
        balls.vel_mut()[i] = Vector3::new(vals[4], vals[5], vals[6]);
    }
    let l = edge.ok_or_else(|| SpecimenError::InvalidInput {
        what: format!("{name}: cube edge"),
        value: "missing".into(),
        allowed: "a first comment line containing `[0, L]`".into(),
    })?;
    let domain = Domain::periodic(Vector3::zeros(), Vector3::repeat(l))
        .map_err(|e| at_line(e, &format!("{name}: cube edge")))?;
    Ok(Packing { balls, domain })
}

/// `e` with `place` (file and line) put before what it is about.
fn at_line(e: SpecimenError, place: &str) -> SpecimenError {
    match e {
        SpecimenError::InvalidInput {
            what,
            value,
            allowed,
        } => SpecimenError::InvalidInput {
            what: format!("{place} {what}"),
            value,
            allowed,
        },
        other => other,
    }
}

/// The benchmark packings shipped in `specimens/data/`: file name and text, byte for byte the
/// files (the other codes' figures belong to these exact files).
pub const BUILTIN_PACKINGS: [(&str, &str); 2] = [
    ("bench-2000.csv", include_str!("../data/bench-2000.csv")),
    ("bench-20000.csv", include_str!("../data/bench-20000.csv")),
];

/// The compiled-in benchmark packing `name` (`bench-2000.csv` or `bench-20000.csv`, see
/// [`BUILTIN_PACKINGS`]); `density` in kg/m³ (the benchmark uses 2000). Errors name the
/// allowed names.
pub fn builtin_packing(name: &str, density: f64) -> Result<Packing> {
    let Some((file, text)) = BUILTIN_PACKINGS.iter().find(|(f, _)| *f == name) else {
        let names: Vec<&str> = BUILTIN_PACKINGS.iter().map(|(f, _)| *f).collect();
        return Err(invalid("built-in packing", name, &names.join(" or ")));
    };
    parse_packing(text, density, &format!("specimens/data/{file}"))
}

/// Reads a packing file.
pub fn read_packing(path: &std::path::Path, density: f64) -> Result<Packing> {
    let text = std::fs::read_to_string(path).map_err(|e| SpecimenError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    parse_packing(&text, density, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_format_and_rejects_bad_rows() {
        let t = "# periodic cube [0, 2.0e-02]^3 m\n# law\nx,y,z,radius,vx,vy,vz\n1e-3,2e-3,3e-3,1e-3,0.1,0,0\n";
        let p = parse_packing(t, 2000.0, "t").unwrap();
        assert_eq!(p.balls.len(), 1);
        assert!((p.domain.lengths().x - 0.02).abs() < 1e-15);
        assert_eq!(p.balls.vel()[0].x, 0.1);
        assert!(parse_packing("# [0, 1]\nx\n1,2,3\n", 1.0, "t").is_err());
        assert!(parse_packing("x\n1,2,3,1,0,0,0\n", 1.0, "t").is_err());
    }

    #[test]
    fn builtin_packings_are_the_shipped_files() {
        // The data README: 2000 balls in a 3.005053705e-2 m cube, packing fraction 0.630.
        let p = builtin_packing("bench-2000.csv", 2000.0).unwrap();
        assert_eq!(p.balls.len(), 2000);
        assert!((p.domain.lengths().x - 3.005053705e-2).abs() < 1e-15);
        let phi = p.balls.solid_volume() / p.domain.lengths().x.powi(3);
        assert!((phi - 0.630).abs() < 0.005, "packing fraction {phi}");
        // The compiled-in text is the file in the source tree, unchanged.
        let on_disk =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/bench-20000.csv"))
                .unwrap();
        assert_eq!(BUILTIN_PACKINGS[1].1, on_disk);
        assert_eq!(
            builtin_packing("bench-20000.csv", 2000.0)
                .unwrap()
                .balls
                .len(),
            20000
        );
        let e = builtin_packing("bench-3.csv", 2000.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bench-3.csv") && e.contains("bench-2000.csv or bench-20000.csv"),
            "{e}"
        );
    }
}
