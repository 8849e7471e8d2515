//! `downlink evaluate-traverses`: the seed paper's field protocol on labelled held-out data.

use super::map::MapEvidenceArgs;
use super::novelty::NoveltyArgs;
use super::traverse_common::{classify_manifest, ClassifierInputs};
use crate::args::MapUsed;
use crate::args::{methods, MethodName};
use crate::output::{emit, shown, wrote, Output};
use anyhow::{bail, Result};
use clap::Args;
use downlink::eval::{evaluate_field_data, windows, FieldData, FieldParams, FieldSummary, Segment};
use downlink::hmm::{posterior_chain, Evidence, Hmm};
use downlink::io::write_set;
use downlink::map::{crossing_reports, track_distances, CrossingReport};
use downlink::plan::Classified;
use downlink::texture::pipeline::TextureClassifier;
use serde::Serialize;
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    about = "Cut labelled held-out traverses into windows, return a budget from each with every \
             method, and score the returns against the true labels (the seed paper's Table I and \
             field protocol)",
    after_help = "Example:\n  downlink evaluate-traverses --images DIR --manifest held_out.csv \
                  --window 50 --budget 10 --out EVAL",
    next_display_order = 10
)]
pub struct EvaluateTraversesArgs {
    #[command(flatten)]
    pub inputs: ClassifierInputs,
    /// Held-out manifest in traverse order, with the true label column
    #[arg(long, display_order = 2)]
    pub manifest: PathBuf,
    /// Column whose runs are separate traverses (windows never cross them)
    #[arg(long, alias = "group-column", default_value = "site")]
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
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "optimal,periodic,random,greedy,uncertainty"
    )]
    pub methods: Vec<MethodName>,
    /// Seed of the random method (window w uses SEED xor w)
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub novelty: NoveltyArgs,
    #[command(flatten)]
    pub fit: super::model_fit::FitArgs,
    /// Output folder (windows.csv, summary.json)
    #[arg(long, value_name = "DIR", display_order = 4)]
    pub out: PathBuf,
    /// Print summary.json instead of a table
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub map: MapEvidenceArgs,
}

/// The model-fit check of each window of the protocol (its classifications as one traverse).
#[derive(Serialize)]
struct WindowFits {
    /// `envelope` or `bootstrap`.
    method: &'static str,
    /// Level of the test.
    alpha: f64,
    /// Each window's traverse-level p-value, in window order.
    p_values: Vec<f64>,
    /// The windows whose p-value is below `alpha`.
    outside: Vec<usize>,
}

/// The model-fit check of every protocol window (no warning line: the protocol reports the
/// alarms in summary.json); with `--when-misfit flatten`, the evidence of the fit windows
/// outside the envelope in each window that is outside is tempered.
fn window_fits(
    a: &EvaluateTraversesArgs,
    (clf, hmm): (&TextureClassifier, &Hmm),
    c: &Classified,
    segments: &[Segment],
    evidence: &mut Evidence,
) -> Result<WindowFits> {
    let envelope = a.inputs.envelope()?;
    let stride = a.stride.unwrap_or(a.window);
    let mut fits = Vec::new();
    for (_, rows) in windows(segments, a.window, stride) {
        let features = c.features.get(rows.clone()).unwrap_or(&[]);
        let obs = &c.obs[rows.clone()];
        let fit = a.fit.test_images(hmm, envelope.as_ref(), obs, clf, features)?;
        let mut local = evidence.window(rows.clone())?;
        for r in a.fit.flatten(Some(&fit), &mut local)? {
            for t in r {
                evidence.temper_row(rows.start + t, downlink::eval::FLATTEN_WEIGHT)?;
            }
        }
        fits.push(fit);
    }
    Ok(WindowFits {
        method: fits.first().map_or("bootstrap", |f| f.method.name()),
        alpha: a.fit.fit_alpha,
        outside: (0..fits.len()).filter(|&k| fits[k].misfit()).collect(),
        p_values: fits.iter().map(|f| f.p_value).collect(),
    })
}

/// What `evaluate-traverses` prints and writes as summary.json.
#[derive(Serialize)]
struct Evaluated {
    #[serde(flatten)]
    summary: FieldSummary,
    #[serde(flatten)]
    inputs: std::collections::BTreeMap<String, String>,
    /// The map's evidence, with `--map`.
    #[serde(skip_serializing_if = "Option::is_none")]
    map: Option<MapUsed>,
    /// Every mapped crossing and where the posterior places it, with `--map`.
    #[serde(skip_serializing_if = "Option::is_none")]
    crossings: Option<Vec<CrossingReport>>,
    /// The model-fit check of every window's classifications.
    model_fit: WindowFits,
    #[serde(skip)]
    written: Vec<String>,
}

impl Output for Evaluated {
    fn text(&self) -> String {
        let s = &self.summary;
        let mut t = format!(
            "{} windows of {} images (stride {}) from {} of {} images; {} returned per window\n",
            s.windows, s.window, s.stride, s.images_in_windows, s.images, s.budget
        );
        let _ = writeln!(
            t,
            "classification accuracy {:.2}%   Viterbi state-estimation accuracy {:.2}%",
            100.0 * s.classification_accuracy,
            100.0 * s.viterbi_accuracy
        );
        if let Some(m) = &self.map {
            let _ = writeln!(t, "{}", m.line());
        }
        let _ = writeln!(
            t,
            "\n{:<12} {:>10} {:>10} {:>11} {:>10} {:>10}",
            "method", "ER bits", "realised", "label err", "bdry dist", "bdry m"
        );
        for (m, x) in &s.methods {
            let bd = x.boundary_distance.map_or("-".into(), |b| format!("{b:.3}"));
            let bm = x.boundary_distance_m.map_or("-".into(), |b| format!("{b:.2}"));
            let _ = writeln!(
                t,
                "{:<12} {:>10.4} {:>10.4} {:>11.4} {:>10} {:>10}",
                m.name(),
                x.expected_residual_entropy_bits,
                x.realised_residual_entropy_bits,
                x.label_error,
                bd,
                bm
            );
        }
        if let Some(c) = &self.crossings {
            t.push_str(&crossings_table(c));
        }
        let f = &self.model_fit;
        let _ = writeln!(
            t,
            "\nmodel fit ({}, alpha {}): {} of {} windows outside the envelope",
            f.method,
            f.alpha,
            f.outside.len(),
            f.p_values.len()
        );
        t + &wrote(&self.written)
    }
}

/// The mapped crossings against the posterior's: one line each.
pub fn crossings_table(c: &[CrossingReport]) -> String {
    let mut t = format!(
        "\n{} mapped boundary crossings: where the posterior places them\n{:<8} {:<24} {:>10} {:>10} {:>10} {:>8}\n",
        c.len(),
        "after",
        "units",
        "mapped m",
        "posterior",
        "offset m",
        "P(chg)"
    );
    let name = |u: &Option<String>| u.clone().unwrap_or_else(|| "(off map)".into());
    for r in c {
        let e = &r.estimate;
        let _ = writeln!(
            t,
            "{:<8} {:<24} {:>10.1} {:>10} {:>10} {:>8.3}",
            r.mapped.after_image,
            format!("{} -> {}", name(&r.mapped.from), name(&r.mapped.to)),
            r.mapped.along_track_m,
            e.expected_along_track_m.map_or("-".into(), |v| format!("{v:.1}")),
            e.offset_m.map_or("-".into(), |v| format!("{v:+.1}")),
            e.change_probability
        );
    }
    t
}

pub fn run(a: EvaluateTraversesArgs) -> Result<()> {
    crate::output::check_output_folder(&a.out)?;
    let params = FieldParams {
        window: a.window,
        stride: a.stride,
        budget: a.budget,
        methods: methods(&a.methods),
        seed: a.seed,
        adapt: a.inputs.adapt(),
        novelty_budget: a.novelty.count()?,
    };
    params.validate()?;
    let needs_novelty = a.novelty.wanted(&params.methods);
    let (clf, hmm, c) = classify_manifest(&a.inputs, Some(&a.manifest), false, true)?;
    let basis = a.novelty.basis(&clf, needs_novelty)?;
    let Some(truth) = &c.truth else {
        bail!(
            "{}: no '{}' column: evaluation needs the true labels",
            a.manifest.display(),
            a.inputs.label_column
        );
    };
    let (segments, mut evidence) = segmented_evidence(&a, &clf, &hmm, &c)?;
    a.novelty.flatten_novel(&clf, &c.features, &mut evidence)?;
    let model_fit = window_fits(&a, (&clf, &hmm), &c, &segments, &mut evidence)?;
    let starts: Vec<usize> = segments.iter().skip(1).map(|s| s.rows.start).collect();
    let placed = a.map.place(&c.table)?;
    let used = a.map.apply(placed.as_ref(), &mut evidence, hmm.states())?;
    let along = placed.as_ref().map(|p| track_distances(&p.positions));
    let data = FieldData {
        evidence: &evidence,
        classification: &c.obs,
        truth,
        segments: &segments,
        along_track_m: along.as_deref(),
        novelty: basis.map(|b| (b, c.features.as_slice())),
    };
    let report = evaluate_field_data(&hmm, &data, &params)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.manifest.display()))?;
    let crossings = match &placed {
        Some(p) => {
            let chain = posterior_chain(&hmm, &evidence)?;
            Some(crossing_reports(&p.map, &p.positions, &chain, &starts, hmm.states())?)
        }
        None => None,
    };
    let mut out = Evaluated {
        model_fit,
        summary: report.summary.clone(),
        inputs: a.inputs.provenance(&clf, &a.manifest.display().to_string()).into_iter().collect(),
        map: used.zip(a.map.map.as_ref()).map(|(u, f)| MapUsed::new(f, &u)),
        crossings,
        written: Vec::new(),
    };
    let (csv, json) = (report.windows_csv(), serde_json::to_string_pretty(&out)?);
    write_set(&a.out, &[("windows.csv", &csv), ("summary.json", json.as_bytes())])?;
    out.written = shown(&[a.out.join("windows.csv"), a.out.join("summary.json")]);
    emit(&out, a.json)
}

/// The manifest's traverses (runs of equal --segment-column values) and the evidence of every
/// image, each traverse its own chain.
fn segmented_evidence(
    a: &EvaluateTraversesArgs,
    clf: &TextureClassifier,
    hmm: &Hmm,
    c: &Classified,
) -> Result<(Vec<Segment>, Evidence)> {
    let segments: Vec<Segment> = c
        .table
        .segments(Some(&a.segment_column))?
        .into_iter()
        .map(|(name, rows)| Segment { name, rows })
        .collect();
    let mut evidence = c.evidence(clf, hmm, a.inputs.evidence.into())?;
    let starts: Vec<usize> = segments.iter().skip(1).map(|s| s.rows.start).collect();
    evidence.set_segment_starts(&starts)?;
    Ok((segments, evidence))
}
