//! jamflow-geom
