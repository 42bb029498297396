//! Integration tests of `fsmadrc`, one binary (one link) for all of them.

mod leso;
mod tuner_grid;
