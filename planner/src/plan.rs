//! Plans: the format (from [`rearrange_types`]) every planner returns.

pub use rearrange_types::plan::{Action, Plan, Stats, count_buffer_moves, reverse_actions};
