//! TODO(error_system): filled by the plant and reference work (issue 2).
