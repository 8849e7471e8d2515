//! Real-data check of transition adaptation (`hmm::adapt_transitions`) on held-out sites.
//!
//! Usage: `cargo run --release --example adapt_eval -- WORK_DIR` where `WORK_DIR` holds the
//! files written by `bench/adapt_eval.sh`: `model.toml` (the fitted model), `train.csv` (the
//! training manifest, for the class frequencies) and `pred.csv` (the classifier's output on the
//! held-out sites, with `p_<class>` columns).
//!
//! Per held-out site (images in `sclk` order) and per window of 50 images of a site, the
//! posterior argmax accuracy and the mean log-probability of the true label are printed for
//! every prior strength of the grid (`inf` = the fixed training model), with
//! * hard evidence: `e_t = B(., predicted_t)`, the emission row of the predicted class;
//! * soft evidence: `e_t(x) = max(p_x, 1e-6) / f(x)`, the classifier's probability divided by
//!   the training label frequency `f` (the 1e-6 floor: `pred.csv` has 6 decimals).

use downlink_core::hmm::{choose_prior_strength, Evidence, Hmm, StrengthChoice};
use downlink_core::Matrix;
use std::collections::BTreeMap;
use std::error::Error;
use std::path::Path;

const GRID: [f64; 9] = [0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0, f64::INFINITY];
const WINDOW: usize = 50;

/// One held-out image.
struct Image {
    sclk: f64,
    predicted: usize,
    probs: Vec<f64>,
    truth: usize,
}

fn main() -> Result<(), Box<dyn Error>> {
    let work = std::env::args().nth(1).ok_or("usage: adapt_eval WORK_DIR")?;
    let work = Path::new(&work);
    let hmm = downlink_core::io::read_model(&work.join("model.toml"))?;
    let d = hmm.n_states();
    let freq = label_frequencies(&hmm, &work.join("train.csv"))?;
    let sites = read_predictions(&hmm, &work.join("pred.csv"))?;
    println!("training label frequencies {:?}", rounded(&freq));
    println!(
        "{} held-out sites, {} images",
        sites.len(),
        sites.values().map(Vec::len).sum::<usize>()
    );
    let raw: usize = sites.values().flatten().filter(|i| i.predicted == i.truth).count();
    let n: usize = sites.values().map(Vec::len).sum();
    println!("classifier alone (predicted class): accuracy {:.4}", raw as f64 / n as f64);
    // Switch rates: the model's, sum_u f(u) (1 - A(u, u)), and the held-out labels' own.
    let model_rate: f64 = (0..d).map(|u| freq[u] * (1.0 - hmm.transition().get(u, u))).sum();
    let (switches, pairs) = sites.values().fold((0, 0), |(s, p), imgs| {
        let sw = imgs.windows(2).filter(|w| w[0].truth != w[1].truth).count();
        (s + sw, p + imgs.len().saturating_sub(1))
    });
    println!(
        "switch rate: training model {model_rate:.4}, held-out labels {:.4} ({} of {})",
        switches as f64 / pairs as f64,
        switches,
        pairs
    );
    for soft in [false, true] {
        let evidence = |imgs: &[Image]| -> Result<Evidence, Box<dyn Error>> {
            let ev = if soft {
                let mut lik = Matrix::zeros(imgs.len(), d);
                for (t, img) in imgs.iter().enumerate() {
                    for (x, (p, f)) in img.probs.iter().zip(&freq).enumerate() {
                        lik.set(t, x, p.max(1e-6) / f);
                    }
                }
                Evidence::from_likelihoods(&hmm, lik)?
            } else {
                let obs: Vec<usize> = imgs.iter().map(|i| i.predicted).collect();
                Evidence::from_symbols(&hmm, &obs)?
            };
            Ok(ev)
        };
        let kind = if soft { "soft" } else { "hard" };
        let mut whole = Vec::new();
        let mut windows = Vec::new();
        for imgs in sites.values() {
            let truth: Vec<usize> = imgs.iter().map(|i| i.truth).collect();
            whole.push((evidence(imgs)?, truth.clone()));
            for (chunk, labels) in imgs.chunks(WINDOW).zip(truth.chunks(WINDOW)) {
                windows.push((evidence(chunk)?, labels.to_vec()));
            }
        }
        for (scope, segs) in [("whole sites", &whole), ("windows of 50", &windows)] {
            let choice = choose_prior_strength(&hmm, segs, &GRID)?;
            print_choice(&format!("{kind} evidence, {scope} ({} segments)", segs.len()), &choice);
        }
        println!("\n{kind} evidence, per site (whole site), accuracy: fixed vs kappa = 10 / 100");
        println!(
            "{:>6} {:>6} {:>8} {:>8} {:>8} {:>9}",
            "site", "images", "fixed", "k=10", "k=100", "switches"
        );
        for ((site, imgs), seg) in sites.iter().zip(&whole) {
            let c = choose_prior_strength(
                &hmm,
                std::slice::from_ref(seg),
                &[10.0, 100.0, f64::INFINITY],
            )?;
            let switches = seg.1.windows(2).filter(|w| w[0] != w[1]).count();
            println!(
                "{:>6} {:>6} {:>8.4} {:>8.4} {:>8.4} {:>9}",
                site,
                imgs.len(),
                c.scores[2].accuracy,
                c.scores[0].accuracy,
                c.scores[1].accuracy,
                switches
            );
        }
    }
    Ok(())
}

fn print_choice(title: &str, choice: &StrengthChoice) {
    println!("\n{title}: chosen kappa = {}", choice.prior_strength());
    println!("{:>8} {:>9} {:>14} {:>8}", "kappa", "accuracy", "mean ln P(x*)", "se");
    for s in &choice.scores {
        println!(
            "{:>8} {:>9.4} {:>14.4} {:>8.4}",
            s.prior_strength, s.accuracy, s.mean_log_prob, s.standard_error
        );
    }
}

fn rounded(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| (x * 1e4).round() / 1e4).collect()
}

/// Column index by name.
fn column(headers: &csv::StringRecord, name: &str) -> Result<usize, Box<dyn Error>> {
    headers.iter().position(|h| h == name).ok_or_else(|| format!("no column {name:?}").into())
}

/// Frequencies of the model's states among the `label` column of the training manifest.
fn label_frequencies(hmm: &Hmm, path: &Path) -> Result<Vec<f64>, Box<dyn Error>> {
    let mut r = csv::Reader::from_path(path)?;
    let label = column(r.headers()?, "label")?;
    let mut counts = vec![0.0; hmm.n_states()];
    for rec in r.records() {
        if let Some(x) = hmm.state_index(&rec?[label]) {
            counts[x] += 1.0;
        }
    }
    let total: f64 = counts.iter().sum();
    Ok(counts.iter().map(|c| c / total).collect())
}

/// Held-out images by site, each site in `sclk` order; images whose label is not a state are
/// skipped.
fn read_predictions(hmm: &Hmm, path: &Path) -> Result<BTreeMap<u64, Vec<Image>>, Box<dyn Error>> {
    let mut r = csv::Reader::from_path(path)?;
    let h = r.headers()?.clone();
    let (site, sclk, label, pred) =
        (column(&h, "site")?, column(&h, "sclk")?, column(&h, "label")?, column(&h, "predicted")?);
    let p: Vec<usize> =
        hmm.states().iter().map(|s| column(&h, &format!("p_{s}"))).collect::<Result<_, _>>()?;
    let mut sites: BTreeMap<u64, Vec<Image>> = BTreeMap::new();
    for rec in r.records() {
        let rec = rec?;
        let (Some(truth), Some(predicted)) =
            (hmm.state_index(&rec[label]), hmm.symbol_index(&rec[pred]))
        else {
            continue;
        };
        let probs = p.iter().map(|&c| rec[c].parse::<f64>()).collect::<Result<_, _>>()?;
        sites.entry(rec[site].parse()?).or_default().push(Image {
            sclk: rec[sclk].parse()?,
            predicted,
            probs,
            truth,
        });
    }
    for imgs in sites.values_mut() {
        imgs.sort_by(|a, b| a.sclk.total_cmp(&b.sclk));
    }
    Ok(sites)
}
