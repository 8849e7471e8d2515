//! `downlink fit --from-classifier`: the HMM for real data.

use super::fitted::Fitted;
use crate::args::probability;
use anyhow::{bail, Context, Result};
use downlink::eval::Envelope;
use downlink::hmm::estimate::{fit_supervised, LabelledSequence, SupervisedParams};
use downlink::hmm::Hmm;
use downlink::io::envelope_to_toml;
use downlink::io::{labelled_runs, read_table, runs};
use downlink::texture::pipeline::TextureClassifier;
use downlink::Matrix;
use std::path::Path;

/// The options of `fit --from-classifier`.
pub struct FromClassifier<'a> {
    pub classifier: &'a Path,
    pub labels: Option<&'a Path>,
    pub label_column: &'a str,
    pub order_column: Option<&'a str>,
    pub segment_column: Option<&'a str>,
    pub stay: Option<f64>,
    pub accuracy: Option<f64>,
    pub pseudocount: f64,
    pub out: &'a Path,
}

/// The label sequences of a training manifest: rows in `--order-column` order, cut at every
/// change of `--segment-column`, labels as indices of the classifier's classes.
fn label_sequences(
    o: &FromClassifier<'_>,
    labels: &Path,
    states: &[String],
) -> Result<Vec<LabelledSequence>> {
    let table = read_table(labels)?;
    let codes = table.optional_indices_of(o.label_column, states)?;
    let rows = match o.order_column {
        Some(col) => table.order_by(col)?,
        None => (0..table.len()).collect(),
    };
    let keys: Vec<&str> = match o.segment_column {
        Some(col) => {
            let v = table.values(col)?;
            rows.iter().map(|&i| v[i]).collect()
        }
        None => vec![""; rows.len()],
    };
    // Unlabelled rows (empty labels) cut their run: no transition is counted across them.
    let mut seqs = Vec::new();
    for r in runs(&keys) {
        let ordered: Vec<Option<usize>> = rows[r].iter().map(|&i| codes[i]).collect();
        for run in labelled_runs(&ordered) {
            let states = ordered[run].iter().flatten().copied().collect();
            seqs.push(LabelledSequence { states, symbols: None });
        }
    }
    if seqs.is_empty() {
        bail!("{}: column '{}' labels no row", table.file, o.label_column);
    }
    Ok(seqs)
}

pub fn run(o: &FromClassifier<'_>) -> Result<Fitted> {
    let clf = TextureClassifier::load(o.classifier)?;
    let states: Vec<String> = clf.classes().to_vec();
    let d = states.len();
    let stay = o.stay.map(|p| probability("--stay", p)).transpose()?;
    let accuracy = o.accuracy.map(|p| probability("--accuracy", p)).transpose()?;
    let mut fitted = Fitted {
        method: "from-classifier",
        classifier: Some(o.classifier.display().to_string()),
        ..Fitted::default()
    };
    let (initial, transition, how) = match (stay, o.labels) {
        (Some(stay), _) => (
            vec![1.0 / d as f64; d],
            Matrix::symmetric_stochastic(d, stay),
            format!("symmetric transitions, stay {stay}"),
        ),
        (None, Some(labels)) => {
            let seqs = label_sequences(o, labels, &states)?;
            let params = SupervisedParams { pseudocount: o.pseudocount };
            let counted = fit_supervised(states.clone(), None, &seqs, &params)?;
            fitted.sequences = Some(seqs.len());
            fitted.pseudocount = Some(params.pseudocount);
            let how = format!(
                "transitions counted over {} sequences of {} (pseudocount {})",
                seqs.len(),
                labels.display(),
                params.pseudocount
            );
            (counted.initial().to_vec(), counted.transition().clone(), how)
        }
        (None, None) => bail!(
            "--from-classifier needs --labels TRAIN.csv (or --stay P for symmetric transitions)"
        ),
    };
    let (emission, ehow) = match accuracy {
        Some(acc) => (Matrix::symmetric_stochastic(d, acc), format!("symmetric emissions, accuracy {acc}")),
        None => (
            Matrix::from_rows(clf.emission()).with_context(|| format!("{}: emission: rows of unequal lengths", o.classifier.display()))?,
            format!(
                "emissions = cross-validated confusion P(predicted | true) of {} (CV accuracy {:.4})",
                o.classifier.display(),
                clf.cv().accuracy()
            ),
        ),
    };
    let hmm = Hmm::new(states.clone(), initial, transition, Some((states, emission)))
        .with_context(|| format!("{}: the fitted model is invalid", o.classifier.display()))?;
    fitted.description = format!("{how}; {ehow}.");
    // The training traverses' out-of-fold classifications: the model-fit envelope.
    let traverses: Vec<Vec<usize>> =
        clf.training_traverses().iter().map(|t| t.predicted.clone()).collect();
    let envelope = if traverses.is_empty() {
        String::new()
    } else {
        envelope_to_toml(&Envelope::new(traverses, d)?)
    };
    fitted.write_with(&hmm, o.out, &envelope)
}
