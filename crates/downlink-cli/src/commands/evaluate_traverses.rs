//! `downlink evaluate-traverses`: the seed paper's field protocol on labelled held-out data.

use super::traverse_common::{classify_manifest, ClassifierInputs};
use anyhow::{bail, Context, Result};
use clap::Args;
use downlink::hmm::viterbi;
use downlink::io::write_atomic;
use downlink::select::Method;
use downlink::sim::sweep::run_trial;
use downlink::sim::SimTraverse;
use serde_json::json;
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Cut labelled held-out traverses into windows, return a budget from each with \
                   every method, and score the returns against the true labels (the seed paper's \
                   Table I and field protocol)")]
pub struct EvaluateTraversesArgs {
    #[command(flatten)]
    pub inputs: ClassifierInputs,
    /// Held-out manifest in traverse order, with the true label column
    #[arg(long)]
    pub manifest: PathBuf,
    /// Column with the true class
    #[arg(long, default_value = "label")]
    pub label_column: String,
    /// Column whose runs are separate traverses (windows never cross them)
    #[arg(long, default_value = "site")]
    pub segment_column: String,
    /// Images per window
    #[arg(long, default_value_t = 50)]
    pub window: usize,
    /// First images of consecutive windows are this far apart (default: the window, no overlap)
    #[arg(long)]
    pub stride: Option<usize>,
    /// Images returned per window
    #[arg(long, default_value_t = 10)]
    pub budget: usize,
    /// Methods to compare (comma-separated)
    #[arg(long, default_value = "optimal,periodic,random,greedy,uncertainty")]
    pub methods: String,
    /// Seed of the random method
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (windows.csv, summary.json)
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print summary.json instead of a table
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: EvaluateTraversesArgs) -> Result<()> {
    let methods: Vec<Method> = a
        .methods
        .split(',')
        .map(|m| {
            Method::from_name(m.trim()).with_context(|| format!("--methods: unknown method {m:?}"))
        })
        .collect::<Result<_>>()?;
    if a.window == 0 || a.budget > a.window {
        bail!("--window must be positive and --budget at most --window");
    }
    let stride = a.stride.unwrap_or(a.window);
    if stride == 0 {
        bail!("--stride must be positive");
    }
    let c = classify_manifest(
        &a.inputs.classifier,
        &a.inputs.model,
        &a.inputs.images,
        Some(&a.manifest),
        &a.label_column,
    )?;
    let Some(truth) = c.truth.clone() else {
        bail!(
            "{}: no '{}' column: evaluation needs the true labels",
            a.manifest.display(),
            a.label_column
        );
    };
    let seg = c.table.require(&a.segment_column)?;
    // Windows inside runs of equal segment values.
    let mut windows = Vec::new();
    let n = c.table.len();
    let mut start = 0;
    for i in 1..=n {
        if i == n || c.table.records[i][seg] != c.table.records[start][seg] {
            let mut w = start;
            while w + a.window <= i {
                windows.push(w..w + a.window);
                w += stride;
            }
            start = i;
        }
    }
    if windows.is_empty() {
        bail!(
            "{}: no segment has {} consecutive images; use a smaller --window",
            a.manifest.display(),
            a.window
        );
    }
    let covered: std::collections::BTreeSet<usize> =
        windows.iter().flat_map(|w| w.clone()).collect();
    let mut csv = String::from(
        "window,segment,first_row,method,selected,expected_residual_entropy_bits,\
         realised_residual_entropy_bits,label_error,boundary_distance,classification_accuracy,viterbi_accuracy\n",
    );
    let mut sums = vec![[0.0f64; 4]; methods.len()];
    let mut bd_counts = vec![0usize; methods.len()];
    let (mut cls_acc, mut vit_acc) = (0.0, 0.0);
    for (wi, w) in windows.iter().enumerate() {
        let ev = c.evidence(w.clone())?;
        let vit = viterbi(&c.hmm, &ev)?;
        let tr = SimTraverse { truth: truth[w.clone()].to_vec(), obs: c.obs[w.clone()].to_vec() };
        let ca =
            tr.truth.iter().zip(&tr.obs).filter(|(x, y)| x == y).count() as f64 / a.window as f64;
        let va = tr.truth.iter().zip(&vit.states).filter(|(x, y)| x == y).count() as f64
            / a.window as f64;
        cls_acc += ca;
        vit_acc += va;
        let outcomes = run_trial(&c.hmm, &tr, a.budget, &methods, a.seed ^ wi as u64)?;
        for (j, o) in outcomes.iter().enumerate() {
            sums[j][0] += o.expected_residual_entropy_bits;
            sums[j][1] += o.realised_residual_entropy_bits;
            sums[j][2] += o.label_error;
            if let Some(b) = o.boundary_distance {
                sums[j][3] += b;
                bd_counts[j] += 1;
            }
            let sel: Vec<String> = o.selected.iter().map(|s| (s + w.start).to_string()).collect();
            let _ = writeln!(
                csv,
                "{wi},{},{},{},{},{},{},{},{},{},{}",
                c.table.records[w.start][seg],
                w.start,
                o.method,
                sel.join(" "),
                o.expected_residual_entropy_bits,
                o.realised_residual_entropy_bits,
                o.label_error,
                o.boundary_distance.map_or(String::new(), |b| b.to_string()),
                ca,
                va
            );
        }
    }
    let nw = windows.len() as f64;
    let mut per_method = serde_json::Map::new();
    for (j, m) in methods.iter().enumerate() {
        per_method.insert(
            m.name().into(),
            json!({
                "expected_residual_entropy_bits": sums[j][0] / nw,
                "realised_residual_entropy_bits": sums[j][1] / nw,
                "label_error": sums[j][2] / nw,
                "boundary_distance": if bd_counts[j] > 0 { json!(sums[j][3] / bd_counts[j] as f64) } else { json!(null) },
                "windows_with_boundary": bd_counts[j],
            }),
        );
    }
    let summary = json!({
        "windows": windows.len(),
        "window": a.window,
        "stride": stride,
        "budget": a.budget,
        "images": n,
        "images_in_windows": covered.len(),
        "classification_accuracy": cls_acc / nw,
        "viterbi_accuracy": vit_acc / nw,
        "methods": per_method,
        "classifier": a.inputs.classifier.display().to_string(),
        "model": a.inputs.model.display().to_string(),
        "manifest": a.manifest.display().to_string(),
        "seed": a.seed,
    });
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    write_atomic(&a.out.join("windows.csv"), csv.as_bytes())?;
    let text = serde_json::to_string_pretty(&summary)?;
    write_atomic(&a.out.join("summary.json"), text.as_bytes())?;
    if a.json {
        println!("{text}");
        return Ok(());
    }
    println!(
        "{} windows of {} images (stride {stride}) from {} of {} images; {} returned per window",
        windows.len(),
        a.window,
        covered.len(),
        n,
        a.budget
    );
    println!(
        "classification accuracy {:.2}%   Viterbi state-estimation accuracy {:.2}%",
        100.0 * cls_acc / nw,
        100.0 * vit_acc / nw
    );
    println!(
        "\n{:<12} {:>10} {:>10} {:>11} {:>10}",
        "method", "ER bits", "realised", "label err", "bdry dist"
    );
    for (j, m) in methods.iter().enumerate() {
        println!(
            "{:<12} {:>10.4} {:>10.4} {:>11.4} {:>10}",
            m.name(),
            sums[j][0] / nw,
            sums[j][1] / nw,
            sums[j][2] / nw,
            if bd_counts[j] > 0 {
                format!("{:.3}", sums[j][3] / bd_counts[j] as f64)
            } else {
                "-".into()
            }
        );
    }
    println!(
        "wrote {} and {}",
        a.out.join("windows.csv").display(),
        a.out.join("summary.json").display()
    );
    Ok(())
}
