//! Trajectories (to be written).
