//! The cylinder study of docs/fidelity.md §2: where the deck's platen measure of E departs
//! from the bulk one. Run (minutes per case on the protocol specimen):
//!   cargo test --release -p specimens --test cylinder_fidelity -- --ignored --nocapture
//! `FIDELITY_CASES` picks cases by name (comma-separated; default all); `FIDELITY_SEEDS` the
//! seeds (default 1,2,3). Each line prints the deck and bulk ratios to the inputs and the two
//! factors the deck's E over the bulk E splits into:
//!   E_deck / E_bulk = (A_section / A_cap) × (ε_bulk / ε_platen),
//! the cap-area deficit (slivers deleted at the cut ends) and the strain deficit (the rigid
//! platen layers and the end restraint).

use contact_api::Method;
use nalgebra::Point3;
use specimens::blocks::lab::{PlatenSprings, SqueezeOptions, cylinder_squeeze};
use specimens::geometry::delaunay::{BlockSeeds, DelaunayOptions, UnstructuredMesh};
use specimens::geometry::packing::PackingOptions;
use specimens::geometry::specimen::{
    CylinderSpecimenOptions, cylinder_from_blocks, cylinder_laguerre, cylinder_tet,
};
use specimens::geometry::tetmesh::TetLattice;
use specimens::geometry::trim::Cylinder;

struct Case {
    name: &'static str,
    packing: &'static str,
    smooth: bool,
    tall: bool,
    cap: bool,
}

const CASES: &[Case] = &[
    Case {
        name: "delaunay-cap",
        packing: "delaunay",
        smooth: false,
        tall: false,
        cap: true,
    },
    Case {
        name: "delaunay-platens",
        packing: "delaunay",
        smooth: false,
        tall: false,
        cap: true,
    },
    Case {
        name: "bcc-platens",
        packing: "bcc",
        smooth: false,
        tall: false,
        cap: true,
    },
    Case {
        name: "laguerre-platens",
        packing: "laguerre",
        smooth: false,
        tall: false,
        cap: true,
    },
    Case {
        name: "bcc-cap",
        packing: "bcc",
        smooth: false,
        tall: false,
        cap: true,
    },
    Case {
        name: "laguerre-cap",
        packing: "laguerre",
        smooth: false,
        tall: false,
        cap: true,
    },
    Case {
        name: "bcc",
        packing: "bcc",
        smooth: false,
        tall: false,
        cap: false,
    },
    Case {
        name: "delaunay",
        packing: "delaunay",
        smooth: false,
        tall: false,
        cap: false,
    },
    Case {
        name: "laguerre",
        packing: "laguerre",
        smooth: false,
        tall: false,
        cap: false,
    },
    Case {
        name: "bcc-smooth",
        packing: "bcc",
        smooth: true,
        tall: false,
        cap: false,
    },
    Case {
        name: "delaunay-smooth",
        packing: "delaunay",
        smooth: true,
        tall: false,
        cap: false,
    },
    Case {
        name: "delaunay-tall",
        packing: "delaunay",
        smooth: false,
        tall: true,
        cap: false,
    },
    Case {
        name: "laguerre-smooth",
        packing: "laguerre",
        smooth: true,
        tall: false,
        cap: false,
    },
    Case {
        name: "delaunay-centroid",
        packing: "delaunay-centroid",
        smooth: false,
        tall: false,
        cap: false,
    },
    Case {
        name: "bcc-tall",
        packing: "bcc",
        smooth: false,
        tall: true,
        cap: false,
    },
    Case {
        name: "laguerre-tall",
        packing: "laguerre",
        smooth: false,
        tall: true,
        cap: false,
    },
];

#[test]
#[ignore = "a study: minutes per case (docs/fidelity.md §2)"]
fn cylinder_fidelity_study() {
    let pick: Option<Vec<String>> = std::env::var("FIDELITY_CASES")
        .ok()
        .map(|s| s.split(',').map(|x| x.trim().to_string()).collect());
    let seeds: Vec<u64> = std::env::var("FIDELITY_SEEDS")
        .unwrap_or_else(|_| "1,2,3".into())
        .split(',')
        .map(|x| x.trim().parse().expect("FIDELITY_SEEDS: integers"))
        .collect();
    // `FIDELITY_NU` (default 0.25) and `FIDELITY_STEPS` (default the deck's 1600; doubled
    // for the tall cases) are diagnostics: ν = 0 isolates the lattice from the Poisson
    // correction, more steps the quasi-static settling.
    let nu: f64 = std::env::var("FIDELITY_NU")
        .map(|s| s.trim().parse().expect("FIDELITY_NU: a number"))
        .unwrap_or(0.25);
    let steps: u64 = std::env::var("FIDELITY_STEPS")
        .map(|s| s.trim().parse().expect("FIDELITY_STEPS: an integer"))
        .unwrap_or(1600);
    // `FIDELITY_KEEP_SLIVERS` (diagnostic): keep the trimmed slivers the deck deletes.
    let keep_slivers = std::env::var("FIDELITY_KEEP_SLIVERS").is_ok();
    println!(
        "case,seed,blocks,E_deck/E_in,E_bulk/E_in,nu_deck/nu_in,nu_blocks/nu_in,nu_bulk/nu_in,A_section/A_cap,eps_bulk/eps_platen,E_centroids/E_in,E_drift,fallbacks,wall_s"
    );
    for case in CASES {
        if pick
            .as_ref()
            .is_some_and(|p| !p.iter().any(|n| n == case.name))
        {
            continue;
        }
        for &seed in &seeds {
            let mut opts = CylinderSpecimenOptions::protocol();
            opts.replica = None;
            // "-platens": the platen springs from the cap and the cap pieces kept as platens.
            opts.slivers.keep_cap_pieces = case.name.ends_with("-platens");
            if keep_slivers {
                // Only flat pieces go: the cap-area deficit without sliver deletion.
                opts.slivers.max_aspect_ratio = f64::MAX;
                opts.slivers.min_volume = 0.0;
            }
            if case.tall {
                // Twice the height, the same radius and box section.
                opts.min = Point3::new(-30.0, -10.0, -36.0);
                opts.max = Point3::new(-10.0, 10.0, 36.0);
                opts.cylinder = Cylinder::along_z(Point3::new(-20.0, 0.0, 0.0), 8.0, 64.0);
            }
            let t = std::time::Instant::now();
            let spec = match case.packing {
                "bcc" => cylinder_tet(&opts, 3.0, 0.05, TetLattice::Bcc, seed),
                "delaunay" => cylinder_tet(&opts, 3.0, 0.0, TetLattice::Delaunay, seed),
                "delaunay-centroid" => {
                    let m = UnstructuredMesh::generate(&DelaunayOptions::with_edge(
                        opts.min, opts.max, 3.0, seed,
                    ))
                    .expect("mesh");
                    cylinder_from_blocks(m.blocks(BlockSeeds::Centroid).expect("blocks"), &opts)
                }
                _ => cylinder_laguerre(&opts, &PackingOptions::protocol(opts.min, opts.max, seed)),
            }
            .expect("specimen");
            let so = SqueezeOptions {
                cylinder: opts.cylinder,
                smooth_platens: case.smooth,
                platen_springs: if case.cap {
                    PlatenSprings::FromCap
                } else {
                    PlatenSprings::AsBuilt
                },
                // The taller specimen takes the same strain: twice the platen travel per step
                // would double the rate, so keep the speed and double the steps.
                steps: if case.tall { 2 * steps } else { steps },
                ..SqueezeOptions::protocol()
            };
            let r = cylinder_squeeze(
                &spec,
                &models::SpringNetwork {
                    ten: 1e100,
                    coh: 1e100,
                    ..Default::default()
                },
                &Method::ComputeStiffness {
                    emod: 80e9,
                    poisson: nu,
                },
                &so,
            )
            .expect("squeeze");
            println!(
                "{},{seed},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.2e},{},{:.1}",
                case.name,
                r.blocks,
                r.e_measured / 80e9,
                r.e_interior / 80e9,
                r.nu_protocol / nu,
                r.nu_measured / nu,
                r.nu_lateral / nu,
                r.section_area / r.area,
                r.strain_interior / r.strain,
                r.e_platen_centroids / 80e9,
                r.e_drift,
                r.platen_fallbacks,
                t.elapsed().as_secs_f64()
            );
        }
    }
}
