//! Integration tests of `plant-sim`, one binary (one link) for all of them.
//! Apart, each in a binary of its own: `no_allocation.rs` (counting global allocator).

mod common;
mod conservation;
mod controller_b0;
mod convergence;
mod current;
mod disturbance;
mod dynamics_reference;
mod equilibrium;
mod hydro;
mod mass_matrix;
mod model_file;
mod payload;
mod step_contract;
mod terminal_speed;
