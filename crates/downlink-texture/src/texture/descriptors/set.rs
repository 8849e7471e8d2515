//! Which descriptor families make up an image's feature vector, and how their blocks are scaled.
//!
//! # The combined feature vector
//! An image's descriptor of family `f` is a block `x_f` of `d_f` numbers: the texton histogram
//! (under the classifier's [`Normalisation`](crate::texture::pipeline::Normalisation)), the
//! multi-scale LBP histograms, the grey-level statistics, the co-occurrence statistics. A
//! [`DescriptorSet`] of one or more families concatenates their blocks in the order of
//! [`Descriptor::ALL`]. The set of the texton histogram alone is the seed paper's descriptor and is
//! used as it is (its kernels include the chi-squared and the intersection, which need
//! histograms). Any other set is scaled by a [`Standardiser`]: every number is standardised with
//! the mean `m_j` and standard deviation `s_j` of the training images, and divided by the square
//! root of its block's size,
//!
//! ```text
//! z_j = (x_j - m_j) / (s_j sqrt(d_f))     for number j of block f,
//! ```
//!
//! so that every block has a total variance of 1 over the training images, whatever its size:
//! the 16 numbers of the grey-level block weigh as much in a distance as the 64 bins of a texton
//! histogram or the 54 of the LBP histograms, and none swamps the others. Such vectors are
//! compared with the RBF kernel, whose `gamma` then has the same meaning for every set of `B`
//! blocks: two training images are `2B` apart in squared distance on average.
//!
//! # Complexity
//! [`Standardiser::fit`]: `O(n d)` for `n` images of `d` numbers; [`Standardiser::apply`]: `O(d)`.

use super::glcm::GlcmParams;
use super::grey::{DEFAULT_GREY_BINS, MAX_GREY_BINS};
use super::lbp::{LbpScale, DEFAULT_LBP_SCALES};
use downlink_core::field::{all_finite, FieldError};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A descriptor family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Descriptor {
    /// The MR8 texton histogram (the seed paper's; [`histogram`](crate::texture::histogram)).
    Textons,
    /// Rotation-invariant uniform LBP histograms at several scales ([`lbp`](super::lbp)).
    Lbp,
    /// Grey-level statistics ([`grey`](super::grey)).
    Grey,
    /// Grey-level co-occurrence statistics ([`glcm`](super::glcm)).
    Glcm,
}

impl Descriptor {
    /// Every family, in the order their blocks are concatenated.
    pub const ALL: [Descriptor; 4] =
        [Descriptor::Textons, Descriptor::Lbp, Descriptor::Grey, Descriptor::Glcm];

    /// The name used in files and on the command line: `textons`, `lbp`, `grey`, `glcm`.
    pub fn name(self) -> &'static str {
        match self {
            Descriptor::Textons => "textons",
            Descriptor::Lbp => "lbp",
            Descriptor::Grey => "grey",
            Descriptor::Glcm => "glcm",
        }
    }
}

impl fmt::Display for Descriptor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A non-empty set of descriptor families, written as their names joined by `+` in the order of
/// [`Descriptor::ALL`] (`"textons+lbp+grey"`); parsing accepts any order and rejects repeats.
///
/// ```
/// use downlink_texture::texture::descriptors::{Descriptor, DescriptorSet};
/// let s: DescriptorSet = "grey+textons+lbp".parse().unwrap();
/// assert_eq!(s.to_string(), "textons+lbp+grey");
/// assert!(s.contains(Descriptor::Lbp) && !s.is_textons_only());
/// assert!("lbp+lbp".parse::<DescriptorSet>().is_err());
/// assert_eq!(DescriptorSet::all_subsets(&[Descriptor::Lbp, Descriptor::Grey]).len(), 3);
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DescriptorSet(Vec<Descriptor>);

impl DescriptorSet {
    /// The set of the given families (at least one; repeats and order do not matter).
    ///
    /// # Errors
    /// An empty list.
    pub fn new(families: &[Descriptor]) -> Result<Self, String> {
        let mut v = families.to_vec();
        v.sort_unstable();
        v.dedup();
        if v.is_empty() {
            return Err("expected at least one descriptor family".into());
        }
        Ok(DescriptorSet(v))
    }

    /// The texton histogram alone (the seed paper's descriptor).
    pub fn textons() -> Self {
        DescriptorSet(vec![Descriptor::Textons])
    }

    /// Every non-empty subset of `families`, smallest first, then in the order of
    /// [`Descriptor::ALL`] (so each family alone comes first, all of them together last).
    pub fn all_subsets(families: &[Descriptor]) -> Vec<DescriptorSet> {
        let Ok(base) = DescriptorSet::new(families) else { return Vec::new() };
        let n = base.0.len();
        let mut out: Vec<DescriptorSet> = (1u32..1 << n)
            .map(|m| DescriptorSet((0..n).filter(|i| m >> i & 1 == 1).map(|i| base.0[i]).collect()))
            .collect();
        out.sort_by(|a, b| a.0.len().cmp(&b.0.len()).then_with(|| a.0.cmp(&b.0)));
        out
    }

    /// The families, in the order of [`Descriptor::ALL`].
    pub fn families(&self) -> &[Descriptor] {
        &self.0
    }

    /// Whether the set holds `d`.
    pub fn contains(&self, d: Descriptor) -> bool {
        self.0.contains(&d)
    }

    /// Whether the set is the texton histogram alone, used without standardisation.
    pub fn is_textons_only(&self) -> bool {
        self.0 == [Descriptor::Textons]
    }
}

impl Default for DescriptorSet {
    fn default() -> Self {
        DescriptorSet::textons()
    }
}

impl fmt::Display for DescriptorSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = self.0.iter().map(|d| d.name()).collect();
        f.write_str(&names.join("+"))
    }
}

impl FromStr for DescriptorSet {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let mut v = Vec::new();
        for part in s.split('+') {
            let d =
                Descriptor::ALL.into_iter().find(|d| d.name() == part.trim()).ok_or_else(|| {
                    format!(
                    "expected descriptor families textons, lbp, grey or glcm joined by '+', got {s:?}"
                )
                })?;
            if v.contains(&d) {
                return Err(format!("descriptor family {d} given twice in {s:?}"));
            }
            v.push(d);
        }
        DescriptorSet::new(&v)
    }
}

impl Serialize for DescriptorSet {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for DescriptorSet {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The parameters of the descriptors other than the textons (whose parameters are the
/// classifier's [`FeatureParams`](crate::texture::pipeline::FeatureParams)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DescriptorParams {
    /// The LBP scales (default [`DEFAULT_LBP_SCALES`]: `(8, 1), (16, 2), (24, 3)`).
    pub lbp_scales: Vec<LbpScale>,
    /// Bins of the grey-level histogram (default [`DEFAULT_GREY_BINS`], 16).
    pub grey_bins: usize,
    /// The co-occurrence parameters (default [`GlcmParams::default`]: 32 levels, distances 1,
    /// 3, 5).
    #[serde(default)]
    pub glcm: GlcmParams,
}

impl Default for DescriptorParams {
    fn default() -> Self {
        Self {
            lbp_scales: DEFAULT_LBP_SCALES.to_vec(),
            grey_bins: DEFAULT_GREY_BINS,
            glcm: GlcmParams::default(),
        }
    }
}

impl DescriptorParams {
    /// Checks every field: 1 to 8 valid LBP scales without repeats, 1 to
    /// [`MAX_GREY_BINS`] grey bins, valid co-occurrence parameters.
    ///
    /// ```
    /// use downlink_texture::texture::descriptors::DescriptorParams;
    /// let mut p = DescriptorParams::default();
    /// assert!(p.check().is_ok());
    /// p.grey_bins = 0;
    /// assert_eq!(p.check().unwrap_err().to_string(), "grey_bins: expected 1 to 4096, got 0");
    /// ```
    pub fn check(&self) -> Result<(), FieldError> {
        if self.lbp_scales.is_empty() || self.lbp_scales.len() > 8 {
            return Err(FieldError::expected("lbp_scales", "1 to 8 scales", self.lbp_scales.len()));
        }
        for (i, s) in self.lbp_scales.iter().enumerate() {
            if !s.is_valid() {
                return Err(FieldError::expected(
                    "",
                    "points 1 to 64 and a radius in (0, 64]",
                    format!("points {} radius {}", s.points, s.radius),
                )
                .within_index(i)
                .within("lbp_scales"));
            }
            if self.lbp_scales[..i].contains(s) {
                return Err(FieldError::expected("", "a scale given once", "a repeat")
                    .within_index(i)
                    .within("lbp_scales"));
            }
        }
        if !(1..=MAX_GREY_BINS).contains(&self.grey_bins) {
            return Err(FieldError::expected(
                "grey_bins",
                format!("1 to {MAX_GREY_BINS}"),
                self.grey_bins,
            ));
        }
        self.glcm.validate().map_err(|e| FieldError::new("glcm", e.to_string()))
    }

    /// The size `d_f` of a family's block (`textons` is the number of textons).
    pub fn block_len(&self, d: Descriptor, textons: usize) -> usize {
        match d {
            Descriptor::Textons => textons,
            Descriptor::Lbp => self.lbp_scales.iter().map(LbpScale::bins).sum(),
            Descriptor::Grey => self.grey_bins + 2,
            Descriptor::Glcm => self.glcm.len(),
        }
    }
}

/// The scaling of a combined feature vector (see the [module docs](self)): per number the
/// training mean `m_j` and standard deviation `s_j` (a number constant over the training images
/// gets `s_j = 1`), and the block sizes `d_f`. Deserialisation checks that `mean` and `sd` have
/// one finite entry per number, `sd > 0`, and blocks of at least one number.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StandardiserRaw")]
pub struct Standardiser {
    blocks: Vec<usize>,
    mean: Vec<f64>,
    sd: Vec<f64>,
}

/// The serialised form of a [`Standardiser`], checked by `TryFrom` (so that an outer type can
/// prefix the field path of an error).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct StandardiserRaw {
    blocks: Vec<usize>,
    mean: Vec<f64>,
    sd: Vec<f64>,
}

impl TryFrom<StandardiserRaw> for Standardiser {
    type Error = FieldError;

    fn try_from(r: StandardiserRaw) -> Result<Self, FieldError> {
        if r.blocks.is_empty() || r.blocks.contains(&0) {
            return Err(FieldError::expected(
                "blocks",
                "blocks of at least 1 number",
                "an empty one",
            ));
        }
        let d: usize = r.blocks.iter().sum();
        for (name, v) in [("mean", &r.mean), ("sd", &r.sd)] {
            if v.len() != d {
                return Err(FieldError::expected(
                    name,
                    format!("{d} values (the sum of blocks)"),
                    v.len(),
                ));
            }
            all_finite(name, v)?;
        }
        if let Some(i) = r.sd.iter().position(|&s| s <= 0.0) {
            return Err(FieldError::expected("", "> 0", r.sd[i]).within_index(i).within("sd"));
        }
        Ok(Standardiser { blocks: r.blocks, mean: r.mean, sd: r.sd })
    }
}

impl Standardiser {
    /// The means and standard deviations (population, `1/n`) of `rows`, whose numbers fall
    /// into consecutive blocks of the sizes in `blocks`. A number whose standard deviation is
    /// below `1e-12` times `1 + |m_j|` (constant up to rounding) gets `s_j = 1`.
    ///
    /// ```
    /// use downlink_texture::texture::descriptors::Standardiser;
    /// let rows = vec![vec![0.0, 10.0, 1.0], vec![2.0, 30.0, 1.0]];
    /// let s = Standardiser::fit(&rows, &[1, 2]).unwrap();
    /// let mut x = vec![2.0, 30.0, 1.0];
    /// s.apply(&mut x);
    /// // Block 1 (one number): (2 - 1) / 1; block 2 (two numbers): (30 - 20) / (10 sqrt 2), and
    /// // the constant third number standardises to 0.
    /// let r = 2f64.sqrt().recip();
    /// assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - r).abs() < 1e-15 && x[2] == 0.0);
    /// ```
    ///
    /// # Errors
    /// No rows, rows of a length other than the sum of `blocks`, a block of 0 numbers, or a
    /// number that is not finite.
    pub fn fit(rows: &[Vec<f64>], blocks: &[usize]) -> Result<Self, String> {
        let d: usize = blocks.iter().sum();
        if rows.is_empty() || blocks.is_empty() || blocks.contains(&0) {
            return Err("standardisation needs rows and blocks of at least one number".into());
        }
        if let Some(r) = rows.iter().find(|r| r.len() != d) {
            return Err(format!("expected {d} numbers per row, got {}", r.len()));
        }
        if rows.iter().flatten().any(|v| !v.is_finite()) {
            return Err("a descriptor value is not finite".into());
        }
        let n = rows.len() as f64;
        let mean: Vec<f64> = (0..d).map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / n).collect();
        let sd = (0..d)
            .map(|j| {
                let v = rows.iter().map(|r| (r[j] - mean[j]) * (r[j] - mean[j])).sum::<f64>() / n;
                let s = v.sqrt();
                if s <= 1e-12 * (1.0 + mean[j].abs()) {
                    1.0
                } else {
                    s
                }
            })
            .collect();
        Ok(Standardiser { blocks: blocks.to_vec(), mean, sd })
    }

    /// Number of values.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The block sizes `d_f`.
    pub fn blocks(&self) -> &[usize] {
        &self.blocks
    }

    /// Maps a raw combined vector to `z_j = (x_j - m_j) / (s_j sqrt(d_f))` in place. `x` must
    /// have [`dim`](Self::dim) values (extra ones are left as they are).
    pub fn apply(&self, x: &mut [f64]) {
        let mut j = 0;
        for &b in &self.blocks {
            let w = (b as f64).sqrt();
            for _ in 0..b {
                if let Some(v) = x.get_mut(j) {
                    *v = (*v - self.mean[j]) / (self.sd[j] * w);
                }
                j += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_block_has_unit_total_variance() {
        // Block sizes 1 and 3 with very different scales.
        let rows: Vec<Vec<f64>> = (0..50)
            .map(|i| {
                let t = i as f64;
                vec![1e3 * t.sin(), t.cos(), 0.01 * (2.0 * t).sin(), 5.0 + t]
            })
            .collect();
        let s = Standardiser::fit(&rows, &[1, 3]).unwrap();
        let z: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                let mut x = r.clone();
                s.apply(&mut x);
                x
            })
            .collect();
        for (lo, hi) in [(0, 1), (1, 4)] {
            let var: f64 =
                (lo..hi).map(|j| z.iter().map(|r| r[j] * r[j]).sum::<f64>() / z.len() as f64).sum();
            assert!((var - 1.0).abs() < 1e-12, "block {lo}..{hi}: {var}");
        }
    }

    #[test]
    fn subsets_and_names() {
        let all = DescriptorSet::all_subsets(&Descriptor::ALL);
        assert_eq!(all.len(), 15);
        assert_eq!(all[0].to_string(), "textons");
        assert_eq!(all[14].to_string(), "textons+lbp+grey+glcm");
        assert_eq!(all[4].to_string(), "textons+lbp");
        for s in &all {
            assert_eq!(s.to_string().parse::<DescriptorSet>().unwrap(), *s);
        }
        assert!("".parse::<DescriptorSet>().is_err());
        assert!("lbp+gabor".parse::<DescriptorSet>().is_err());
    }

    #[test]
    fn standardiser_file_checks() {
        let bad = r#"{"blocks": [2], "mean": [0.0, 1.0], "sd": [1.0, 0.0]}"#;
        let e = serde_json::from_str::<Standardiser>(bad).unwrap_err().to_string();
        assert!(e.contains("sd[1]: expected > 0, got 0"), "{e}");
        let short = r#"{"blocks": [3], "mean": [0.0], "sd": [1.0]}"#;
        assert!(serde_json::from_str::<Standardiser>(short).is_err());
    }
}
