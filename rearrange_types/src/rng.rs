//! The project's one seeded random source.
//!
//! Generators come from `rand_xoshiro` behind `rand_core`'s [`RngCore`] / [`SeedableRng`]
//! traits: that crate documents its streams as stable, so a plan file that names its seed
//! stays reproducible after a dependency upgrade (`rand`'s `StdRng` promises no such
//! thing). The default generator is xoshiro256++, whose `seed_from_u64` fills the state
//! with SplitMix64, exactly as this project's own generator did before, so seeds name the
//! same streams as in earlier plan files (tested on the first 10^4 outputs). The inverse
//! kinematics' restarts use [`SplitMix64`] itself, the stream they always used.
//!
//! [`Rng`] keeps our own helpers over any such generator: `f64`, `range`, `below`,
//! `shuffle`, `fork`, with their own documented contracts.

pub use rand_core::{Rng as RngCore, SeedableRng};
pub use rand_xoshiro::{SplitMix64, Xoshiro256PlusPlus};

/// A seeded generator with the helpers the planners use; the same seed always yields the
/// same stream.
#[derive(Clone, Debug)]
pub struct Seeded<G> {
    g: G,
}

/// The planners' generator: xoshiro256++.
pub type Rng = Seeded<Xoshiro256PlusPlus>;

/// The inverse kinematics' restart generator: SplitMix64.
pub type SplitMixRng = Seeded<SplitMix64>;

impl<G: RngCore + SeedableRng> Seeded<G> {
    pub fn seed_from_u64(seed: u64) -> Self {
        Self {
            g: G::seed_from_u64(seed),
        }
    }

    /// An independent generator derived from this one (for sub-searches that must not
    /// perturb the parent's stream in hard-to-follow ways): seeded with the next output.
    pub fn fork(&mut self) -> Self {
        Self::seed_from_u64(self.next_u64())
    }
}

impl<G: RngCore> Seeded<G> {
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.g.next_u64()
    }

    /// Uniform in `[0, 1)`: the top 53 bits of one output.
    #[inline]
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`; `lo` when the range is empty.
    #[inline]
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        if hi <= lo {
            lo
        } else {
            lo + (hi - lo) * self.f64()
        }
    }

    /// Uniform integer in `0..n` (Lemire's multiply-shift with rejection, unbiased).
    /// Panics when `n == 0`: callers draw from non-empty sets only.
    pub fn below(&mut self, n: usize) -> usize {
        assert!(n > 0, "Rng::below(0)");
        let n = n as u64;
        loop {
            let m = (self.next_u64() as u128) * (n as u128);
            let low = m as u64;
            if low >= n.wrapping_neg() % n {
                return (m >> 64) as usize;
            }
        }
    }

    /// Fisher-Yates shuffle.
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i + 1);
            v.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The generator this project carried before it used `rand_xoshiro`, written out again
    /// as the independent reference: xoshiro256++ seeded with four SplitMix64 outputs.
    struct Reference {
        s: [u64; 4],
    }

    fn splitmix64(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    impl Reference {
        fn new(seed: u64) -> Self {
            let mut st = seed;
            Self {
                s: [(); 4].map(|_| splitmix64(&mut st)),
            }
        }
        fn next(&mut self) -> u64 {
            let s = &mut self.s;
            let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
            let t = s[1] << 17;
            s[2] ^= s[0];
            s[3] ^= s[1];
            s[1] ^= s[2];
            s[0] ^= s[3];
            s[2] ^= t;
            s[3] = s[3].rotate_left(45);
            result
        }
    }

    #[test]
    fn streams_equal_the_former_generator() {
        for seed in [0, 1, 7, 0x0005_EED0_FA11, u64::MAX] {
            let mut ours = Rng::seed_from_u64(seed);
            let mut theirs = Reference::new(seed);
            for i in 0..10_000 {
                assert_eq!(ours.next_u64(), theirs.next(), "seed {seed}, output {i}");
            }
        }
        let mut sm = SplitMixRng::seed_from_u64(42);
        let mut st = 42;
        for i in 0..10_000 {
            assert_eq!(sm.next_u64(), splitmix64(&mut st), "splitmix output {i}");
        }
    }

    #[test]
    fn helpers_stay_in_range_and_below_is_roughly_uniform() {
        let mut a = Rng::seed_from_u64(7);
        for _ in 0..10_000 {
            let x = a.f64();
            assert!((0.0..1.0).contains(&x));
            assert!(a.below(3) < 3);
            let y = a.range(-2.0, 5.0);
            assert!((-2.0..5.0).contains(&y));
        }
        assert_eq!(a.range(3.0, 3.0), 3.0);
        let mut counts = [0usize; 5];
        for _ in 0..50_000 {
            counts[a.below(5)] += 1;
        }
        for c in counts {
            assert!((9_000..11_000).contains(&c), "{counts:?}");
        }
        let mut v: Vec<u32> = (0..20).collect();
        a.shuffle(&mut v);
        let mut sorted = v.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..20).collect::<Vec<_>>());
        assert_ne!(v, sorted, "a 20-element shuffle left everything in place");
    }
}
