//! Integration tests of `auvms-bridge`, one binary (one link) for all of them.

mod cli;
mod relay;
