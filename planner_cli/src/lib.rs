//! What the `planner` command needs besides the planner library: the benchmark harness
//! (`planner bench`) and its report (`planner report`). The command itself is
//! `src/main.rs`; `planner serve` is the [`planner_service`] crate.

pub mod bench;
