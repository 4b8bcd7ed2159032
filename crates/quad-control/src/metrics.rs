//! Run metrics (to be written).
