//! Integration tests of `auvms-tests`, one binary (one link) for all of them.
//! Apart, each in a binary of its own: `steady_state_loop_allocations.rs` (counting global allocator).
//!
//! The harness runs these tests in parallel threads of one process. A test that starts a
//! realtime pair holds the machine alone (`auvms_tests::machine_alone`); every other test that
//! starts processes shares it (`auvms_tests::machine_shared`).

mod architecture;
mod bad_config;
mod bridge_relay;
mod bridge_two_hosts;
mod build_graph;
mod ctl;
mod daemon_serves_runs;
mod doc_commands;
mod faults;
mod lockstep_matches_inprocess;
mod loopback_plant_lockstep;
mod mismatched_peer_is_refused;
mod notify;
mod plant_announcement;
mod realtime_timing_files;
mod ros2_plant;
mod ros2_reference;
mod ros2_topics;
mod sigkilled_controller_keeps_timing;
mod stall_ride_through;
mod systemd_units;
