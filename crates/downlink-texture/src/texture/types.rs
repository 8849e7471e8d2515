//! The records that the trained classifier stores and that training and the model search share:
//! the histogram [`Normalisation`], each configuration the search tried ([`SearchResult`]) and
//! the classes left out of training ([`ExcludedClass`]). A leaf: it depends on no other texture
//! module but the descriptor set's.

use super::descriptors::{Descriptor, DescriptorSet};
use crate::classify::Kernel;
use downlink_core::field::{positive, unit_interval, FieldError};
use serde::{Deserialize, Serialize};

/// How a texton histogram (counts) becomes the SVM's feature vector.
///
/// * `L1`: `h_j = n_j / sum_i n_i` (the seed paper's histogram; serialised `"l1"`).
/// * `Hellinger`: `sqrt(h_j)` of the L1 histogram (serialised `"hellinger"`): the Hellinger
///   (Bhattacharyya) map, under which the linear kernel is the Bhattacharyya coefficient
///   `sum_j sqrt(h_j g_j)` and `||sqrt(h) - sqrt(g)||^2 = 2 - 2 sum_j sqrt(h_j g_j)`, so the RBF on
///   it compares histograms by the Hellinger distance, which, like chi-squared, weighs
///   differences in rare bins more than the Euclidean distance (Arandjelovic and Zisserman,
///   "Three things everyone should know to improve object retrieval", CVPR 2012; Vedaldi and
///   Zisserman, "Efficient additive kernels via explicit feature maps", PAMI 34(3), 2012).
///
/// ```
/// use downlink_texture::texture::pipeline::Normalisation;
/// let mut h = vec![0.25, 0.75, 0.0];
/// Normalisation::Hellinger.apply(&mut h);
/// assert_eq!(h, vec![0.5, 0.75f64.sqrt(), 0.0]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Normalisation {
    /// The L1-normalised histogram.
    #[default]
    L1,
    /// The square root of the L1-normalised histogram.
    Hellinger,
}

impl Normalisation {
    /// Both, in the order of the variants.
    pub const ALL: [Normalisation; 2] = [Normalisation::L1, Normalisation::Hellinger];

    /// The name used in files and on the command line: `l1`, `hellinger`.
    pub fn name(self) -> &'static str {
        match self {
            Normalisation::L1 => "l1",
            Normalisation::Hellinger => "hellinger",
        }
    }

    /// Maps an L1-normalised histogram in place (`O(k)`).
    pub fn apply(self, h: &mut [f64]) {
        if self == Normalisation::Hellinger {
            h.iter_mut().for_each(|v| *v = v.sqrt());
        }
    }
}

impl std::fmt::Display for Normalisation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Normalisation {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Normalisation::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("expected l1 or hellinger, got {s:?}"))
    }
}

/// One configuration of the search and its best grid point, as stored in the classifier file
/// (`search`): `textons >= 2` for a set with the textons and `0` for one without, `c` and `gamma`
/// finite and `> 0`, `cv_accuracy` in `[0, 1]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SearchResultRaw")]
pub struct SearchResult {
    /// The descriptor families (not written for the texton histogram alone, so that texton-only
    /// searches keep their files).
    #[serde(default, skip_serializing_if = "DescriptorSet::is_textons_only")]
    pub descriptors: DescriptorSet,
    /// Number of textons (`0` for a set without them).
    pub textons: usize,
    /// Histogram normalisation.
    pub normalisation: Normalisation,
    /// Kernel.
    pub kernel: Kernel,
    /// Best `C` of the configuration.
    pub c: f64,
    /// Best `gamma` of the configuration (`1.0`, unused, for the intersection).
    pub gamma: f64,
    /// Cross-validated accuracy at that point.
    pub cv_accuracy: f64,
}

/// The serialised form of a [`SearchResult`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SearchResultRaw {
    #[serde(default)]
    descriptors: DescriptorSet,
    textons: usize,
    normalisation: Normalisation,
    kernel: Kernel,
    c: f64,
    gamma: f64,
    cv_accuracy: f64,
}

impl TryFrom<SearchResultRaw> for SearchResult {
    type Error = FieldError;

    fn try_from(r: SearchResultRaw) -> Result<Self, FieldError> {
        if r.descriptors.contains(Descriptor::Textons) {
            if r.textons < 2 {
                return Err(FieldError::expected("textons", "at least 2", r.textons));
            }
        } else if r.textons != 0 {
            return Err(FieldError::expected(
                "textons",
                format!("0 (the descriptors {} have none)", r.descriptors),
                r.textons,
            ));
        }
        positive("c", r.c)?;
        positive("gamma", r.gamma)?;
        unit_interval("cv_accuracy", r.cv_accuracy)?;
        Ok(SearchResult {
            descriptors: r.descriptors,
            textons: r.textons,
            normalisation: r.normalisation,
            kernel: r.kernel,
            c: r.c,
            gamma: r.gamma,
            cv_accuracy: r.cv_accuracy,
        })
    }
}

/// A class left out of training because it had too few images (stored in the classifier file
/// as `excluded_classes`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExcludedClass {
    /// The class name.
    pub class: String,
    /// Its number of training images.
    pub images: usize,
}
