//! Integration tests of `auvms-daemon`, one binary (one link) for all of them.

mod cli;
