//! Flat reference trajectories (issue 2, item 7).
