//! Continuous-time algebraic Riccati equation solver (to be written).
