//! A fast hash for the search's own maps and sets.
//!
//! The searches probe their maps at every node (TRLB's failed DFS states and its trees'
//! index, STRAP's closed states and best costs, the window's A* states), and std's SipHash,
//! which resists keys chosen by an adversary, was a tenth of a TRLB attempt on dense tables
//! and 7% of STRAP's time at n = 5. These keys come from the search itself (bit sets,
//! arrangement keys, Zobrist hashes, small tuples), so a multiply-rotate hash (as rustc's
//! `FxHasher`) serves. Only lookups are ever asked of these maps, never their iteration
//! order, so the hash cannot change a plan.

use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// The multiply-rotate hasher (module docs).
#[derive(Debug, Default)]
pub struct WordHasher(u64);

impl Hasher for WordHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    // A slice of integers (a `Vec<u64>` key) arrives here as one run of bytes: word by word.
    fn write(&mut self, bytes: &[u8]) {
        let mut words = bytes.chunks_exact(8);
        for w in &mut words {
            let mut b = [0u8; 8];
            b.copy_from_slice(w);
            self.write_u64(u64::from_le_bytes(b));
        }
        for &b in words.remainder() {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_u32(&mut self, x: u32) {
        self.write_u64(u64::from(x));
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
    fn write_u128(&mut self, x: u128) {
        self.write_u64(x as u64);
        self.write_u64((x >> 64) as u64);
    }
}

/// A map with [`WordHasher`], for keys the search makes itself.
pub type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<WordHasher>>;
/// A set with [`WordHasher`], for keys the search makes itself.
pub type FastSet<K> = HashSet<K, BuildHasherDefault<WordHasher>>;
