//! `downlink fit --from-classifier`: the HMM for real data.

use super::fit::FitArgs;
use super::texture::classify::load_classifier;
use anyhow::{bail, Context, Result};
use downlink::hmm::estimate::{fit_supervised, LabelledSequence, SupervisedParams};
use downlink::hmm::Hmm;
use downlink::io::{read_table, write_model_with_comment};
use downlink::Matrix;
use serde_json::json;

pub fn run(a: &FitArgs) -> Result<()> {
    let path = a.from_classifier.as_ref().expect("checked by the caller");
    let clf = load_classifier(path)?;
    let states: Vec<String> = clf.classes().to_vec();
    let d = states.len();
    for (name, v) in [("--stay", a.stay), ("--accuracy", a.accuracy)] {
        if let Some(v) = v {
            if !(0.0..=1.0).contains(&v) {
                bail!("{name} must be a probability in [0, 1], got {v}");
            }
        }
    }
    let mut summary = json!({ "classifier": path.display().to_string(), "states": states });
    let (initial, transition, how) = match (a.stay, &a.labels) {
        (Some(stay), _) => (
            vec![1.0 / d as f64; d],
            Matrix::symmetric_stochastic(d, stay),
            format!("symmetric transitions, stay {stay}"),
        ),
        (None, Some(labels)) => {
            let table = read_table(labels)?;
            let l = table.require(&a.label_column)?;
            let mut rows: Vec<usize> = (0..table.len()).collect();
            if let Some(col) = &a.order_column {
                let j = table.require(col)?;
                let mut keyed = Vec::with_capacity(rows.len());
                for &i in &rows {
                    let v: f64 = table.records[i][j].parse().map_err(|_| {
                        table.error_at(
                            i,
                            col,
                            format!("expected a number to order by, got {:?}", table.records[i][j]),
                        )
                    })?;
                    keyed.push((v, i));
                }
                keyed.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                rows = keyed.into_iter().map(|(_, i)| i).collect();
            }
            let seg = match &a.segment_column {
                Some(c) => Some(table.require(c)?),
                None => None,
            };
            let mut seqs: Vec<LabelledSequence> = Vec::new();
            let mut last_seg: Option<&str> = None;
            for &i in &rows {
                let v = &table.records[i][l];
                let x = states.iter().position(|s| s == v).ok_or_else(|| {
                    table.error_at(
                        i,
                        &a.label_column,
                        format!(
                            "class {v:?} is not one of the classifier's ({})",
                            states.join(", ")
                        ),
                    )
                })?;
                let key = seg.map(|j| table.records[i][j].as_str());
                if seqs.is_empty() || key != last_seg {
                    seqs.push(LabelledSequence { states: Vec::new(), symbols: None });
                    last_seg = key;
                }
                seqs.last_mut().expect("pushed").states.push(x);
            }
            let params = SupervisedParams { pseudocount: a.pseudocount.unwrap_or(1.0) };
            let counted = fit_supervised(states.clone(), None, &seqs, &params)?;
            summary["sequences"] = json!(seqs.len());
            summary["pseudocount"] = json!(params.pseudocount);
            (
                counted.initial().to_vec(),
                counted.transition().clone(),
                format!(
                    "transitions counted over {} sequences of {} (pseudocount {})",
                    seqs.len(),
                    labels.display(),
                    params.pseudocount
                ),
            )
        }
        (None, None) => bail!(
            "--from-classifier needs --labels TRAIN.csv (or --stay P for symmetric transitions)"
        ),
    };
    let (emission, ehow) = match a.accuracy {
        Some(acc) => (Matrix::symmetric_stochastic(d, acc), format!("symmetric emissions, accuracy {acc}")),
        None => (
            Matrix::from_rows(clf.emission()).context("classifier emission matrix")?,
            format!(
                "emissions = cross-validated confusion P(predicted | true) of {} (CV accuracy {:.4})",
                path.display(),
                clf.cv().accuracy()
            ),
        ),
    };
    let hmm = Hmm::new(states.clone(), initial, transition, Some((states.clone(), emission)))
        .with_context(|| format!("{}: the fitted model is invalid", path.display()))?;
    let command: Vec<String> = std::env::args().collect();
    let comment = format!("Written by: {}\n{how}; {ehow}.", command.join(" "));
    write_model_with_comment(&a.out, &hmm, &comment)?;
    summary["method"] = json!("from-classifier");
    summary["transition"] = json!(hmm.transition().to_rows());
    summary["emission"] = json!(hmm.emission().map(|e| e.to_rows()));
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("{how}; {ehow}");
        println!("states     {}", states.join(", "));
        println!("wrote      {}", a.out.display());
    }
    Ok(())
}
