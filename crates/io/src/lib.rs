//! jamflow-io
