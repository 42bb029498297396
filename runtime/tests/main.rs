//! Integration tests of `auvms-runtime`, one binary (one link) for all of them.

mod cpu_affinity;
