//! `downlink demo`: the built-in example, the seed paper's Fig. 3 situation.

use crate::args::WorldArgs;
use crate::output::{emit, Output};
use crate::render::Picture;
use anyhow::{bail, Result};
use clap::Args;
use downlink::hmm::{posterior_chain, viterbi, Hmm};
use downlink::io::{parse_traverse, write_atomic};
use downlink::select::{Budget, Constraints, Method, Prepared};
use downlink::sim::MAX_SIM_LENGTH;
use downlink::Matrix;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Run the built-in example: a synthetic traverse like the seed paper's Fig. 3 \
                   (30 images, one unit boundary, transition and error probability 0.1, \
                   6 images returned)")]
pub struct DemoArgs {
    /// Number of images
    #[arg(long, default_value_t = 30)]
    pub length: usize,
    /// Image at which the unit changes (the first image of the second unit)
    #[arg(long, default_value_t = 14)]
    pub boundary: usize,
    #[command(flatten)]
    pub world: WorldArgs,
    /// Images to return
    #[arg(long, default_value_t = 6)]
    pub budget: usize,
    /// Seed of the classifier errors and of the random baseline
    #[arg(long, default_value_t = 2)]
    pub seed: u64,
    /// Also write the traverse as TRAVERSE.csv (with a `truth` column) to this file
    #[arg(long, value_name = "FILE")]
    pub write_traverse: Option<PathBuf>,
    /// Print JSON instead of the picture
    #[arg(long)]
    pub json: bool,
}

/// The demo traverse as CSV: truth is unit 0 before `boundary` and 1 from it on; each
/// classification is wrong with probability `error` (seeded).
fn traverse_csv(length: usize, boundary: usize, error: f64, seed: u64) -> Result<Vec<u8>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["id", "obs", "truth"])?;
    for t in 0..length {
        let truth = usize::from(t >= boundary);
        let obs = if rng.gen_bool(error) { 1 - truth } else { truth };
        w.write_record([format!("img{t:03}"), obs.to_string(), truth.to_string()])?;
    }
    Ok(w.into_inner()?)
}

/// One method's return.
#[derive(Serialize)]
struct DemoResult {
    method: Method,
    expected_residual_entropy_bits: f64,
    selected: Vec<usize>,
}

/// What `demo` prints.
#[derive(Serialize)]
struct Demo {
    length: usize,
    boundary: usize,
    switch: f64,
    error: f64,
    seed: u64,
    budget: usize,
    classification_errors: usize,
    truth: Vec<usize>,
    classification: Vec<usize>,
    viterbi: Vec<usize>,
    marginals: Vec<Vec<f64>>,
    prior_residual_entropy_bits: f64,
    results: Vec<DemoResult>,
    wrote_traverse: bool,
}

impl Output for Demo {
    fn text(&self) -> String {
        let marginals = Matrix::from_rows(&self.marginals).unwrap_or_else(|| Matrix::zeros(0, 2));
        let picture = Picture {
            truth: Some(&self.truth),
            obs: &self.classification,
            viterbi: &self.viterbi,
            marginals: &marginals,
            rows: self.results.iter().map(|r| (r.method.name(), r.selected.as_slice())).collect(),
        };
        let mut s =
            String::from("downlink demo: a synthetic traverse like the seed paper's Fig. 3\n");
        let _ = writeln!(
            s,
            "{} images in two units (the second starts at image {}); the unit changes between \
             images with probability {} and the classifier errs with probability {} ({} errors \
             drawn, seed {}); {} images can be returned.\n",
            self.length,
            self.boundary,
            self.switch,
            self.error,
            self.classification_errors,
            self.seed,
            self.budget
        );
        s += &picture.render();
        let _ = writeln!(
            s,
            "\nexpected residual entropy ER (bits; nothing returned: {:.4}):",
            self.prior_residual_entropy_bits
        );
        for r in &self.results {
            let _ = writeln!(
                s,
                "  {:<12} {:>8.4}   returned {:?}",
                r.method.name(),
                r.expected_residual_entropy_bits,
                r.selected
            );
        }
        s += "\nThe optimal images gather where the unit boundary is likely; periodic sampling\n\
              spends its budget where the labels are already nearly certain.\n\
              Bars: P(unit 1 | all classifications) and the marginal entropy, 0 to 1 bit.\n";
        if !self.wrote_traverse {
            s += "\nRerun on a file: downlink demo --write-traverse demo.csv && \\\n  \
                  downlink select --states 2 --stay 0.9 --accuracy 0.9 --budget 6 demo.csv\n";
        }
        s
    }
}

pub fn run(a: DemoArgs) -> Result<()> {
    let (switch, error) = a.world.probabilities()?;
    if a.length == 0 || a.boundary > a.length || a.budget > a.length {
        bail!("--length must be positive, and --boundary and --budget at most --length");
    }
    if a.length > MAX_SIM_LENGTH {
        bail!(
            "--length: at most {MAX_SIM_LENGTH} images in the demo (the exact selection keeps \
             (T + 1) T / 2 segment costs in memory), got {}",
            a.length
        );
    }
    let hmm = Hmm::symmetric(2, 1.0 - switch, 1.0 - error)?;
    let csv = traverse_csv(a.length, a.boundary, error, a.seed)?;
    if let Some(path) = &a.write_traverse {
        write_atomic(path, &csv)?;
    }
    let traverse = parse_traverse(csv.as_slice(), "demo traverse", &hmm)?;
    let chain = posterior_chain(&hmm, &traverse.evidence)?;
    let prepared = Prepared::new(&chain);
    let (budget, none) = (Budget::Count(a.budget), Constraints::default());
    let order =
        [Method::Optimal, Method::Greedy, Method::Periodic, Method::Uncertainty, Method::Random];
    let results = order
        .into_iter()
        .map(|method| {
            let s = prepared.run(method, &budget, &none, a.seed)?;
            Ok(DemoResult {
                method,
                expected_residual_entropy_bits: s.expected_residual_entropy_bits,
                selected: s.selected,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let truth: Vec<usize> = (0..a.length).map(|t| usize::from(t >= a.boundary)).collect();
    let classification = traverse.obs.clone().unwrap_or_default();
    let out = Demo {
        length: a.length,
        boundary: a.boundary,
        switch,
        error,
        seed: a.seed,
        budget: a.budget,
        classification_errors: truth.iter().zip(&classification).filter(|(x, y)| x != y).count(),
        viterbi: viterbi(&hmm, &traverse.evidence)?.states,
        marginals: chain.marginals().to_rows(),
        prior_residual_entropy_bits: prepared.prior_residual_entropy_bits(),
        truth,
        classification,
        results,
        wrote_traverse: a.write_traverse.is_some(),
    };
    emit(&out, a.json)
}
