//! Integration tests of `auvms-bridge`'s command line. The library's tests, which link Zenoh
//! into the test binary, live in the `auvms-tests` crate (`bridge_relay`), whose code builds
//! unoptimised; this binary keeps the bridge's executable built by the test command.

mod cli;
