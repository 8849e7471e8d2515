//! The model-fit check of a traverse's classifications (`--fit-*` flags), shared by the commands
//! that read a traverse.

use anyhow::{bail, Result};
use clap::Args;
use downlink::eval::{
    bootstrap_fit, envelope_fit, flatten_misfit, Envelope, FitCheckParams, ModelFit, TraverseTest,
};
use downlink::hmm::Evidence;
use downlink::hmm::Hmm;
use downlink::texture::pipeline::TextureClassifier;

/// The flags of the model-fit check.
#[derive(Args, Debug, Clone)]
pub struct FitArgs {
    /// Images per window of the model-fit check
    #[arg(long, default_value_t = 20)]
    pub fit_window: usize,
    /// Level of the model-fit test: the traverse (and each window) is outside the model's
    /// likelihood envelope when its p-value is below it
    #[arg(long, default_value_t = 0.05)]
    pub fit_alpha: f64,
    /// Traverses sampled from the model for the bootstrap null distribution
    #[arg(long, default_value_t = 999)]
    pub fit_replicates: usize,
    /// Seed of the bootstrap
    #[arg(long, default_value_t = 0)]
    pub fit_seed: u64,
    /// Null distribution of the model-fit check: the training envelope stored in the model file
    /// (`fit --from-classifier` writes it), traverses sampled from the model, or auto (the
    /// envelope when the model file has one)
    #[arg(long, value_enum, default_value = "auto")]
    pub fit_check: FitCheck,
    /// When the traverse lies outside the envelope: ignore it (no warning), warn (one line on
    /// standard error), or flatten (also plan with the evidence of the windows outside tempered
    /// halfway toward uninformative)
    #[arg(long, value_enum, default_value = "warn")]
    pub when_misfit: WhenMisfit,
}

/// `--when-misfit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum WhenMisfit {
    /// Report the check, no warning
    Ignore,
    /// One warning line
    Warn,
    /// Warn, and temper the evidence of the windows outside
    Flatten,
}

/// `--fit-check`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FitCheck {
    /// The envelope when the model file has one, else the bootstrap
    Auto,
    /// The training envelope (an error when the model file has none)
    Envelope,
    /// Traverses sampled from the model
    Bootstrap,
}

impl FitArgs {
    /// The library's parameters, checked.
    fn params(&self) -> Result<FitCheckParams> {
        let p = FitCheckParams {
            window: self.fit_window,
            alpha: self.fit_alpha,
            replicates: self.fit_replicates,
            seed: self.fit_seed,
        };
        p.validate()?;
        Ok(p)
    }

    /// The check of discrete classifications `obs` against `hmm` (none for soft evidence, which
    /// the bootstrap cannot simulate, and for a traverse with missing observations);
    /// [`Self::warn`] prints its warning once the command has succeeded.
    pub fn check(
        &self,
        hmm: &Hmm,
        envelope: Option<&Envelope>,
        obs: Option<&[usize]>,
    ) -> Result<Option<ModelFit>> {
        let envelope = match (self.fit_check, envelope) {
            (FitCheck::Bootstrap, _) => None,
            (FitCheck::Envelope, None) => bail!(
                "--fit-check envelope: the model file has no [envelope]; write the model with \
                 `downlink fit --from-classifier` from a classifier trained by `texture train`"
            ),
            (_, e) => e,
        };
        let Some(obs) = obs else { return Ok(None) };
        Ok(Some(self.test(hmm, envelope, obs)?))
    }
}

impl FitArgs {
    /// One warning line on standard error when `fit` lies outside the envelope, unless
    /// `--when-misfit ignore`.
    pub fn warn(&self, fit: Option<&ModelFit>) {
        if let Some(f) = fit.filter(|f| f.misfit()) {
            if self.when_misfit != WhenMisfit::Ignore {
                eprintln!("downlink: warning: {}", summary(f));
            }
        }
    }

    /// The check of a plan made from images (`run`), against `envelope` unless `--fit-check
    /// bootstrap`.
    ///
    /// # Errors
    /// Invalid `--fit-*` values; `--fit-check envelope` without an envelope.
    pub fn plan_fit(&self, envelope: Option<Envelope>) -> Result<downlink::plan::PlanFit> {
        if self.fit_check == FitCheck::Envelope && envelope.is_none() {
            bail!(
                "--fit-check envelope: the model has no [envelope]; write the model with \
                 `downlink fit --from-classifier` from a classifier trained by `texture train`"
            );
        }
        Ok(downlink::plan::PlanFit {
            params: self.params()?,
            envelope: envelope.filter(|_| self.fit_check != FitCheck::Bootstrap),
            flatten: self.when_misfit == WhenMisfit::Flatten,
            novelty: self.fit_check != FitCheck::Bootstrap,
        })
    }

    /// With `--when-misfit flatten` and a traverse outside the envelope: the evidence of the
    /// windows outside tempered ([`flatten_misfit`]); returns the image ranges tempered (none
    /// otherwise).
    pub fn flatten(
        &self,
        fit: Option<&ModelFit>,
        evidence: &mut Evidence,
    ) -> Result<Vec<std::ops::Range<usize>>> {
        match fit {
            Some(f) if self.when_misfit == WhenMisfit::Flatten && f.misfit() => {
                Ok(flatten_misfit(evidence, f)?)
            }
            _ => Ok(Vec::new()),
        }
    }

    /// The check of `obs` against `hmm`, with the envelope unless `--fit-check bootstrap` (no
    /// warning line).
    pub fn test(&self, hmm: &Hmm, envelope: Option<&Envelope>, obs: &[usize]) -> Result<ModelFit> {
        let params = self.params()?;
        Ok(match envelope.filter(|_| self.fit_check != FitCheck::Bootstrap) {
            Some(e) => envelope_fit(hmm, obs, &params, e)?,
            None => bootstrap_fit(hmm, obs, &params)?,
        })
    }

    /// [`FitArgs::test`] joined with the novelty test of the images' `features` against the
    /// classifier's training traverses ([`ModelFit::with_novelty`]) when the classifier has
    /// what it needs and the features are there (one per image), unless `--fit-check bootstrap`
    /// (which asks for the model alone).
    pub fn test_images(
        &self,
        hmm: &Hmm,
        envelope: Option<&Envelope>,
        obs: &[usize],
        clf: &TextureClassifier,
        features: &[Vec<f64>],
    ) -> Result<ModelFit> {
        let fit = self.test(hmm, envelope, obs)?;
        if self.fit_check == FitCheck::Bootstrap || features.len() != obs.len() {
            return Ok(fit);
        }
        Ok(match clf.novelty_fit(features, &self.params()?)? {
            Some(n) => fit.with_novelty(&n)?,
            None => fit,
        })
    }
}

/// One line: the traverse's p-value against the level, the direction it departs in most
/// clearly when outside, and the windows outside.
pub fn summary(fit: &ModelFit) -> String {
    let verdict = if fit.misfit() { "outside" } else { "inside" };
    let direction = match fit.strongest() {
        Some(c) if fit.misfit() => format!("; most clearly {}", c.direction.describe()),
        _ => String::new(),
    };
    let windows = if fit.outside.is_empty() {
        "no window outside".to_owned()
    } else {
        let list: Vec<String> = fit.outside.iter().map(|k| k.to_string()).collect();
        format!("windows of {} outside: {}", fit.window, list.join(", "))
    };
    let (what, envelope) = if fit.traverse_test == TraverseTest::MinPAndNovelty {
        ("the classifications and the images' novelty lie", "the envelope of the training data")
    } else {
        ("the classifications lie", "the model's likelihood envelope")
    };
    format!(
        "{what} {verdict} {envelope} ({} p = {:.4}, alpha {}{direction}; {windows})",
        fit.method.name(),
        fit.p_value,
        fit.alpha
    )
}
