//! Reference samples (to be written).
