//! Image descriptors besides the MR8 texton histogram, and the feature vector that combines them.
//!
//! * [`lbp`]: rotation-invariant uniform local binary patterns at several scales (Ojala,
//!   Pietikainen and Maenpaa 2002), exactly scikit-image's codes;
//! * [`grey`]: grey-level statistics (the histogram of standardised grey levels, the mean and
//!   the spread);
//! * [`glcm`]: grey-level co-occurrence statistics (Haralick, Shanmugam and Dinstein 1973),
//!   exactly scikit-image's matrices;
//! * [`Descriptor`], [`DescriptorSet`]: which families make up an image's feature vector, and
//!   [`Standardiser`], how the families' blocks are scaled so that none swamps the others.

pub mod glcm;
pub mod grey;
pub mod lbp;
mod set;

pub(crate) use set::StandardiserRaw;
pub use set::{Descriptor, DescriptorParams, DescriptorSet, Standardiser};
