//! jamflow-dem
