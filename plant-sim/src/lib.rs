//! The coupled 9-DOF AUVMS plant model (paper section 2).
pub mod serve;
