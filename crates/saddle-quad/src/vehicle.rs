//! TODO(vehicle): filled by the plant and reference work (issue 2).
