//! The hole of docs/protocols.md §4 (coarse version) and its plane-strain Kirsch reference.

use specimens::blocks::hole::{HoleOptions, hole_test, kirsch_displacement};

/// Induced plane-strain stress (Pa) of the Kirsch field at `(x, z)`, by central differences.
fn kirsch_stress(sx: f64, sz: f64, a: f64, e: f64, nu: f64, x: f64, z: f64) -> [f64; 3] {
    let d = 1e-6 * a;
    let u = |x: f64, z: f64| kirsch_displacement(sx, sz, a, e, nu, x, z);
    let (uxp, uxm) = (u(x + d, z), u(x - d, z));
    let (uzp, uzm) = (u(x, z + d), u(x, z - d));
    let exx = (uxp.x - uxm.x) / (2.0 * d);
    let ezz = (uzp.y - uzm.y) / (2.0 * d);
    let exz = 0.5 * ((uzp.x - uzm.x) + (uxp.y - uxm.y)) / (2.0 * d);
    let g = e / (2.0 * (1.0 + nu));
    let lam = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    [
        lam * (exx + ezz) + 2.0 * g * exx,
        lam * (exx + ezz) + 2.0 * g * ezz,
        2.0 * g * exz,
    ]
}

#[test]
fn kirsch_excavation_field_frees_the_hole_wall_and_decays() {
    let (sx, sz, a, e) = (-10e6, 10e6, 10.0, 80e9);
    for nu in [0.0, 0.25] {
        // Induced stress cancels the pre-stress traction on the wall: σ_rr = −σ⁰_rr, σ_rθ = −σ⁰_rθ.
        let s = kirsch_stress(sx, sz, a, e, nu, a * (1.0 + 1e-4), 0.0);
        assert!(
            (s[0] + sx).abs() < 2e-3 * sx.abs(),
            "ν {nu}: σxx at the side {}",
            s[0]
        );
        assert!(s[2].abs() < 2e-3 * sx.abs());
        let s = kirsch_stress(sx, sz, a, e, nu, 0.0, a * (1.0 + 1e-4));
        assert!(
            (s[1] + sz).abs() < 2e-3 * sz.abs(),
            "σzz at the crown {}",
            s[1]
        );
        let th = 0.7f64;
        let (c, sn) = (th.cos(), th.sin());
        let s = kirsch_stress(sx, sz, a, e, nu, a * 1.0001 * c, a * 1.0001 * sn);
        // σ_rr of the induced field at an oblique wall point equals −σ⁰_rr.
        let srr = s[0] * c * c + s[1] * sn * sn + 2.0 * s[2] * c * sn;
        let s0rr = sx * c * c + sz * sn * sn;
        assert!(
            (srr + s0rr).abs() < 3e-3 * sx.abs(),
            "σrr {srr} vs {}",
            -s0rr
        );
        // Far away the induced field vanishes like a²/r.
        let far = kirsch_displacement(sx, sz, a, e, nu, 0.0, 1e4 * a);
        let near = kirsch_displacement(sx, sz, a, e, nu, 0.0, a);
        assert!(far.norm() < 2e-4 * near.norm());
    }
    // The crown opening (σzz − σxx)·a·(3 − 4ν)/(4G): 3.125e-3 m at ν = 0.25, ×1.2 at ν = 0.
    let u25 = kirsch_displacement(sx, sz, a, e, 0.25, 0.0, a).y;
    let u0 = kirsch_displacement(sx, sz, a, e, 0.0, 0.0, a).y;
    assert!((u25 - 3.125e-3).abs() < 1e-12);
    assert!((u0 / u25 - 1.2).abs() < 1e-12);
}

#[test]
fn coarse_hole_the_zero_poisson_copy_moves_more_and_both_follow_kirsch() {
    let opts = HoleOptions::quick();
    let dir = std::env::temp_dir().join(format!("bondlab-hole-{}", std::process::id()));
    let r = hole_test(&opts, Some(&dir)).unwrap();
    eprintln!("{}", r.summary());
    // The installed pre-stress is an exact equilibrium.
    assert!(r.initial_ratio < 1e-12, "initial ratio {}", r.initial_ratio);
    assert!(r.initial_max_displacement < 1e-12 * 50.0);
    assert!(r.converged, "not converged: {} steps", r.steps_excavated);
    let (c25, c0) = (&r.copies[0], &r.copies[1]);
    assert_eq!((c25.poisson, c0.poisson), (0.25, 0.0));
    assert!(c25.hole_blocks > 0 && c25.hole_blocks == c0.hole_blocks);
    // Crown opens (z tension), sides close (x compression).
    assert!(c25.u_top > 0.0 && c0.u_top > 0.0 && c25.u_side > 0.0 && c0.u_side > 0.0);
    // docs/protocols.md §4: the ν = 0 copy shows the larger vertical displacement near the hole; Kirsch
    // says ×1.2 at the wall.
    let ratio = c0.u_top / c25.u_top;
    let kr = c0.u_top_kirsch / c25.u_top_kirsch;
    eprintln!("u_top ratio ν=0 / ν=0.25: {ratio:.4} (Kirsch {kr:.4})");
    assert!(ratio > 1.05, "ratio {ratio}");
    assert!(
        (ratio / kr - 1.0).abs() < 0.10,
        "ratio {ratio} vs Kirsch {kr}"
    );
    for c in [c25, c0] {
        let q = c.u_top / c.u_top_kirsch;
        assert!(
            (q - 1.0).abs() < 0.35,
            "ν {}: u_top / Kirsch {q}",
            c.poisson
        );
    }
    for f in [
        "hole_profile.csv",
        "hole_uz_vertical.svg",
        "hole_ux_horizontal.svg",
        "hole.vtu",
        "hole_summary.md",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let vtu = std::fs::read_to_string(dir.join("hole.vtu")).unwrap();
    assert!(vtu.contains("Name=\"displacement\""));
    let _ = std::fs::remove_dir_all(&dir);
}
