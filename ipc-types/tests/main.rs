//! Integration tests of `ipc-types`, one binary (one link) for all of them.

mod layout;
