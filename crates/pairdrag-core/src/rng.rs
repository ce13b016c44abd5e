//! Counter-based random numbers: every deviate is a pure function of a key such as
//! (seed, step, i, j, mode), so the noise does not depend on thread count or scheduling and a
//! restart needs only the step counter (docs/model.md §6.7). The key is mixed with the SplitMix64
//! finaliser (Steele, Lea & Flood 2014), whose output passes BigCrush when fed a counter; the
//! stream it seeds is a `rand` generator (`rand_core::TryRng`, hence `Rng`), so the deviates
//! come from `rand`'s and `rand_distr`'s samplers: uniforms from `StandardUniform` (53 bits),
//! normals from `rand_distr::StandardNormal` (the ziggurat method, exact; it draws one word
//! mostly and a few more in its rare tail and wedge cases, all from the key's own stream).

use std::convert::Infallible;

use rand::distr::StandardUniform;
use rand::RngExt;
use rand_distr::StandardNormal;

/// SplitMix64 finaliser: a bijective avalanche mix of a 64-bit word.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hashes a sequence of words into one 64-bit key (order matters).
#[inline]
pub fn hash_words(words: &[u64]) -> u64 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for &w in words {
        h = mix64(h ^ mix64(w.wrapping_add(0x9e37_79b9_7f4a_7c15)));
    }
    h
}

/// A SplitMix64 stream: state advanced by the golden-ratio increment, output mixed.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(key: u64) -> Self {
        SplitMix64 { state: key }
    }
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.state)
    }
    /// Uniform in [0, 1): `rand`'s `StandardUniform`, (word >> 11)·2⁻⁵³.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        self.sample(StandardUniform)
    }
    /// Standard normal deviate: `rand_distr`'s ziggurat.
    #[inline]
    pub fn normal(&mut self) -> f64 {
        self.sample(StandardNormal)
    }
}

impl rand::TryRng for SplitMix64 {
    type Error = Infallible;

    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        // the high half: SplitMix64's best bits
        Ok((self.next_u64() >> 32) as u32)
    }
    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.next_u64())
    }
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        rand::rand_core::utils::fill_bytes_via_next_word(dst, || self.try_next_u64())
    }
}

/// One standard normal deviate for a key.
#[inline]
pub fn normal_for(words: &[u64]) -> f64 {
    SplitMix64::new(hash_words(words)).normal()
}

/// The Box–Muller deviate of a key (the cosine branch, two uniforms), the generator before
/// 2026-12-24: kept for `benches/noise.rs`, which times it against the ziggurat.
#[inline]
pub fn box_muller_for(words: &[u64]) -> f64 {
    let mut g = SplitMix64::new(hash_words(words));
    let u1 = 1.0 - g.uniform(); // (0, 1]: ln is finite
    let u2 = g.uniform();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deviates_are_pure_functions_of_the_key() {
        assert_eq!(normal_for(&[1, 2, 3, 4]), normal_for(&[1, 2, 3, 4]));
        assert_ne!(normal_for(&[1, 2, 3, 4]), normal_for(&[1, 2, 4, 3]));
    }

    #[test]
    fn normal_moments() {
        let n = 200_000u64;
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        for k in 0..n {
            let x = normal_for(&[7, k]);
            s1 += x;
            s2 += x * x;
            s4 += x * x * x * x;
        }
        let nf = n as f64;
        // standard errors: mean 1/sqrt(n) = 0.0022, var sqrt(2/n) = 0.0032, kurtosis ~ 0.02
        assert!((s1 / nf).abs() < 0.01, "mean {}", s1 / nf);
        assert!((s2 / nf - 1.0).abs() < 0.015, "var {}", s2 / nf);
        assert!((s4 / nf - 3.0).abs() < 0.1, "4th moment {}", s4 / nf);
    }

    #[test]
    fn uniforms_are_the_53_high_bits_of_the_stream() {
        // rand's StandardUniform is the formula the packings were drawn with: same packings
        let mut a = SplitMix64::new(42);
        let mut b = SplitMix64::new(42);
        for _ in 0..10_000 {
            let expected = (b.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
            assert_eq!(a.uniform().to_bits(), expected.to_bits());
        }
    }

    #[test]
    fn normal_tails_match_the_gaussian() {
        // P(|x| > 2) = 0.045500, P(|x| > 3) = 0.0026998: the ziggurat's tail and wedge cases
        let n = 400_000u64;
        let (mut over2, mut over3) = (0u64, 0u64);
        for k in 0..n {
            let x = normal_for(&[11, k]).abs();
            over2 += u64::from(x > 2.0);
            over3 += u64::from(x > 3.0);
        }
        let (p2, p3) = (over2 as f64 / n as f64, over3 as f64 / n as f64);
        // 4 binomial standard errors: 0.00132 and 0.00033
        assert!((p2 - 0.045500).abs() < 0.00132, "P(|x|>2) = {p2}");
        assert!((p3 - 0.0026998).abs() < 0.00033, "P(|x|>3) = {p3}");
    }

    #[test]
    fn uniform_is_in_unit_interval() {
        let mut r = SplitMix64::new(42);
        for _ in 0..10_000 {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
        }
    }
}
