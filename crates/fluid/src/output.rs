//! Output (filled below).
