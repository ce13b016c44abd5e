//! Shear (tangential) modes, docs/model.md §2.3, §5.1, §6.2: frame invariance, symmetry and
//! positivity of the 6N resistance, force and angular-momentum balance, the noise
//! covariance over all modes, and exact two-sphere numbers. Unequal radii are included
//! throughout: every statement holds for any pair of radii.

// dense-matrix loops read best with explicit indices
#![allow(clippy::needless_range_loop)]

mod common;

use pairdrag_core::config::ModelConfig;
use pairdrag_core::laws::PairLaw;
use pairdrag_core::lees_edwards::LeesEdwardsBox;
use pairdrag_core::neighbours::build_verlet_list;
use pairdrag_core::resistance::{BackgroundDrag, PairSet, Resistance};
use pairdrag_core::vec3::{add, cross, dot, sub, V3};

fn shear_law() -> PairLaw {
    PairLaw::from_model(&ModelConfig {
        shear_modes: true,
        ..ModelConfig::default()
    })
}

/// Pairs of the given spheres in a large box (no image crosses the boundary).
fn pairs_of(pos: &[V3], radii: &[f64], law: &PairLaw) -> PairSet {
    let b = LeesEdwardsBox::new([40.0; 3]);
    let list = build_verlet_list(&b, pos, 2.0 * 0.7 + law.cutoff + 0.1);
    let mut ps = PairSet::default();
    ps.update(&list, &b, pos, radii, law);
    ps
}

/// A compact random cluster of `n` spheres, radii 0.5 and 0.7 alternating, with gaps from
/// 0.001 to about 0.2 (inside the cutoff), centred in the box.
fn cluster(n: usize, seed: u64) -> (Vec<V3>, Vec<f64>) {
    let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let radii: Vec<f64> = (0..n).map(|k| if k % 2 == 0 { 0.5 } else { 0.7 }).collect();
    let mut pos: Vec<V3> = vec![[20.0; 3]];
    while pos.len() < n {
        let k = pos.len();
        // attach to a random earlier sphere at a random gap in a random direction
        let base = (next() * k as f64) as usize;
        let (ct, ph) = (2.0 * next() - 1.0, 2.0 * std::f64::consts::PI * next());
        let st = (1.0 - ct * ct).sqrt();
        let dir = [st * ph.cos(), st * ph.sin(), ct];
        let dist = radii[base] + radii[k] + 0.001 + 0.2 * next();
        let p = add(pos[base], dir.map(|c| c * dist));
        let clear = pos.iter().zip(&radii).all(|(q, &a)| {
            let d = sub(p, *q);
            dot(d, d).sqrt() > a + radii[k] + 0.001
        });
        if clear {
            pos.push(p);
        }
    }
    (pos, radii)
}

fn no_drag(radii: &[f64]) -> BackgroundDrag {
    BackgroundDrag::new(radii, 0.0, true)
}

/// The dense 6N×6N matrix of R, column by column.
fn dense(op: &Resistance, n: usize) -> Vec<Vec<f64>> {
    let dim = 6 * n;
    let mut m = vec![vec![0.0; dim]; dim];
    let mut e = vec![[0.0; 3]; 2 * n];
    let mut col = vec![[0.0; 3]; 2 * n];
    for c in 0..dim {
        e.iter_mut().for_each(|v| *v = [0.0; 3]);
        e[c / 3][c % 3] = 1.0;
        op.apply(&e, &mut col);
        for (row, m_row) in m.iter_mut().enumerate() {
            m_row[c] = col[row / 3][row % 3];
        }
    }
    m
}

/// Rigid translation U plus rotation Ω about c: u_k = U + Ω × (x_k − c), w_k = Ω.
fn rigid(pos: &[V3], u: V3, omega: V3, c: V3) -> Vec<V3> {
    let mut x: Vec<V3> = pos
        .iter()
        .map(|p| add(u, cross(omega, sub(*p, c))))
        .collect();
    x.extend(std::iter::repeat_n(omega, pos.len()));
    x
}

#[test]
fn rigid_body_motion_gives_no_force_and_no_torque_at_any_separation() {
    let law = shear_law();
    for (ai, aj) in [(0.5, 0.5), (0.5, 0.7), (0.7, 0.5)] {
        for h in [1e-5, 0.003, 0.019, 0.05, 0.2] {
            let r = ai + aj + h;
            let n = [0.48, -0.6, 0.64]; // unit
            let pos = vec![[20.0; 3], add([20.0; 3], n.map(|c| c * r))];
            let radii = [ai, aj];
            let ps = pairs_of(&pos, &radii, &law);
            assert_eq!(ps.pairs.len(), 1);
            assert!(ps.pairs[0].terms.alpha_t > 0.0);
            let drag = no_drag(&radii);
            let op = Resistance {
                pairs: &ps,
                drag: &drag,
            };
            let x = rigid(&pos, [0.3, -1.1, 0.7], [1.3, 0.4, -2.1], [3.0, -1.0, 7.0]);
            let mut y = vec![[0.0; 3]; 4];
            op.apply(&x, &mut y);
            let scale = ps.pairs[0].terms.alpha;
            for v in &y {
                for c in v {
                    assert!(c.abs() < 1e-12 * scale, "({ai}, {aj}) h = {h}: {y:?}");
                }
            }
        }
    }
}

#[test]
fn the_6n_resistance_is_symmetric_positive_semidefinite() {
    let law = shear_law();
    let (pos, radii) = cluster(8, 5);
    let ps = pairs_of(&pos, &radii, &law);
    assert!(ps.pairs.len() >= 7);
    let drag = no_drag(&radii);
    let op = Resistance {
        pairs: &ps,
        drag: &drag,
    };
    let m = dense(&op, pos.len());
    let dim = m.len();
    let big = m.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs()));
    for a in 0..dim {
        for b in 0..a {
            assert!(
                (m[a][b] - m[b][a]).abs() <= 1e-12 * big,
                "R[{a}][{b}] = {} vs {}",
                m[a][b],
                m[b][a]
            );
        }
    }
    // positive semi-definite: the smallest eigenvalue by Jacobi rotations is ≥ −1e-10·max
    let eig = jacobi_eigenvalues(m);
    let (min, max) = eig.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
        (lo.min(e), hi.max(e))
    });
    assert!(
        min > -1e-10 * max,
        "smallest eigenvalue {min}, largest {max}"
    );
    // at least the 6 rigid-body zero modes of the connected cluster (plus the free twist of
    // spheres with a single pair); the background drag makes R positive definite
    let zeros = eig.iter().filter(|e| e.abs() < 1e-9 * max).count();
    assert!(zeros >= 6, "{eig:?}");
    let drag = BackgroundDrag::new(&radii, 0.01, true);
    let op = Resistance {
        pairs: &ps,
        drag: &drag,
    };
    let eig = jacobi_eigenvalues(dense(&op, pos.len()));
    let min = eig.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    // the smallest drag coefficient is ζ_r = 0.01·8πη(0.5)³ = 0.01·4/3
    assert!(
        min > 0.9 * 0.01 * 4.0 / 3.0,
        "smallest eigenvalue with drag {min}"
    );
}

/// A 12×12 pair block (one pair alone) is PSD of rank 5 = squeeze + 2 sliding + 2 pumping:
/// its null space holds the 6 rigid motions and the relative twist about n.
#[test]
fn a_pair_block_has_rank_five() {
    let law = shear_law();
    let pos = vec![[20.0; 3], [20.3, 21.1, 19.6]];
    let radii = [0.5, 0.7];
    let ps = pairs_of(&pos, &radii, &law);
    let drag = no_drag(&radii);
    let op = Resistance {
        pairs: &ps,
        drag: &drag,
    };
    let eig = jacobi_eigenvalues(dense(&op, 2));
    let max = eig.iter().fold(0.0f64, |a, &b| a.max(b));
    assert!(eig.iter().all(|&e| e > -1e-12 * max), "{eig:?}");
    let positive = eig.iter().filter(|&&e| e > 1e-10 * max).count();
    assert_eq!(positive, 5, "{eig:?}");
}

/// Σ_k f_k = 0 and Σ_k (x_k × f_k + T_k) = 0 for R·x (no drag), the affine and spring
/// forcing, and the Brownian forcing: pair terms exchange no net force or angular momentum.
#[test]
fn forces_and_torques_balance() {
    let law = shear_law();
    let (pos, radii) = cluster(12, 9);
    let n = pos.len();
    let mut ps = pairs_of(&pos, &radii, &law);
    let drag = no_drag(&radii);
    let op = Resistance {
        pairs: &ps,
        drag: &drag,
    };
    let balance = |v: &[V3]| {
        let mut f = [0.0; 3];
        let mut l = [0.0; 3];
        for k in 0..n {
            f = add(f, v[k]);
            l = add(l, add(cross(pos[k], v[k]), v[n + k]));
        }
        (f, l)
    };
    let x: Vec<V3> = (0..2 * n)
        .map(|k| {
            let t = k as f64;
            [(0.7 * t).sin(), (1.3 * t).cos(), (0.4 * t + 1.0).sin()]
        })
        .collect();
    let mut y = vec![[0.0; 3]; 2 * n];
    op.apply(&x, &mut y);
    let mut forcing = vec![[0.0; 3]; 2 * n];
    ps.deterministic_forcing(1000.0, &mut forcing);
    let mut noise = vec![[0.0; 3]; 2 * n];
    ps.brownian_forcing_unit(7, 3, &drag, &mut noise);
    for (what, v, scale) in [
        ("R x", &y, 1e3),
        ("F_E + F_C", &forcing, 1e6),
        ("F_B", &noise, 1e3),
    ] {
        let (f, l) = balance(v);
        for c in f.iter().chain(&l) {
            assert!(c.abs() < 1e-9 * scale, "{what}: force {f:?}, torque {l:?}");
        }
    }
    // and the forcing is not trivially zero
    assert!(forcing[n..].iter().any(|t| dot(*t, *t) > 1.0));
}

/// ⟨F_B F_Bᵀ⟩ = 2kT R/Δt over all 6N components (squeeze, sliding, pumping, one-body
/// translational and rotational drag), docs/model.md §5.1.
#[test]
fn noise_covariance_over_all_modes_is_twice_the_resistance() {
    let law = shear_law();
    let (pos, radii) = cluster(6, 2);
    let n = pos.len();
    let mut ps = pairs_of(&pos, &radii, &law);
    let drag = BackgroundDrag::new(&radii, 0.01, true);
    let op = Resistance {
        pairs: &ps,
        drag: &drag,
    };
    let r = dense(&op, n);
    let mut f = vec![[0.0; 3]; 2 * n];
    let worst = common::worst_noise_covariance_deviation(&r, 40_000, |step| {
        ps.brownian_forcing_unit(41, step, &drag, &mut f); // Δt = 1
        f.iter().flatten().copied().collect()
    });
    // 36² correlated elements: a correct generator stays below ~5 sd
    assert!(worst < 5.5, "largest deviation {worst} sd");
}

/// Two equal spheres along x at gap h sliding past each other along y: s = (0, 2, 0), so
/// the force on 0 is α_t (0, 2, 0) and each torque is (r/2) α_t n × s = r α_t e_z, with
/// α_t = (2/3) ln(1/(2h)) − (2/3) ln(2) (cutoff shift at 0.25). Pumping alone: opposite
/// spins about z give q = (0, 0, 2), torque α_p q on 0, α_p = 0.1 ln(1/(2h)) − 0.1 ln 2.
#[test]
fn two_sphere_sliding_and_pumping_exact_numbers() {
    let law = shear_law();
    let h = 0.01;
    let r = 1.0 + h;
    let pos = vec![[20.0; 3], [20.0 + r, 20.0, 20.0]];
    let radii = [0.5, 0.5];
    let mut ps = pairs_of(&pos, &radii, &law);
    let at = 2.0 / 3.0 * (50f64.ln() - 2f64.ln());
    let ap = 0.1 * (50f64.ln() - 2f64.ln());
    let terms = ps.pairs[0].terms;
    // h = 0.01 comes out of coordinates near 20 with ~4e-15 round-off: α to ~1e-12
    assert!((terms.alpha_t - at).abs() < 1e-11, "{}", terms.alpha_t);
    assert!((terms.alpha_p - ap).abs() < 1e-11, "{}", terms.alpha_p);
    let drag = no_drag(&radii);
    let op = Resistance {
        pairs: &ps,
        drag: &drag,
    };
    let mut y = vec![[0.0; 3]; 4];
    op.apply(
        &[[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0; 3], [0.0; 3]],
        &mut y,
    );
    let want = [
        [0.0, 2.0 * at, 0.0],
        [0.0, -2.0 * at, 0.0],
        [0.0, 0.0, r * at],
        [0.0, 0.0, r * at],
    ];
    for (g, w) in y.iter().zip(&want) {
        for c in 0..3 {
            assert!((g[c] - w[c]).abs() < 1e-12 * (1.0 + w[c].abs()), "{y:?}");
        }
    }
    // spins +e_z and −e_z: sliding s = (r/2)(ω_0 + ω_1) × n = 0, pumping q = (0, 0, 2)
    op.apply(
        &[[0.0; 3], [0.0; 3], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]],
        &mut y,
    );
    assert!(y[0].iter().chain(&y[1]).all(|c| c.abs() < 1e-14), "{y:?}");
    assert!((y[2][2] - 2.0 * ap).abs() < 1e-12 && (y[3][2] + 2.0 * ap).abs() < 1e-12);
    // affine forcing of a pair along x: the flow u∞ = γ̇ y e_x slides it (E∞n = (0, γ̇/2, 0)),
    // F_E,0 = α_t r (0, γ̇/2, 0), and each torque is (r²/2) α_t n × E∞n = (r²/2) α_t (0, 0, γ̇/2)
    let rate = 10.0;
    let mut f = vec![[0.0; 3]; 4];
    ps.forcing(rate, false, &mut f);
    assert!((f[0][1] - at * r * rate / 2.0).abs() < 1e-12, "{f:?}");
    assert!((f[1][1] + at * r * rate / 2.0).abs() < 1e-12);
    assert!((f[2][2] - r * r / 2.0 * at * rate / 2.0).abs() < 1e-12);
    assert!((f[3][2] - r * r / 2.0 * at * rate / 2.0).abs() < 1e-12);
}

/// Unequal radii: swapping the labels of the two spheres permutes the forces and torques
/// and changes nothing else (docs/model.md §2.3 with the lever arms l_i = f_i r, f_i + f_j = 1).
#[test]
fn unequal_pairs_are_symmetric_under_swapping_the_particles() {
    let law = shear_law();
    let a = [20.0, 20.0, 20.0];
    let b = [20.6, 20.9, 19.7];
    let ps = pairs_of(&[a, b], &[0.5, 0.7], &law);
    let sw = pairs_of(&[b, a], &[0.7, 0.5], &law);
    let (p, q) = (ps.pairs[0], sw.pairs[0]);
    // the pair terms and lever arms are the same bits either way round
    assert_eq!(p.terms, q.terms);
    assert_eq!((p.lever_i, p.lever_j), (q.lever_j, q.lever_i));
    // Jeffrey–Onishi split: f_i = a_i(4a_i + a_j)/(2(2(a_i² + a_j²) + a_i a_j)) = 1.35/3.66
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * a.abs().max(1.0);
    assert!(close(p.lever_i / p.r, 1.35 / 3.66), "{}", p.lever_i / p.r);
    assert!(close(p.lever_i + p.lever_j, p.r));
    let drag = no_drag(&[0.5, 0.7]);
    let x = [
        [0.1, -0.4, 0.3],
        [-0.7, 0.2, 0.5],
        [1.0, 0.3, -0.2],
        [0.0, -0.6, 0.9],
    ];
    let xs = [x[1], x[0], x[3], x[2]];
    let (mut y, mut ys) = (vec![[0.0; 3]; 4], vec![[0.0; 3]; 4]);
    Resistance {
        pairs: &ps,
        drag: &drag,
    }
    .apply(&x, &mut y);
    Resistance {
        pairs: &sw,
        drag: &drag,
    }
    .apply(&xs, &mut ys);
    for (k, ks) in [(0, 1), (1, 0), (2, 3), (3, 2)] {
        for c in 0..3 {
            assert!((y[k][c] - ys[ks][c]).abs() < 1e-12, "{y:?} vs {ys:?}");
        }
    }
    // equal and opposite forces
    for c in 0..3 {
        assert!((y[0][c] + y[1][c]).abs() < 1e-12);
    }
}

/// Eigenvalues of a symmetric matrix by cyclic Jacobi rotations (small test matrices only).
fn jacobi_eigenvalues(mut a: Vec<Vec<f64>>) -> Vec<f64> {
    let n = a.len();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let diag: f64 = (0..n).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-30 * diag {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
            }
        }
    }
    (0..n).map(|i| a[i][i]).collect()
}
