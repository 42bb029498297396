//! The plant's physical parameters (model file). Filled in with the plant model.
