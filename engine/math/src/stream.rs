//! Seeded random streams: an independent ChaCha8 stream for every
//! (seed, id, purpose), so adding a consumer of random numbers never shifts
//! another's draws.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::hashing::{StableHasher, hash_str};

/// Derives an independent ChaCha8 stream from (seed, id, purpose).
pub fn derive_stream(seed: u64, id: u64, purpose: &str) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    let purpose_hash = hash_str(purpose);
    for (lane, chunk) in key.chunks_mut(8).enumerate() {
        let word = StableHasher::new(seed)
            .write_u64(id)
            .write_u64(purpose_hash)
            .write_u64(lane as u64)
            .finish();
        chunk.copy_from_slice(&word.to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_independent() {
        let a: u64 = derive_stream(42, 3, "escape").random();
        let b: u64 = derive_stream(42, 3, "escape").random();
        let c: u64 = derive_stream(42, 4, "escape").random();
        let d: u64 = derive_stream(42, 3, "noise").random();
        let e: u64 = derive_stream(43, 3, "escape").random();
        assert_eq!(a, b);
        assert!(a != c && a != d && a != e);
    }
}
