//! jamflow-dem
pub mod packing;
