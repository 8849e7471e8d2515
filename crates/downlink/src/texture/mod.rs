//! Texture features (being written).
