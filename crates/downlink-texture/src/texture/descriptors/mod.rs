//! Image descriptors besides the MR8 texton histogram.
//!
//! * [`lbp`]: rotation-invariant uniform local binary patterns at several scales (Ojala,
//!   Pietikainen and Maenpaa 2002), exactly scikit-image's codes;
//! * [`grey`]: grey-level statistics (the histogram of standardised grey levels, the mean and
//!   the spread).

pub mod grey;
pub mod lbp;
