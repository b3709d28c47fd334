//! The Poisson correction against its closed form, and a lattice patch test.
//!
//! * Poisson force: for random symmetric block stresses σ₁, σ₂ and random normals, a bonded
//!   contact with no motion returns exactly `ν·((tr σ̄)·I − σ̄)·n·A` (σ̄ the mean) in the contact
//!   frame; normal part only with `sn_non_diag = 0`; nothing once broken or with
//!   assign-stiffness. Tolerance 1e-12 × ν·A·max|σ̄| (a handful of products and one rotation).
//! * Patch test: a 3×3×3 cube of unit cubic blocks, every face contact bonded with
//!   compute-stiffness E (h = centroid distance = 1, A = 1), blocks displaced by `u = ε·x_c`
//!   with zero rotations. With ν = 0 every contact traction is `E·ε·n` to round-off
//!   (1e-12 × E·|ε|), every block is in force and moment equilibrium (the interior block on its
//!   own, boundary blocks with the surface tractions `E·ε·n_out`), and the Love–Weber stress of
//!   the interior block is `E·ε`. With ν = 0.25 and the block stresses fed back as the target
//!   σ, the strain `ε = ((1+ν)σ − ν·tr σ·I)/E` gives the traction `σ·n` exactly: the correction
//!   reproduces isotropic Hooke's law.

mod sn_util;

use contact_api::{ContactFrame, ContactGeometry, ContactModel, GapInterval, Method, StepInput};
use models::{PoissonInput, SpringNetwork, SpringNetworkState};
use nalgebra::{Matrix3, Vector3};
use sn_util::*;

fn sym(rng: &mut Rng, scale: f64) -> Matrix3<f64> {
    let mut m = Matrix3::zeros();
    for i in 0..3 {
        for j in i..3 {
            let x = rng.sym() * scale;
            m[(i, j)] = x;
            m[(j, i)] = x;
        }
    }
    m
}

fn bonded(emod: f64, nu: f64, geometry: &ContactGeometry) -> (SpringNetwork, SpringNetworkState) {
    let mut m = SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let mut s = SpringNetworkState::default();
    m.apply_method(
        &mut s,
        geometry,
        &Method::ComputeStiffness { emod, poisson: nu },
    )
    .unwrap();
    m.apply_method(
        &mut s,
        geometry,
        &Method::Bond {
            gap: GapInterval::default(),
        },
    )
    .unwrap();
    m.validate().unwrap();
    (m, s)
}

#[test]
fn poisson_force_matches_the_fictitious_traction() {
    let mut rng = Rng(0x5eed_1234);
    let mut worst = 0.0f64;
    for case in 0..500 {
        let n = Vector3::new(rng.sym(), rng.sym(), rng.sym());
        if n.norm() < 1e-3 {
            continue;
        }
        let frame = ContactFrame::from_normal(n);
        let (s1, s2) = (sym(&mut rng, 1e7), sym(&mut rng, 1e7));
        let nu = 0.45 * rng.next();
        let area = 0.01 + rng.next();
        let g = ContactGeometry::faces(area, 0.3);
        let (mut m, mut st) = bonded(80e9, nu, &g);
        let ctx = PoissonInput::from_global(&frame, &s1, &s2);
        let mean = (s1 + s2) * 0.5;
        let nn = frame.normal;
        let want_global = (Matrix3::identity() * mean.trace() - mean) * nn * (nu * area);
        let want = frame.to_local(&want_global);
        let scale = nu * area * mean.abs().max();
        let input = StepInput::new(g, Vector3::zeros(), Vector3::zeros(), 1e-6);
        let r = m.step(&mut st, &input, &ctx);
        let err = (r.force - want).norm();
        worst = worst.max(err / scale);
        assert!(err <= 1e-12 * scale, "case {case}: {} vs {want}", r.force);
        assert_eq!(st.pois_force, r.force);
        // Normal part equals ν·A·(σ̄_t1t1 + σ̄_t2t2), shear part −ν·A·(σ̄_nt1, σ̄_nt2).
        let loc = frame.matrix() * mean * frame.matrix().transpose();
        assert!((r.force.x - nu * area * (loc[(1, 1)] + loc[(2, 2)])).abs() <= 1e-12 * scale);
        assert!((r.force.y + nu * area * loc[(0, 1)]).abs() <= 1e-12 * scale);
        // Normal-only mode.
        m.non_diag = false;
        let r = m.step(&mut st, &input, &ctx);
        assert!((r.force.x - want.x).abs() <= 1e-12 * scale);
        assert_eq!((r.force.y, r.force.z), (0.0, 0.0));
    }
    println!("Poisson force: max relative deviation {worst:e}");
}

#[test]
fn poisson_force_is_off_without_a_bond_and_with_assign_stiffness() {
    let g = ContactGeometry::faces(1.0, 1.0);
    let ctx = PoissonInput::local(Matrix3::from_diagonal(&Vector3::new(-1e6, -2e6, -3e6)));
    let (m, mut st) = bonded(1e9, 0.25, &g);
    let input = StepInput::new(g, Vector3::zeros(), Vector3::zeros(), 1e-6);
    let r = m.step(&mut st, &input, &ctx);
    assert!((r.force.x - 0.25 * (-5e6)).abs() < 1e-6);
    // Unbond: the new surface has no Poisson force.
    let mut m2 = m.clone();
    m2.apply_method(
        &mut st,
        &g,
        &Method::Unbond {
            gap: GapInterval::default(),
        },
    )
    .unwrap();
    let r = m2.step(&mut st, &input, &ctx);
    assert_eq!(r.force, Vector3::zeros());
    // Assign-stiffness: sn_pois = 0.
    let mut m3 = m.clone();
    let mut st3 = SpringNetworkState::default();
    m3.apply_method(
        &mut st3,
        &g,
        &Method::AssignStiffness {
            kn: 1e9,
            kratio: 1.0,
        },
    )
    .unwrap();
    m3.apply_method(
        &mut st3,
        &g,
        &Method::Bond {
            gap: GapInterval::default(),
        },
    )
    .unwrap();
    assert_eq!(m3.pois, 0.0);
    let r = m3.step(&mut st3, &input, &ctx);
    assert_eq!(r.force, Vector3::zeros());
}

/// A cube of n×n×n unit blocks: centroids and face contacts `(b1, b2, axis)`.
/// `(block 1, block 2, axis)` of a face contact.
type Face = (usize, usize, usize);

fn cube(n: usize) -> (Vec<Vector3<f64>>, Vec<Face>) {
    let idx = |i: usize, j: usize, k: usize| (i * n + j) * n + k;
    let mut c = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                c.push(Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5));
            }
        }
    }
    let mut contacts = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let ijk = [i, j, k];
                for axis in 0..3 {
                    if ijk[axis] + 1 < n {
                        let mut o = ijk;
                        o[axis] += 1;
                        contacts.push((idx(i, j, k), idx(o[0], o[1], o[2]), axis));
                    }
                }
            }
        }
    }
    (c, contacts)
}

/// Runs the patch test; returns (max traction error / (E|ε|), max imbalance / (E|ε|)).
fn patch(nu: f64, eps: Matrix3<f64>, target: Matrix3<f64>, seed: u64) -> (f64, f64) {
    let emod = 80e9;
    let n = 3;
    let (centroids, contacts) = cube(n);
    let mut rng = Rng(seed);
    let mut force = vec![Vector3::zeros(); centroids.len()];
    let mut moment = vec![Vector3::zeros(); centroids.len()];
    let mut stress = vec![Matrix3::zeros(); centroids.len()];
    let scale = emod * eps.abs().max().max(target.abs().max() / emod);
    let mut worst_t = 0.0f64;
    for &(b1, b2, axis) in &contacts {
        let mut normal = Vector3::zeros();
        normal[axis] = 1.0;
        // An arbitrary shear axis: the law must not care.
        let hint = Vector3::new(rng.sym(), rng.sym(), rng.sym());
        let frame = ContactFrame::from_normal_and_t1(normal, hint);
        let xc = (centroids[b1] + centroids[b2]) * 0.5;
        let h = (centroids[b2] - centroids[b1]).dot(&normal);
        let g = ContactGeometry::faces(1.0, h);
        let (m, mut st) = bonded(emod, nu, &g);
        // u = ε·x at the centroids, zero rotation: du at xc = ε·(x2 − x1).
        let du_global = eps * (centroids[b2] - centroids[b1]);
        let du = frame.to_local(&du_global);
        let ctx = PoissonInput::from_global(&frame, &target, &target);
        let input = StepInput::new(g.with_gap(du.x), du, Vector3::zeros(), 1e-6);
        let r = m.step(&mut st, &input, &ctx);
        let want = frame.to_local(&((if nu == 0.0 { eps * emod } else { target }) * normal));
        worst_t = worst_t.max((r.force - want).norm() / scale);
        assert_eq!(r.moment, Vector3::zeros());
        let f = frame.to_global(&r.force);
        for (b, sign) in [(b1, 1.0), (b2, -1.0)] {
            force[b] += f * sign;
            moment[b] += (xc - centroids[b]).cross(&(f * sign));
            stress[b] += (xc - centroids[b]) * (f * sign).transpose();
        }
    }
    // Surface tractions σ·n_out on the exterior faces.
    let sigma = if nu == 0.0 { eps * emod } else { target };
    for (b, c) in centroids.iter().enumerate() {
        for axis in 0..3 {
            for side in [-1.0, 1.0] {
                let mut n_out = Vector3::zeros();
                n_out[axis] = side;
                let xf = c + n_out * 0.5;
                if xf[axis] < 1e-9 || xf[axis] > n as f64 - 1e-9 {
                    let t = sigma * n_out;
                    force[b] += t;
                    moment[b] += (xf - c).cross(&t);
                    stress[b] += (xf - c) * t.transpose();
                }
            }
        }
    }
    let mut worst_eq = 0.0f64;
    for b in 0..centroids.len() {
        worst_eq = worst_eq
            .max(force[b].norm() / scale)
            .max(moment[b].norm() / scale);
        // Love–Weber block stress (V = 1), symmetrised: equals σ for every block.
        let sb = (stress[b] + stress[b].transpose()) * 0.5;
        assert!(
            (sb - sigma).abs().max() <= 1e-12 * scale,
            "block {b}: {sb} vs {sigma}"
        );
    }
    assert!(worst_t <= 1e-12, "traction error {worst_t:e}");
    assert!(worst_eq <= 1e-12, "imbalance {worst_eq:e}");
    (worst_t, worst_eq)
}

#[test]
fn patch_test_reproduces_uniform_strain_exactly_with_nu_zero() {
    let mut rng = Rng(42);
    for case in 0..20 {
        let eps = sym(&mut rng, 1e-4);
        let (t, e) = patch(0.0, eps, Matrix3::zeros(), 1000 + case);
        if case == 0 {
            println!("patch ν = 0: traction error {t:e}, imbalance {e:e} (relative to E|ε|)");
        }
    }
}

#[test]
fn poisson_correction_reproduces_isotropic_hooke() {
    let (emod, nu) = (80e9, 0.25);
    let mut rng = Rng(7);
    for case in 0..20 {
        let sigma = sym(&mut rng, 1e7);
        let eps = (sigma * (1.0 + nu) - Matrix3::identity() * (nu * sigma.trace())) / emod;
        let (t, e) = patch(nu, eps, sigma, 2000 + case);
        if case == 0 {
            println!("patch ν = 0.25: traction error {t:e}, imbalance {e:e}");
        }
    }
}
