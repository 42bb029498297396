//! Integration tests of `auvms-scenario`, one binary (one link) for all of them.

mod doc_example;
mod scenario;
