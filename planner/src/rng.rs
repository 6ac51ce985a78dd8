//! The planners' seeded generator: [`rearrange_types::rng`]'s xoshiro256++ with our helpers.

pub use rearrange_types::rng::Rng;
