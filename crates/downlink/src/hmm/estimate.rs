//! Parameter estimation (placeholder being written).
