//! TODO(kinematics): filled by the plant and reference work (issue 2).
