//! jamflow-fluid
