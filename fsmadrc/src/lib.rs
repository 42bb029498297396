//! Fuzzy sliding-mode active disturbance rejection control (FSMADRC), as in Wang Hongdu, Li
//! Xiaogang, Liu Xin, Karkoub Mansour and Zhou Liqin, "Fuzzy sliding mode active disturbance
//! rejection control of an autonomous underwater vehicle-manipulator system" (Journal of Ocean
//! University of China, 2020, issue 5), for any number of independent channels.
//!
//! Each channel is modelled as a double integrator with an unknown total disturbance `xi`,
//! `y'' = b0 u + xi` (eq. 23), `b0` the nominal input gain. The blocks, each usable alone:
//!
//! | block | paper | type |
//! |---|---|---|
//! | linear extended state observer, ZOH current-observer form | eq. 26-29 | [`Leso`], behind [`Estimator`] |
//! | sliding surface `s = c e + e'` and the SMADRC law | eq. 30-33 | [`SlidingSurface`] |
//! | Mamdani inference on triangular partitions | section 3.2 | [`fuzzy`] |
//! | the tuner choosing `k` and `w_o`, Tables 2 and 3 | section 3.2 | [`FuzzyTuner`] |
//! | the wiring of the three | Fig. 4 | [`Fsmadrc`] |
//!
//! Nothing here allocates, does I/O or checks its inputs: a non-finite input gives a
//! non-finite output, never a panic. Clamp the command to your actuators and feed the
//! observer the input actually applied, so that its disturbance estimate stays honest while
//! saturated.
//!
//! # Example
//!
//! Two double integrators `y'' = b0 u + xi` sampled at 1 kHz, one pushed by a constant
//! disturbance, brought onto a set point:
//!
//! ```
//! use fsmadrc::{ChannelReference, Fsmadrc, TunerRanges};
//!
//! const H: f64 = 1e-3;
//! let b0 = [1.0, 0.5];
//! let xi = [0.0, -2.0];
//! let mut controller = Fsmadrc::<2>::new(&[TunerRanges::default(); 2], &[10.0; 2], &b0, H);
//!
//! let (mut y, mut v, mut u) = ([0.0; 2], [0.0; 2], [0.0; 2]);
//! controller.reset(&y, &u);
//! let target = [ChannelReference { pos: 0.1, vel: 0.0, acc: 0.0 }; 2];
//! for _ in 0..3000 {
//!     u = controller.step(&y, &target, &u).u.map(|u| u.clamp(-50.0, 50.0));
//!     for i in 0..2 {
//!         let a = b0[i] * u[i] + xi[i];
//!         y[i] += H * v[i] + 0.5 * H * H * a;
//!         v[i] += H * a;
//!     }
//! }
//! assert!(y.iter().all(|y| (y - 0.1).abs() < 1e-4), "{y:?}");
//! // The second channel's observer found the disturbance.
//! use fsmadrc::Estimator;
//! assert!((controller.observers()[1].state()[2] + 2.0).abs() < 1e-3);
//! ```

mod controller;
pub mod fuzzy;
pub mod leso;
pub mod sliding;
pub mod tuner;

pub use controller::{ChannelOutput, Command, Fsmadrc};
pub use leso::{Estimator, Leso};
pub use sliding::{ChannelReference, SlidingSurface};
pub use tuner::{FuzzyTuner, TunedGains, TunerRanges};
