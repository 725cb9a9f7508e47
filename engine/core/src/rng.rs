//! Seeded randomness. Every random draw in a run comes from a ChaCha stream
//! derived from (scenario seed, stable entity id, purpose), so adding a
//! behaviour that draws numbers never shifts another behaviour's numbers, and
//! neither spawn order nor thread count can change a draw.

use bevy_ecs::prelude::*;
pub use rand_chacha::ChaCha8Rng;
pub use swarmsim_math::stream::derive_stream;

/// The run's master seed.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimSeed(pub u64);

impl SimSeed {
    /// The stream for `purpose` of the entity with stable id `id`.
    pub fn stream(&self, id: u64, purpose: &str) -> ChaCha8Rng {
        derive_stream(self.0, id, purpose)
    }
}

/// A per-entity random stream, for behaviours that need noise or random choices.
#[derive(Component, Clone, Debug)]
pub struct EntityRng(pub ChaCha8Rng);
