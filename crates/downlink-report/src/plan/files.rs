//! `plan.csv` and `plan.json`.

use super::{Plan, PlanError};
use std::path::Path;

impl Plan {
    /// `plan.csv`: one row per image with `index, file, classification, p_<state>...,
    /// posterior_<state>..., viterbi, selected` (`yes`/`no`), `entropy_before_bits,
    /// entropy_after_bits`, then `truth`, `known`, `cost` and `segment` when the plan has them,
    /// then `priority` (1 = send first) and `reason` when it has a send order (both empty for
    /// images not returned), then `novelty` (the percentile), `novel` (`yes` for an image
    /// returned for its novelty) and `novelty_features` when the images have a novelty. Written by
    /// `csv::Writer`, so file names with commas or quotes read back unchanged; probabilities
    /// and entropies with 6 decimals (the exact values are in `plan.json`).
    pub fn to_csv(&self) -> Vec<u8> {
        let has = |f: fn(&super::PlanImage) -> bool| self.images.iter().any(f);
        let (truth, known, cost) =
            (has(|i| i.truth.is_some()), has(|i| i.known.is_some()), has(|i| i.cost.is_some()));
        let segment = has(|i| i.segment.is_some());
        let send = !self.priority_curve.is_empty();
        let probs = has(|i| !i.class_probabilities.is_empty());
        let mut header = vec!["index".to_owned(), "file".into(), "classification".into()];
        if probs {
            header.extend(self.states.iter().map(|s| format!("p_{s}")));
        }
        header.extend(self.states.iter().map(|s| format!("posterior_{s}")));
        header.extend(
            ["viterbi", "selected", "entropy_before_bits", "entropy_after_bits"].map(String::from),
        );
        for (on, name) in [(truth, "truth"), (known, "known"), (cost, "cost"), (segment, "segment")]
        {
            if on {
                header.push(name.into());
            }
        }
        if send {
            header.extend(["priority", "reason"].map(String::from));
        }
        let novelty = has(|i| i.novelty.is_some());
        if novelty {
            header.extend(["novelty", "novel", "novelty_features"].map(String::from));
        }
        let name = |x: Option<usize>| x.map_or(String::new(), |x| self.states[x].clone());
        let six = |p: &f64| format!("{p:.6}");
        let mut w = csv::Writer::from_writer(Vec::new());
        // Writing to memory cannot fail: the writer's errors are those of its sink.
        let _ = w.write_record(&header);
        for im in &self.images {
            let mut rec = vec![im.index.to_string(), im.file.clone(), im.classification.clone()];
            if probs {
                match im.class_probabilities.is_empty() {
                    true => rec.extend(self.states.iter().map(|_| String::new())),
                    false => rec.extend(im.class_probabilities.iter().map(six)),
                }
            }
            rec.extend(im.posterior.iter().map(six));
            rec.push(self.states[im.viterbi].clone());
            rec.push(if im.selected { "yes" } else { "no" }.into());
            rec.push(six(&im.entropy_before_bits));
            rec.push(six(&im.entropy_after_bits));
            if truth {
                rec.push(name(im.truth));
            }
            if known {
                rec.push(name(im.known));
            }
            if cost {
                rec.push(im.cost.map_or(String::new(), |c| c.to_string()));
            }
            if segment {
                rec.push(im.segment.clone().unwrap_or_default());
            }
            if send {
                rec.push(im.priority.map_or(String::new(), |p| p.to_string()));
                rec.push(im.reason.clone().unwrap_or_default());
            }
            if novelty {
                let v = im.novelty.as_ref();
                rec.push(v.map_or(String::new(), |v| format!("{:.2}", v.percentile)));
                rec.push(if im.novel { "yes" } else { "no" }.into());
                rec.push(v.map_or(String::new(), |v| v.why()));
            }
            let _ = w.write_record(&rec);
        }
        w.into_inner().unwrap_or_default()
    }

    /// `plan.json`: the whole plan, pretty-printed; floats are written so that they read back
    /// to the same bits.
    pub fn to_json(&self) -> String {
        // A plan holds only strings, numbers, booleans and lists: serialising cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Reads `plan.json` text, checking every field ([`Plan::validate`]); `file` names the
    /// source in errors.
    ///
    /// # Errors
    /// [`PlanError::Json`] with the line for malformed JSON, missing or mistyped fields, and
    /// any broken rule (the field path and the reason).
    pub fn from_json(text: &str, file: &str) -> Result<Plan, PlanError> {
        serde_json::from_str(text).map_err(|e| PlanError::Json {
            file: file.to_owned(),
            line: e.line(),
            // serde quotes bad values back, line breaks included: kept on one line.
            message: downlink_core::io::one_line(&e.to_string()),
        })
    }

    /// Reads and checks a `plan.json` file.
    pub fn read(path: &Path) -> Result<Plan, PlanError> {
        let file = path.display().to_string();
        let text = downlink_core::io::read_text_file(path).map_err(|e| PlanError::Json {
            file: file.clone(),
            line: 0,
            message: e.to_string(),
        })?;
        Self::from_json(&text, &file)
    }
}
