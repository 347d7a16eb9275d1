//! SplitMix64 (Steele, Lea & Flood 2014): a tiny, portable, seeded
//! generator, and its 64-bit finalizer as a hash. The built-in meshes draw
//! from it (the same seed gives the same mesh, bit for bit, on every
//! machine), and the weld's hasher mixes with it.
//!
//! ```
//! use tubemorph::util::splitmix::{hash, SplitMix64};
//! let mut g = SplitMix64::new(7);
//! assert_eq!(g.next_u64(), hash(7));
//! assert!((0.0..1.0).contains(&g.uniform()));
//! ```

/// The generator's increment, 2⁶⁴ / φ rounded to odd.
pub const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 finalizer: a bijection of `u64` that spreads every input
/// bit over the output.
#[inline]
pub fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The first output of a generator in state `x`: `mix(x + GAMMA)`.
#[inline]
pub fn hash(x: u64) -> u64 {
    mix(x.wrapping_add(GAMMA))
}

/// The generator: a 64-bit state advanced by [`GAMMA`] and mixed.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator in state `state`.
    pub fn new(state: u64) -> Self {
        SplitMix64(state)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GAMMA);
        mix(self.0)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}
