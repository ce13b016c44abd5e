//! Symmetric 3×3 tensors and their eigen-decomposition (stress, fabric and gyration tensors).

use nalgebra::{Matrix3, SymmetricEigen};

/// A symmetric 3×3 tensor stored as its six independent components, in the order
/// (xx, yy, zz, xy, xz, yz) used by `stress.parquet`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sym3(pub [f64; 6]);

impl Sym3 {
    /// s · a bᵀ, symmetrised: ½ s (a bᵀ + b aᵀ).
    pub fn dyad(s: f64, a: [f64; 3], b: [f64; 3]) -> Sym3 {
        Sym3([
            s * a[0] * b[0],
            s * a[1] * b[1],
            s * a[2] * b[2],
            0.5 * s * (a[0] * b[1] + a[1] * b[0]),
            0.5 * s * (a[0] * b[2] + a[2] * b[0]),
            0.5 * s * (a[1] * b[2] + a[2] * b[1]),
        ])
    }

    pub fn add_assign(&mut self, o: &Sym3) {
        for (a, b) in self.0.iter_mut().zip(o.0) {
            *a += b;
        }
    }

    pub fn scaled(&self, s: f64) -> Sym3 {
        Sym3(self.0.map(|c| s * c))
    }

    pub fn xx(&self) -> f64 {
        self.0[0]
    }
    pub fn yy(&self) -> f64 {
        self.0[1]
    }
    pub fn zz(&self) -> f64 {
        self.0[2]
    }
    pub fn xy(&self) -> f64 {
        self.0[3]
    }

    pub fn trace(&self) -> f64 {
        self.0[0] + self.0[1] + self.0[2]
    }

    fn matrix(&self) -> Matrix3<f64> {
        let [xx, yy, zz, xy, xz, yz] = self.0;
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
    }

    /// Eigenvalues in descending order with their unit eigenvectors (columns paired by index).
    pub fn eigen(&self) -> ([f64; 3], [[f64; 3]; 3]) {
        let e = SymmetricEigen::new(self.matrix());
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
        let values = order.map(|k| e.eigenvalues[k]);
        let vectors = order.map(|k| {
            let v = e.eigenvectors.column(k);
            [v[0], v[1], v[2]]
        });
        (values, vectors)
    }

    /// Eigenvalues λ₁ ≥ λ₂ ≥ λ₃.
    pub fn eigenvalues(&self) -> [f64; 3] {
        self.eigen().0
    }

    /// Eigenvector of the largest eigenvalue, with the sign chosen so that y > 0 (x > 0 when
    /// y = 0), the convention of the paper's Table 1 (docs/model.md §7.4).
    pub fn principal_axis(&self) -> [f64; 3] {
        let (_, vectors) = self.eigen();
        let v = vectors[0];
        let flip = v[1] < 0.0 || (v[1] == 0.0 && v[0] < 0.0);
        if flip {
            v.map(|c| -c)
        } else {
            v
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_of_a_simple_shear_tensor() {
        // [[0, 1, 0], [1, 0, 0], [0, 0, 2]]: eigenvalues 2, 1, −1; the λ = 1 axis is (1, 1)/√2.
        let t = Sym3([0.0, 0.0, 2.0, 1.0, 0.0, 0.0]);
        let (values, vectors) = t.eigen();
        for (v, expect) in values.iter().zip([2.0, 1.0, -1.0]) {
            assert!((v - expect).abs() < 1e-12, "{values:?}");
        }
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((vectors[1][0].abs() - h).abs() < 1e-12);
        assert!((vectors[1][1].abs() - h).abs() < 1e-12);
        assert!(vectors[0][2].abs() > 1.0 - 1e-12);
    }

    #[test]
    fn principal_axis_has_positive_y() {
        // Fabric of one bond along the compression axis (−1, 1)/√2 given as (1, −1)/√2.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let f = Sym3::dyad(1.0, [h, -h, 0.0], [h, -h, 0.0]);
        let axis = f.principal_axis();
        assert!(
            (axis[0] + h).abs() < 1e-12 && (axis[1] - h).abs() < 1e-12,
            "{axis:?}"
        );
    }

    #[test]
    fn dyad_is_symmetrised() {
        let t = Sym3::dyad(2.0, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert_eq!(t.0, [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        assert_eq!(t.trace(), 0.0);
    }
}
