//! `downlink demo`: the built-in example, the seed paper's Fig. 3 situation.

use crate::args::Loaded;
use crate::render::Picture;
use anyhow::{bail, Result};
use clap::Args;
use downlink::hmm::{posterior_chain, viterbi, Hmm};
use downlink::io::{parse_traverse, write_atomic};
use downlink::select::{self, Budget, Constraints, Method};
use rand::{Rng, SeedableRng};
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
    /// Probability that the unit label changes between images (the model's belief)
    #[arg(long, default_value_t = 0.1)]
    pub switch: f64,
    /// Probability that the classifier errs (used both to draw the readings and in the model)
    #[arg(long, default_value_t = 0.1)]
    pub error: f64,
    /// Images to return
    #[arg(long, default_value_t = 6)]
    pub budget: usize,
    /// Seed of the classifier errors and of the random baseline
    #[arg(long, default_value_t = 2)]
    pub seed: u64,
    /// Also write the traverse as TRAVERSE.csv (with a `truth` column) to this file
    #[arg(long, value_name = "FILE")]
    pub write_traverse: Option<PathBuf>,
}

/// The demo traverse as CSV: truth is unit 0 before `boundary` and 1 from it on; each
/// classification is wrong with probability `error` (seeded).
pub fn traverse_csv(a: &DemoArgs) -> String {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
    let mut csv = String::from("id,obs,truth\n");
    for t in 0..a.length {
        let truth = usize::from(t >= a.boundary);
        let obs = if rng.gen_bool(a.error) { 1 - truth } else { truth };
        let _ = writeln!(csv, "img{t:03},{obs},{truth}");
    }
    csv
}

pub fn run(a: DemoArgs) -> Result<()> {
    if a.length == 0 || a.boundary > a.length || a.budget > a.length {
        bail!("--length must be positive, and --boundary and --budget at most --length");
    }
    if !(0.0..=1.0).contains(&a.error) {
        bail!("--error must be a probability in [0, 1], got {}", a.error);
    }
    let hmm = Hmm::symmetric(2, 1.0 - a.switch, 1.0 - a.error)?;
    let csv = traverse_csv(&a);
    if let Some(path) = &a.write_traverse {
        write_atomic(path, csv.as_bytes())?;
    }
    let traverse = parse_traverse(csv.as_bytes(), "demo traverse", &hmm)?;
    let chain = posterior_chain(&hmm, &traverse.evidence)?;
    let t_len = traverse.len();
    let loaded = Loaded { hmm, traverse, chain };
    let budget = Budget::Count(a.budget);
    let none = Constraints::default();
    let mut results = Vec::new();
    for m in
        [Method::Optimal, Method::Greedy, Method::Periodic, Method::Uncertainty, Method::Random]
    {
        results.push((m, select::run(m, &loaded.chain, &budget, &none, a.seed)?));
    }
    let tr = &loaded.traverse;
    let truth_col = tr.column("truth").expect("demo CSV has a truth column");
    let truth: Vec<usize> = tr.records.iter().map(|r| usize::from(r[truth_col] == "1")).collect();
    let obs = tr.obs.as_ref().expect("demo uses symbols");
    let vit = viterbi(&loaded.hmm, &tr.evidence)?;
    let errors = truth.iter().zip(obs).filter(|(x, y)| x != y).count();
    let picture = Picture {
        truth: Some(&truth),
        obs,
        viterbi: &vit.states,
        marginals: loaded.chain.marginals(),
        rows: results.iter().map(|(m, s)| (m.name(), s.selected.as_slice())).collect(),
    };
    println!("downlink demo: a synthetic traverse like the seed paper's Fig. 3");
    println!(
        "{t_len} images in two units (the second starts at image {}); the unit changes between \
         images with probability {} and the classifier errs with probability {} ({errors} errors \
         drawn, seed {}); {} images can be returned.",
        a.boundary, a.switch, a.error, a.seed, a.budget
    );
    println!();
    print!("{}", picture.render());
    println!();
    let prior: f64 = loaded.chain.marginal_entropies().iter().sum();
    println!("expected residual entropy ER (bits; nothing returned: {prior:.4}):");
    for (m, s) in &results {
        println!(
            "  {:<12} {:>8.4}   returned {:?}",
            m.name(),
            s.expected_residual_entropy_bits,
            s.selected
        );
    }
    println!();
    println!("The optimal images gather where the unit boundary is likely; periodic sampling");
    println!("spends its budget where the labels are already nearly certain.");
    println!("Bars: P(unit 1 | all classifications) and the marginal entropy, 0 to 1 bit.");
    if a.write_traverse.is_none() {
        println!();
        println!("Rerun on a file: downlink demo --write-traverse demo.csv && \\");
        println!("  downlink select --states 2 --stay 0.9 --accuracy 0.9 --budget 6 demo.csv");
    }
    Ok(())
}
