//! Run ids and their seeds.

use pairdrag_core::rng::hash_words;

/// 64-bit FNV-1a over `bytes` (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The seed of run `id` in a campaign with seed `campaign_seed`:
/// `hash_words(&[campaign_seed, fnv1a64(id)])`.
pub fn run_seed(campaign_seed: u64, id: &str) -> u64 {
    hash_words(&[campaign_seed, fnv1a64(id.as_bytes())])
}
