//! `downlink run`: from a folder of traverse images to a downlink plan and a report.

use super::traverse_common::{classify_manifest, ClassifierInputs};
use anyhow::{bail, Context, Result};
use clap::Args;
use downlink::hmm::{posterior_chain, viterbi};
use downlink::io::write_atomic;
use downlink::report::{render_html, thumbnail, MethodScore, ReportData, ReportImage};
use downlink::select::{self, residual_entropies, Budget, Constraints, Method};
use downlink::sim::metrics::realised_outcome;
use rayon::prelude::*;
use serde_json::json;
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Classify a traverse's images, choose the downlink, and write plan.csv, \
                   plan.json and a self-contained report.html")]
pub struct RunArgs {
    #[command(flatten)]
    pub inputs: ClassifierInputs,
    /// Manifest in traverse order (`file`; optional `known`, the label column, a cost column);
    /// without one, every image of --images in file-name order
    #[arg(long)]
    pub manifest: Option<PathBuf>,
    /// Number of images to return
    #[arg(
        long,
        value_name = "K",
        required_unless_present = "cost_budget",
        conflicts_with = "cost_budget"
    )]
    pub budget: Option<usize>,
    /// Column of the manifest with each image's size (positive integers), for --cost-budget
    #[arg(long, requires = "cost_budget")]
    pub cost_column: Option<String>,
    /// Total size allowed, in the unit of --cost-column
    #[arg(long, value_name = "B")]
    pub cost_budget: Option<u64>,
    /// Selection method
    #[arg(long, default_value = "optimal", value_parser = ["optimal", "periodic", "random", "uncertainty", "greedy"])]
    pub method: String,
    /// Seed of the random method and baseline
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Column with true labels, if the manifest has them (for the realised errors)
    #[arg(long, default_value = "label")]
    pub label_column: String,
    /// Longest side of the report's thumbnails, in pixels
    #[arg(long, default_value_t = 96)]
    pub thumbnail: u32,
    /// Output folder
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

pub fn run(a: RunArgs) -> Result<()> {
    let c = classify_manifest(
        &a.inputs.classifier,
        &a.inputs.model,
        &a.inputs.images,
        a.manifest.as_deref(),
        &a.label_column,
    )?;
    let n = c.table.len();
    let method = Method::from_name(&a.method).expect("clap checked the name");
    let budget = match (a.budget, a.cost_budget) {
        (Some(k), _) => Budget::Count(k),
        (None, Some(b)) => {
            let Some(col) = &a.cost_column else {
                bail!("--cost-budget needs --cost-column COLUMN")
            };
            let j = c.table.require(col)?;
            let costs = (0..n)
                .map(|i| {
                    let v = &c.table.records[i][j];
                    v.parse::<u64>().ok().filter(|&x| x > 0).ok_or_else(|| {
                        c.table.error_at(i, col, format!("expected a positive integer, got {v:?}"))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            Budget::Cost { costs, budget: b }
        }
        (None, None) => bail!("give --budget K or --cost-budget B with --cost-column"),
    };
    let ev = c.evidence(0..n)?;
    let chain =
        posterior_chain(&c.hmm, &ev).map_err(|e| anyhow::anyhow!("{}: {e}", c.table.file))?;
    let vit = viterbi(&c.hmm, &ev)?;
    let none = Constraints::default();
    let chosen = select::run(method, &chain, &budget, &none, a.seed)?;
    let mut scores = vec![(method, chosen.clone())];
    for m in [Method::Periodic, Method::Random] {
        if m != method {
            scores.push((m, select::run(m, &chain, &budget, &none, a.seed)?));
        }
    }
    let before = chain.marginal_entropies();
    let after = residual_entropies(&chain, &chosen.selected)?;
    let prior: f64 = before.iter().sum();
    let states = c.hmm.states().to_vec();
    let files: Vec<String> = {
        let f = c.table.require("file")?;
        c.table.records.iter().map(|r| r[f].clone()).collect()
    };
    let selected_mask: Vec<bool> = {
        let mut m = vec![false; n];
        chosen.selected.iter().for_each(|&s| m[s] = true);
        m
    };
    // Realised figures when the truth is known.
    let realised = |sel: &[usize]| -> Result<Option<(f64, f64)>> {
        match &c.truth {
            Some(t) => Ok(Some(realised_outcome(&c.hmm, &ev, t, sel)?)),
            None => Ok(None),
        }
    };
    let accuracy = |pred: &[usize]| {
        c.truth
            .as_ref()
            .map(|t| t.iter().zip(pred).filter(|(x, y)| x == y).count() as f64 / n as f64)
    };
    let classification_accuracy = accuracy(&c.obs);
    let viterbi_accuracy = accuracy(&vit.states);

    // plan.csv
    let mut csv = String::from("index,file,classification");
    for s in &states {
        let _ = write!(csv, ",p_{s}");
    }
    for s in &states {
        let _ = write!(csv, ",posterior_{s}");
    }
    csv.push_str(",viterbi,selected,entropy_before_bits,entropy_after_bits");
    if c.truth.is_some() {
        csv.push_str(",truth");
    }
    csv.push('\n');
    let m = chain.marginals();
    let mut w = csv::Writer::from_writer(Vec::new());
    for t in 0..n {
        let mut rec = vec![t.to_string(), files[t].clone(), states[c.obs[t]].clone()];
        rec.extend(c.probs[t].iter().map(|p| format!("{p:.6}")));
        rec.extend(m.row(t).iter().map(|p| format!("{p:.6}")));
        rec.push(states[vit.states[t]].clone());
        rec.push(if selected_mask[t] { "yes" } else { "no" }.into());
        rec.push(format!("{:.6}", before[t]));
        rec.push(format!("{:.6}", after[t]));
        if let Some(tr) = &c.truth {
            rec.push(states[tr[t]].clone());
        }
        w.write_record(&rec)?;
    }
    csv.push_str(&String::from_utf8(w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?)?);

    // plan.json
    let mut method_json = Vec::new();
    let mut report_scores = Vec::new();
    for (mth, sel) in &scores {
        let r = realised(&sel.selected)?;
        method_json.push(json!({
            "method": mth.name(),
            "selected": sel.selected,
            "expected_residual_entropy_bits": sel.expected_residual_entropy_bits,
            "realised_residual_entropy_bits": r.map(|x| x.0),
            "label_error": r.map(|x| x.1),
        }));
        report_scores.push(MethodScore {
            method: mth.name().into(),
            selected: sel.selected.clone(),
            expected_residual_entropy_bits: sel.expected_residual_entropy_bits,
            realised_residual_entropy_bits: r.map(|x| x.0),
            label_error: r.map(|x| x.1),
        });
    }
    let (budget_value, unit) = match &budget {
        Budget::Count(k) => (*k as u64, "images".to_string()),
        Budget::Cost { budget, .. } => (*budget, a.cost_column.clone().unwrap_or_default()),
    };
    let plan = json!({
        "method": method.name(),
        "budget": budget_value,
        "budget_unit": unit,
        "seed": a.seed,
        "images": n,
        "selected": chosen.selected,
        "selected_files": chosen.selected.iter().map(|&s| &files[s]).collect::<Vec<_>>(),
        "expected_residual_entropy_bits": chosen.expected_residual_entropy_bits,
        "prior_residual_entropy_bits": prior,
        "information_gain_bits": prior - chosen.expected_residual_entropy_bits,
        "log_likelihood": chain.log_likelihood(),
        "states": states,
        "comparison": method_json,
        "classification_accuracy": classification_accuracy,
        "viterbi_accuracy": viterbi_accuracy,
        "inputs": {
            "classifier": a.inputs.classifier.display().to_string(),
            "model": a.inputs.model.display().to_string(),
            "images": a.inputs.images.display().to_string(),
            "manifest": c.table.file,
        },
        "versions": { "downlink": env!("CARGO_PKG_VERSION"), "classifier_format": c.clf.format() },
    });

    // report.html
    let thumbs: Vec<_> = c.paths.par_iter().map(|p| thumbnail(p, a.thumbnail).ok()).collect();
    let images: Vec<ReportImage> = (0..n)
        .map(|t| ReportImage {
            index: t,
            file: files[t].clone(),
            thumbnail: thumbs[t].clone(),
            classification: states[c.obs[t]].clone(),
            class_probabilities: c.probs[t].clone(),
            posterior: m.row(t).to_vec(),
            viterbi: vit.states[t],
            truth: c.truth.as_ref().map(|tr| tr[t]),
            selected: selected_mask[t],
            entropy_before_bits: before[t],
            entropy_after_bits: after[t],
        })
        .collect();
    let budget_text = match &budget {
        Budget::Count(k) => format!("{k} images"),
        Budget::Cost { budget, .. } => format!("{budget} {unit}"),
    };
    let data = ReportData {
        title: format!(
            "Downlink plan: {} of {} images ({})",
            chosen.selected.len(),
            n,
            c.table.file
        ),
        states: states.clone(),
        images,
        method: method.name().into(),
        budget: budget_text,
        prior_residual_entropy_bits: prior,
        scores: report_scores,
        classification_accuracy,
        viterbi_accuracy,
        inputs: vec![
            ("classifier".into(), a.inputs.classifier.display().to_string()),
            ("model".into(), a.inputs.model.display().to_string()),
            ("images".into(), a.inputs.images.display().to_string()),
            ("manifest".into(), c.table.file.clone()),
            ("downlink".into(), env!("CARGO_PKG_VERSION").into()),
        ],
    };
    let html = render_html(&data)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    write_atomic(&a.out.join("plan.csv"), csv.as_bytes())?;
    write_atomic(&a.out.join("plan.json"), serde_json::to_string_pretty(&plan)?.as_bytes())?;
    write_atomic(&a.out.join("report.html"), html.as_bytes())?;

    println!(
        "{} images classified; {} returned by {} (ER {:.4} bits, nothing returned {:.4} bits)",
        n,
        chosen.selected.len(),
        method.name(),
        chosen.expected_residual_entropy_bits,
        prior
    );
    for (mth, sel) in scores.iter().skip(1) {
        println!("  {:<10} ER {:.4} bits", mth.name(), sel.expected_residual_entropy_bits);
    }
    if let (Some(ca), Some(va)) = (classification_accuracy, viterbi_accuracy) {
        println!("classification accuracy {:.2}%, Viterbi accuracy {:.2}%", 100.0 * ca, 100.0 * va);
    }
    println!(
        "returned: {}",
        chosen.selected.iter().map(|&s| files[s].as_str()).collect::<Vec<_>>().join(", ")
    );
    for f in ["plan.csv", "plan.json", "report.html"] {
        println!("wrote {}", a.out.join(f).display());
    }
    Ok(())
}
