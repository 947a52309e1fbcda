//! Input saturation `sat(·)` and the non-quadratic input cost `R_s` of eq. (16).
