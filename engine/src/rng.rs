//! Seeded randomness. Every random draw in a run comes from a ChaCha stream
//! derived from (scenario seed, stable entity id, purpose), so adding a
//! behaviour that draws numbers never shifts another behaviour's numbers, and
//! neither spawn order nor thread count can change a draw.

use bevy_ecs::prelude::*;
use rand::SeedableRng;
pub use rand_chacha::ChaCha8Rng;

use crate::hashing::{StableHasher, hash_str};

/// The run's master seed.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimSeed(pub u64);

impl SimSeed {
    /// The stream for `purpose` of the entity with stable id `id`.
    pub fn stream(&self, id: u64, purpose: &str) -> ChaCha8Rng {
        derive_stream(self.0, id, purpose)
    }
}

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

/// A per-entity random stream, for behaviours that need noise or random choices.
#[derive(Component, Clone, Debug)]
pub struct EntityRng(pub ChaCha8Rng);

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
