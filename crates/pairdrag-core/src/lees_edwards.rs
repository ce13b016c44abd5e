//! Lees–Edwards sheared periodic box (docs/model.md §6.5). Flow x, gradient y, vorticity z.
//! The image lattice is a₁ = (Lx,0,0), a₂ = (Δx, Ly, 0), a₃ = (0,0,Lz), with the offset
//! Δx(t) = (γ̇ Ly t) mod Lx.

/// Round to nearest by the 1.5·2⁵² trick (exact for |x| < 2⁵¹); `f64::round` is a library
/// call on baseline x86-64 and dominated the pair loops.
#[inline]
pub fn round_nearest(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵²
    (x + MAGIC) - MAGIC
}

/// The box and its current image offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeesEdwardsBox {
    pub lengths: [f64; 3],
    /// Δx ∈ [0, Lx): x shift of the image above (y + Ly).
    pub offset: f64,
}

impl LeesEdwardsBox {
    pub fn new(lengths: [f64; 3]) -> Self {
        LeesEdwardsBox {
            lengths,
            offset: 0.0,
        }
    }

    pub fn volume(&self) -> f64 {
        self.lengths[0] * self.lengths[1] * self.lengths[2]
    }

    /// The offset after total strain γ: Δx = (γ Ly) mod Lx.
    pub fn offset_for_strain(&self, strain: f64) -> f64 {
        (strain * self.lengths[1]).rem_euclid(self.lengths[0])
    }

    /// The box whose offset was Δx₀ = `initial_offset` at strain 0 (a run started from
    /// another run's frame), at strain γ: Δx = (Δx₀ + γ Ly) mod Lx. Δx₀ = 0 gives
    /// [`LeesEdwardsBox::with_strain`] bit for bit (0 + x = x).
    pub fn sheared_from(lengths: [f64; 3], initial_offset: f64, strain: f64) -> Self {
        LeesEdwardsBox {
            lengths,
            offset: (initial_offset + strain * lengths[1]).rem_euclid(lengths[0]),
        }
    }

    pub fn with_strain(&self, strain: f64) -> Self {
        LeesEdwardsBox {
            lengths: self.lengths,
            offset: self.offset_for_strain(strain),
        }
    }

    /// Minimum-image separation d = r_j − r_i: shift across y first (carrying the x offset),
    /// then wrap x and z. Valid when the interaction range is below half of every length.
    #[inline]
    pub fn minimum_image(&self, mut d: [f64; 3]) -> [f64; 3] {
        let [lx, ly, lz] = self.lengths;
        if d[1] > 0.5 * ly {
            d[1] -= ly;
            d[0] -= self.offset;
        } else if d[1] < -0.5 * ly {
            d[1] += ly;
            d[0] += self.offset;
        }
        d[0] -= lx * round_nearest(d[0] / lx);
        d[2] -= lz * round_nearest(d[2] / lz);
        d
    }

    /// Wraps a position into [0, L): crossing y = Ly moves x back by Δx (and the reverse at
    /// y = 0), so the particle lands on its own image. The non-affine velocity is unchanged.
    #[inline]
    pub fn wrap(&self, mut p: [f64; 3]) -> [f64; 3] {
        let [lx, ly, lz] = self.lengths;
        let ky = (p[1] / ly).floor();
        if ky != 0.0 {
            p[1] -= ky * ly;
            p[0] -= ky * self.offset;
        }
        p[0] = p[0].rem_euclid(lx);
        p[1] = p[1].rem_euclid(ly);
        p[2] = p[2].rem_euclid(lz);
        // rem_euclid can return L itself for tiny negative inputs
        for (c, l) in p.iter_mut().zip(self.lengths) {
            if *c >= l {
                *c -= l;
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn minimum_image_without_shear_is_periodic() {
        let b = LeesEdwardsBox::new([10.0, 10.0, 10.0]);
        assert!(close(b.minimum_image([9.0, 0.5, -9.5]), [-1.0, 0.5, 0.5]));
    }

    #[test]
    fn minimum_image_across_the_sheared_boundary() {
        // offset 3: the image above y = Ly is shifted by +3 in x.
        let b = LeesEdwardsBox {
            lengths: [10.0, 10.0, 10.0],
            offset: 3.0,
        };
        // j near the top (y = 9.5), i near the bottom (y = 0.5): j's image below sits at
        // y = -0.5 and x = x_j - 3.
        let ri = [5.0, 0.5, 5.0];
        let rj = [8.2, 9.5, 5.0];
        let d = b.minimum_image([rj[0] - ri[0], rj[1] - ri[1], rj[2] - ri[2]]);
        assert!(close(d, [0.2, -1.0, 0.0]), "{d:?}");
        // and the reverse pair gives the opposite vector
        let d2 = b.minimum_image([ri[0] - rj[0], ri[1] - rj[1], ri[2] - rj[2]]);
        assert!(close(d2, [-0.2, 1.0, 0.0]), "{d2:?}");
        // an x wrap after the shift: offset 8 moves the image by a further box length
        let b8 = LeesEdwardsBox {
            lengths: [10.0, 10.0, 10.0],
            offset: 8.0,
        };
        let d3 = b8.minimum_image([0.5 - 9.7, 9.5 - 0.5, 0.0]);
        // dy = 9 > 5: dy = -1, dx = -9.2 - 8 = -17.2 -> wrap -> 2.8
        assert!(close(d3, [2.8, -1.0, 0.0]), "{d3:?}");
    }

    #[test]
    fn wrap_carries_the_offset() {
        let b = LeesEdwardsBox {
            lengths: [10.0, 10.0, 10.0],
            offset: 3.0,
        };
        // leaving through the top at x = 4: re-enter at the bottom with x = 4 - 3 = 1
        assert!(close(b.wrap([4.0, 10.5, 5.0]), [1.0, 0.5, 5.0]));
        // leaving through the bottom at x = 9: re-enter at the top with x = 9 + 3 - 10 = 2
        assert!(close(b.wrap([9.0, -0.5, 5.0]), [2.0, 9.5, 5.0]));
        // the wrapped point and the original are images: zero minimum-image distance
        let p = [4.0, 10.5, 5.0];
        let w = b.wrap(p);
        let d = b.minimum_image([w[0] - p[0], w[1] - p[1], w[2] - p[2]]);
        assert!(close(d, [0.0, 0.0, 0.0]));
    }

    #[test]
    fn offset_is_strain_times_ly_mod_lx() {
        let b = LeesEdwardsBox::new([8.0, 5.0, 5.0]);
        assert!((b.offset_for_strain(1.0) - 5.0).abs() < 1e-12);
        assert!((b.offset_for_strain(2.0) - 2.0).abs() < 1e-12);
    }

    /// A run started from a frame of offset Δx₀ continues it: Δx₀ + γ Ly mod Lx, and with
    /// Δx₀ = 0 the offset of a run from rest bit for bit.
    #[test]
    fn the_offset_continues_from_the_start_frame() {
        let l = [8.0, 5.0, 5.0];
        assert_eq!(LeesEdwardsBox::sheared_from(l, 3.0, 1.0).offset, 0.0);
        assert_eq!(LeesEdwardsBox::sheared_from(l, 3.0, 0.5).offset, 5.5);
        assert_eq!(LeesEdwardsBox::sheared_from(l, 7.5, 0.0).offset, 7.5);
        for g in [0.0, 0.1, 1.0 / 3.0, 17.77, 1e3 + 0.01] {
            assert_eq!(
                LeesEdwardsBox::sheared_from(l, 0.0, g).offset.to_bits(),
                LeesEdwardsBox::new(l).with_strain(g).offset.to_bits()
            );
        }
    }
}
