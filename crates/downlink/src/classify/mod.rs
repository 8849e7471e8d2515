//! Classification (being written).
