//! Counter-based random numbers: every deviate is a pure function of a key such as
//! (seed, step, i, j, mode), so the noise does not depend on thread count or scheduling and a
//! restart needs only the step counter (docs/model.md §6.7). The key is mixed with the SplitMix64
//! finaliser (Steele, Lea & Flood 2014), whose output passes BigCrush when fed a counter.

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
    /// Uniform in [0, 1) with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal deviate by Box–Muller (the cosine branch; one deviate per two uniforms,
    /// so every deviate depends on its key alone).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]: ln is finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// One standard normal deviate for a key.
#[inline]
pub fn normal_for(words: &[u64]) -> f64 {
    SplitMix64::new(hash_words(words)).normal()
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
    fn uniform_is_in_unit_interval() {
        let mut r = SplitMix64::new(42);
        for _ in 0..10_000 {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
        }
    }
}
