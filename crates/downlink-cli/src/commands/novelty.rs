//! The novelty flags shared by the commands that classify images: the novelty budget and the
//! novel images whose evidence is set aside.

use anyhow::{bail, Result};
use clap::Args;
use downlink::hmm::Evidence;
use downlink::novelty::NoveltyBasis;
use downlink::select::Method;
use downlink::texture::pipeline::TextureClassifier;

/// The flags of novelty-aware returns.
#[derive(Args, Debug, Clone)]
pub struct NoveltyArgs {
    /// Images of the optimal return picked for their novelty first (DEMUD's way; with
    /// --cost-budget, the share of the budget they may use), the rest by the information
    /// objective planned as if they revealed nothing
    #[arg(long, default_value_t = 0.0, value_name = "R")]
    pub novelty_budget: f64,
    /// Images whose novelty percentile is above P get uninformative evidence (a missing
    /// observation), so that a frame unlike any training image does not pretend to be a class
    #[arg(long, value_name = "P")]
    pub novel_evidence_above: Option<f64>,
}

impl NoveltyArgs {
    /// The novelty budget as a count of images (for count budgets).
    pub fn count(&self) -> Result<usize> {
        let r = self.novelty_budget;
        if !(r >= 0.0 && r.fract() == 0.0 && r < 1e9) {
            bail!("--novelty-budget: expected a whole number of images, got {r}");
        }
        Ok(r as usize)
    }

    /// Whether the novelty model is needed: DEMUD among `methods`, a novelty budget, or
    /// `--novel-evidence-above`.
    pub fn wanted(&self, methods: &[Method]) -> bool {
        self.novelty_budget != 0.0
            || self.novel_evidence_above.is_some()
            || methods.contains(&Method::Demud)
    }

    /// The classifier's novelty model when `wanted`; an error naming the command that adds one
    /// when it has none, or for a percentile outside `[0, 100]`.
    pub fn basis<'a>(
        &self,
        clf: &'a TextureClassifier,
        wanted: bool,
    ) -> Result<Option<&'a NoveltyBasis>> {
        if let Some(p) = self.novel_evidence_above {
            if !(0.0..=100.0).contains(&p) {
                bail!("--novel-evidence-above: expected a percentile in [0, 100], got {p}");
            }
        }
        if !wanted {
            return Ok(None);
        }
        match clf.novelty() {
            Some(b) => Ok(Some(b)),
            None => bail!(
                "--novelty-budget, --novel-evidence-above and --methods demud need a classifier \
                 with a novelty model; retrain it with `downlink texture train`, which adds one"
            ),
        }
    }

    /// With `--novel-evidence-above P`: every image whose novelty percentile is above `P` gets
    /// uniform likelihoods (its observation is treated as missing). Returns how many.
    pub fn flatten_novel(
        &self,
        clf: &TextureClassifier,
        features: &[Vec<f64>],
        evidence: &mut Evidence,
    ) -> Result<usize> {
        let (Some(p), Some(basis)) = (self.novel_evidence_above, clf.novelty()) else {
            return Ok(0);
        };
        let mut n = 0;
        for (t, x) in features.iter().enumerate() {
            if basis.percentile(basis.score(x)) > p {
                evidence.set_missing(t)?;
                n += 1;
            }
        }
        Ok(n)
    }
}
