//! A small stable 64-bit hash for state fingerprints and seed derivation.
//!
//! `std`'s hashers are not guaranteed stable across releases, and a recording
//! must hash the same on every build, so the mixing function is written out:
//! a multiply-rotate per word and the SplitMix64 finaliser at the end, fast
//! enough to hash every robot every step.

/// SplitMix64's finaliser: a bijective avalanche on 64 bits.
pub const fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Incremental hasher over 64-bit words.
#[derive(Clone, Copy, Debug)]
pub struct StableHasher(u64);

impl StableHasher {
    /// A hasher started from `seed`.
    pub const fn new(seed: u64) -> Self {
        Self(mix64(seed ^ 0x9e37_79b9_7f4a_7c15))
    }

    /// One multiply and rotate per word (the avalanche happens once, in `finish`).
    pub fn write_u64(&mut self, word: u64) -> &mut Self {
        self.0 = (self.0 ^ word).wrapping_mul(0x9e37_79b9_7f4a_7c15).rotate_left(29);
        self
    }

    /// Hashes the exact bit pattern, so any change in the last bit shows.
    pub fn write_f64(&mut self, value: f64) -> &mut Self {
        self.write_u64(value.to_bits())
    }

    /// Hashes bytes as little-endian 8-byte words (the last one zero-padded), then their count.
    pub fn write_bytes(&mut self, bytes: &[u8]) -> &mut Self {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
        self.write_u64(bytes.len() as u64)
    }

    /// The hash of everything written so far (writing may go on after).
    pub fn finish(&self) -> u64 {
        mix64(self.0)
    }
}

/// Hash of a string, for naming random-stream purposes.
pub fn hash_str(s: &str) -> u64 {
    StableHasher::new(0).write_bytes(s.as_bytes()).finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_is_pinned() {
        // Pinned so an accidental change to the mixing (which would break every
        // stored recording's hashes) fails here first.
        // The value was computed independently (a Python transcription of the same mixing).
        assert_eq!(StableHasher::new(1).write_u64(2).finish(), 0x5da0_c650_36ff_167a);
    }

    #[test]
    fn single_bit_changes_the_hash() {
        let a = StableHasher::new(7).write_f64(1.0).finish();
        let b = StableHasher::new(7)
            .write_f64(f64::from_bits(1.0f64.to_bits() ^ 1))
            .finish();
        assert_ne!(a, b);
        assert_ne!(hash_str("sonar"), hash_str("sonaR"));
    }
}
