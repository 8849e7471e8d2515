//! `downlink run`: from a folder of traverse images to a downlink plan and a report.

use super::map::MapEvidenceArgs;
use super::traverse_common::{read_manifest, ClassifierInputs};
use crate::args::{BudgetArgs, ConstraintArgs, MethodName};
use crate::output::{emit, progress_bar, shown, wrote, Output};
use anyhow::Result;
use clap::Args;
use downlink::io::write_set;
use downlink::plan::{from_images, ImagePlanInput, ImagePlanParams, Plan, SkippedImage};
use downlink::select::Method;
use serde::Serialize;
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    about = "Classify a traverse's images, choose the downlink, and write plan.csv, plan.json \
             and a self-contained report.html",
    after_help = "Example:\n  downlink run --images DIR --budget 10 --out OUT   # then open \
                  OUT/report.html\n  downlink run --images DIR --manifest M.csv --budget 10 \
                  --map units.geojson --position-sigma 5 --out OUT",
    next_display_order = 10
)]
pub struct RunArgs {
    #[command(flatten)]
    pub inputs: ClassifierInputs,
    /// Manifest in traverse order (`file`; optional `known`, the label column, a cost column);
    /// without one, every image of --images in file-name order
    #[arg(long, display_order = 2)]
    pub manifest: Option<PathBuf>,
    /// Column whose runs of equal values are separate traverses (e.g. `site`): each is its own
    /// chain, and one budget is shared by all
    #[arg(long, alias = "group-column", requires = "manifest")]
    pub segment_column: Option<String>,
    #[command(flatten)]
    pub budget: BudgetArgs,
    /// Selection method
    #[arg(long, value_enum, default_value = "optimal")]
    pub method: MethodName,
    /// Baselines scored at the same budget for comparison (comma-separated)
    #[arg(long, value_enum, value_delimiter = ',', default_value = "periodic,random")]
    pub baselines: Vec<MethodName>,
    /// Seed of the random method and baseline
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub constraints: ConstraintArgs,
    /// Longest side of the report's thumbnails, in pixels
    #[arg(long, default_value_t = 96)]
    pub thumbnail: u32,
    /// Go on past images that are missing or cannot be read or decoded: leave them out of the
    /// plan and list them in plan.json (`skipped_images`), the report and on stderr (default:
    /// the first one is an error)
    #[arg(long)]
    pub skip_bad_images: bool,
    /// Output folder
    #[arg(long, value_name = "DIR", display_order = 4)]
    pub out: PathBuf,
    /// Print the plan's summary as JSON instead of text
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub map: MapEvidenceArgs,
    #[command(flatten)]
    pub novelty: super::novelty::NoveltyArgs,
    #[command(flatten)]
    pub fit: super::model_fit::FitArgs,
}

/// What `run` prints.
#[derive(Serialize)]
struct Ran {
    images: usize,
    method: Method,
    selected: Vec<usize>,
    selected_files: Vec<String>,
    expected_residual_entropy_bits: f64,
    prior_residual_entropy_bits: f64,
    comparison: Vec<(Method, f64)>,
    classification_accuracy: Option<f64>,
    viterbi_accuracy: Option<f64>,
    skipped_images: Vec<String>,
    /// The returned images in the order to send them.
    send_order: Vec<Sent>,
    written: Vec<String>,
}

/// One returned image in the send order.
#[derive(Serialize)]
struct Sent {
    priority: usize,
    index: usize,
    file: String,
    reason: Option<String>,
}

impl Output for Ran {
    fn text(&self) -> String {
        let mut s = format!(
            "{} images classified; {} returned by {} (ER {:.4} bits, nothing returned {:.4} bits)\n",
            self.images,
            self.selected.len(),
            self.method.name(),
            self.expected_residual_entropy_bits,
            self.prior_residual_entropy_bits
        );
        for (m, er) in self.comparison.iter().skip(1) {
            let _ = writeln!(s, "  {:<10} ER {er:.4} bits", m.name());
        }
        if let (Some(ca), Some(va)) = (self.classification_accuracy, self.viterbi_accuracy) {
            let _ = writeln!(
                s,
                "classification accuracy {:.2}%, Viterbi accuracy {:.2}%",
                100.0 * ca,
                100.0 * va
            );
        }
        let _ = writeln!(s, "returned: {}", self.selected_files.join(", "));
        if !self.send_order.is_empty() {
            let _ = writeln!(s, "send order (first = most informative):");
        }
        for r in &self.send_order {
            let why = r.reason.as_deref().map_or(String::new(), |w| format!(": {w}"));
            let _ = writeln!(s, "  {:>3}. image {} ({}){why}", r.priority, r.index, r.file);
        }
        if !self.skipped_images.is_empty() {
            let _ = writeln!(s, "skipped (unreadable): {}", self.skipped_images.join(", "));
        }
        s + &wrote(&self.written)
    }
}

/// Makes the plan of the traverse's images, with thumbnails ([`from_images`]).
fn plan(a: &RunArgs) -> Result<Plan> {
    let (clf, hmm) = a.inputs.load()?;
    let table = read_manifest(&a.inputs, a.manifest.as_deref())?;
    let params = ImagePlanParams {
        budget: a.budget.spec()?,
        evidence: a.inputs.evidence.into(),
        method: a.method.0,
        baselines: crate::args::methods(&a.baselines),
        constraints: a.constraints.constraints(),
        seed: a.seed,
        label_column: a.inputs.label_column.clone(),
        segment_column: a.segment_column.clone(),
        adapt: a.inputs.adapt(),
        skip_bad_images: a.skip_bad_images,
        thumbnail: a.thumbnail,
        novelty_budget: a.novelty.novelty_budget,
        novel_evidence_above: a.novelty.novel_evidence_above,
        fit: Some(a.fit.plan_fit(a.inputs.envelope()?)?),
    };
    let input = ImagePlanInput {
        classifier: &clf,
        hmm: &hmm,
        images: a.inputs.images.clone(),
        inputs: a.inputs.models_provenance(&clf),
        map: a.map.source()?,
        table,
        params,
    };
    let bar = progress_bar(input.table.len() as u64, "images");
    let made = from_images(&input, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    warn_skipped(&made.plan.skipped_images);
    a.fit.warn(made.plan.model_fit.as_ref());
    Ok(made.plan)
}

/// One warning line naming the first ten skipped images.
fn warn_skipped(skipped: &[SkippedImage]) {
    if skipped.is_empty() {
        return;
    }
    let mut list: Vec<String> =
        skipped.iter().take(10).map(|s| downlink::io::clip(&s.file).into_owned()).collect();
    if skipped.len() > 10 {
        list.push(format!("and {} more", skipped.len() - 10));
    }
    eprintln!(
        "downlink: warning: skipped {} unreadable image(s), listed in plan.json: {}",
        skipped.len(),
        list.join(", ")
    );
}

/// The returned images of `plan` by priority.
fn send_order(plan: &Plan) -> Vec<Sent> {
    let mut out: Vec<Sent> = plan
        .images
        .iter()
        .filter_map(|im| {
            let priority = im.priority?;
            let reason = im.reason.clone();
            Some(Sent { priority, index: im.index, file: im.file.clone(), reason })
        })
        .collect();
    out.sort_by_key(|r| r.priority);
    out
}

pub fn run(a: RunArgs) -> Result<()> {
    crate::output::check_output_folder(&a.out)?;
    let plan = plan(&a)?;
    let html = plan.render_report()?;
    let (csv, json) = (plan.to_csv(), plan.to_json());
    let files: [(&str, &[u8]); 3] =
        [("plan.csv", &csv), ("plan.json", json.as_bytes()), ("report.html", html.as_bytes())];
    write_set(&a.out, &files)?;
    let paths: Vec<PathBuf> = files.iter().map(|(f, _)| a.out.join(f)).collect();
    let out = Ran {
        images: plan.len(),
        method: plan.method,
        selected: plan.selected.clone(),
        selected_files: plan.selected_files.clone(),
        expected_residual_entropy_bits: plan.expected_residual_entropy_bits,
        prior_residual_entropy_bits: plan.prior_residual_entropy_bits,
        comparison: plan
            .comparison
            .iter()
            .map(|o| (o.method, o.expected_residual_entropy_bits))
            .collect(),
        classification_accuracy: plan.classification_accuracy,
        viterbi_accuracy: plan.viterbi_accuracy,
        skipped_images: plan.skipped_images.iter().map(|s| s.file.clone()).collect(),
        send_order: send_order(&plan),
        written: shown(&paths),
    };
    emit(&out, a.json)
}
