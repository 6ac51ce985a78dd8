//! What more than one test file here uses.

/// A seeded linear congruential generator (Knuth's MMIX constants): uniform draws in [0, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}
