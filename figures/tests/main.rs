//! Integration tests of `auvms-figures`, one binary (one link) for all of them.

mod figures;
mod font;
mod percentile;
