//! Integration tests of `auvms-experiments`, one binary (one link) for all of them.

mod sensing_suites;
