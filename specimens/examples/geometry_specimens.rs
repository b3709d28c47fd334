//! Builds the docs/protocols.md §3 cylinder specimens and prints timings and counts.
//!
//! `cargo run -p specimens --release --example geometry_specimens [out_dir]`; with `out_dir`,
//! writes `cylinder-tet.vtu` and `cylinder-laguerre.vtu` there.

use std::path::PathBuf;
use std::time::Instant;

use specimens::geometry::laguerre::{GridPowerCells, laguerre_blocks};
use specimens::geometry::packing::{PackingOptions, random_packing};
use specimens::geometry::specimen::{
    CylinderSpecimenOptions, PlateSpecimenOptions, Specimen, cylinder_laguerre, cylinder_tet,
    plate_with_hole_tet,
};
use specimens::geometry::tetmesh::{TetLattice, TetMesh, TetMeshOptions};
use specimens::geometry::trim::SliverRule;
use specimens::geometry::vtu::PolyhedraVtu;

fn summary(name: &str, sp: &Specimen, secs: f64) {
    let r = &sp.report;
    let n = r.blocks_per_copy;
    let vol: f64 = sp.blocks.blocks[..n].iter().map(|b| b.shape.volume()).sum();
    let ar = sp.blocks.blocks[..n]
        .iter()
        .map(|b| b.shape.aspect_ratio())
        .fold(0.0, f64::max);
    let per_copy = sp.contacts.iter().filter(|c| c.j < n).count();
    let (amin, amax) = sp
        .contacts
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), c| {
            (a.min(c.area), b.max(c.area))
        });
    let (hmin, hmax) = sp
        .contacts
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), c| {
            (a.min(c.h), b.max(c.h))
        });
    let mut hs: Vec<f64> = sp.contacts.iter().map(|c| c.h).collect();
    hs.sort_by(f64::total_cmp);
    let med = hs[hs.len() / 2];
    let small = hs.iter().filter(|&&h| h < 0.2 * med).count();
    println!("{name}: {secs:.3} s");
    println!(
        "  h: median {med:.3}, 1% {:.3}, {small} contacts with h < 0.2·median",
        hs[hs.len() / 100]
    );
    println!(
        "  generated {} blocks (balls {}, empty cells {})",
        r.generated, r.balls, r.empty_cells
    );
    println!(
        "  trim: kept {} (cut {}), outside {}, slivers {}; isolated removed {}",
        r.trim.kept, r.trim.cut, r.trim.outside, r.trim.slivers, r.isolated
    );
    println!(
        "  per copy: {n} blocks, {per_copy} contacts, volume {vol:.4}, max aspect ratio {ar:.2}; total {} blocks, {} contacts",
        sp.blocks.len(),
        sp.contacts.len()
    );
    println!(
        "  contacts: area {amin:.3e}..{amax:.3e}, h {hmin:.3}..{hmax:.3}; filtered {}, one-sided {}, max area mismatch {:.1e}",
        r.contacts.below_area_filter, r.contacts.one_sided, r.contacts.max_area_mismatch
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).map(PathBuf::from);
    let opts = CylinderSpecimenOptions::protocol();
    println!(
        "faceted cylinder volume {:.4} ({} facets)",
        opts.cylinder.faceted_volume(),
        opts.cylinder.facets
    );

    let t = Instant::now();
    let mesh = TetMesh::generate(&TetMeshOptions::new(opts.min, opts.max, 3.0, 1))?;
    let tm = t.elapsed().as_secs_f64();
    println!(
        "tet mesh (edge 3): {} tets, divisions {:?}, {tm:.3} s, quality {:?}, repaired nodes {}",
        mesh.tets.len(),
        mesh.divisions,
        mesh.quality(),
        mesh.repaired_nodes
    );
    let mut ars: Vec<f64> = mesh
        .blocks()?
        .blocks
        .iter()
        .map(|b| b.shape.aspect_ratio())
        .collect();
    ars.sort_by(f64::total_cmp);
    println!(
        "  uncut tet aspect ratios: median {:.2}, 99% {:.2}, max {:.2}",
        ars[ars.len() / 2],
        ars[ars.len() * 99 / 100],
        ars[ars.len() - 1]
    );
    let t = Instant::now();
    let tet = cylinder_tet(&opts, 3.0, 0.2, TetLattice::Kuhn, 1)?;
    summary(
        "cylinder_tet (edge 3, J 0.2)",
        &tet,
        t.elapsed().as_secs_f64(),
    );

    let rel = CylinderSpecimenOptions {
        slivers: SliverRule {
            min_volume_fraction: 0.05,
            ..SliverRule::default()
        },
        ..opts
    };
    let t = Instant::now();
    let tet_rel = cylinder_tet(&rel, 3.0, 0.2, TetLattice::Kuhn, 1)?;
    summary(
        "cylinder_tet with pieces < 5% of their tet also deleted",
        &tet_rel,
        t.elapsed().as_secs_f64(),
    );

    let t = Instant::now();
    let sites = random_packing(&PackingOptions::protocol(opts.min, opts.max, 1))?;
    let tp = t.elapsed().as_secs_f64();
    let solid: f64 = sites
        .iter()
        .map(|s| 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3))
        .sum();
    println!(
        "packing: {} balls, solid fraction {:.3}, {tp:.3} s",
        sites.len(),
        solid / 16000.0
    );
    // Saturation estimate: random candidate centres where a ball of r_min would still fit.
    let mut rng = specimens::geometry::rng::SplitMix64::new(7);
    let free = (0..20_000)
        .filter(|_| {
            let c = nalgebra::Point3::new(
                rng.range(-29.5, -10.5),
                rng.range(-9.5, 9.5),
                rng.range(-19.5, 19.5),
            );
            sites
                .iter()
                .all(|b| (b.centre - c).norm() >= b.radius + 0.5)
        })
        .count();
    println!("  free candidate centres for an r = 0.5 ball: {free} of 20000 samples");
    let t = Instant::now();
    let (cells, empty) = laguerre_blocks(&sites, opts.min, opts.max, &GridPowerCells)?;
    println!(
        "laguerre cells: {} ({} empty), Σ V = {:.10}, {:.3} s",
        cells.len(),
        empty,
        cells.total_volume(),
        t.elapsed().as_secs_f64()
    );
    let t = Instant::now();
    let lag = cylinder_laguerre(&opts, &PackingOptions::protocol(opts.min, opts.max, 1))?;
    summary(
        "cylinder_laguerre (r 0.5-0.6)",
        &lag,
        t.elapsed().as_secs_f64(),
    );

    let t = Instant::now();
    let plate = plate_with_hole_tet(&PlateSpecimenOptions::protocol())?;
    println!(
        "plate_with_hole_tet (§4, edge 10/3): {:.3} s, {} blocks per copy, {} in all, {} contacts, {} hole blocks",
        t.elapsed().as_secs_f64(),
        plate.specimen.report.blocks_per_copy,
        plate.specimen.blocks.len(),
        plate.specimen.contacts.len(),
        plate.hole_ids.len()
    );

    if let Some(dir) = out {
        std::fs::create_dir_all(&dir)?;
        let t = Instant::now();
        PolyhedraVtu::from_blocks(&tet.blocks)?.write(&dir.join("cylinder-tet.vtu"))?;
        PolyhedraVtu::from_blocks(&lag.blocks)?.write(&dir.join("cylinder-laguerre.vtu"))?;
        PolyhedraVtu::from_blocks(&plate.specimen.blocks)?.write(&dir.join("plate-hole.vtu"))?;
        println!(
            "VTU written to {} in {:.3} s",
            dir.display(),
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
