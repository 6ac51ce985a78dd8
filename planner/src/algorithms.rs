//! The registry behind `--algorithm`: one place maps names and options to planners.

use crate::budget::{Planner, SolveError};
use crate::trlb::{Trlb, TrlbConfig};

/// Names accepted by [`by_name`].
pub const NAMES: &[&str] = &["trlb"];

/// Options shared by the command line and the benchmark harness.
#[derive(Clone, Debug, Default)]
pub struct AlgorithmOptions {
    pub seed: u64,
}

/// Builds the planner called `name`.
pub fn by_name(name: &str, opts: &AlgorithmOptions) -> Result<Box<dyn Planner>, SolveError> {
    match name {
        "trlb" => Ok(Box::new(Trlb {
            config: TrlbConfig::default(),
            seed: opts.seed,
        })),
        other => Err(SolveError::UnknownAlgorithm(other.into(), NAMES.join(", "))),
    }
}
