//! Comparison overlay figures (in progress).
