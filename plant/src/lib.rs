//! The plant as a process: `auvms-plant serve` publishes the plant's state over iceoryx2 and
//! applies the controller's commands, in real time (its own 1 kHz clock) or in lockstep.
//!
//! * [`plant`]: the [`Plant`] seam (read / write / advance) every served plant implements.
//! * [`simulated`]: the coupled 9-DOF simulator behind it (feature `simulator`).
//! * [`loopback`]: nine decoupled double integrators behind it, to stage a controller on.
//! * [`inject`]: faults injected into a run (freeze, crash, NaN) by [`inject::FaultyPlant`].
//! * [`process`]: the serve loop over any [`Plant`].
//! * [`config`]: the plant process's config file.
//! * [`state`]: the state message built from a [`PlantReading`].
//! * [`conformance`]: the checks every [`Plant`] must pass, written once.

pub mod config;
pub mod conformance;
pub mod inject;
pub mod loopback;
pub mod plant;
pub mod process;
#[cfg(feature = "simulator")]
pub mod simulated;
pub mod state;

pub use plant::{Plant, PlantError, PlantReading};
