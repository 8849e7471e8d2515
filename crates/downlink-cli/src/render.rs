//! Text rendering: tables and the one-character-per-image traverse picture.

use crate::args::Loaded;
use serde::Serialize;
use std::fmt::Write;

/// What the traverse says about image `t`: its classification, or its most likely soft label.
pub fn observation(l: &Loaded, t: usize) -> String {
    let tr = &l.traverse;
    match (&tr.obs, l.hmm.symbols()) {
        _ if tr.missing.binary_search(&t).is_ok() => "(missing)".to_owned(),
        (Some(obs), symbols) if !symbols.is_empty() => symbols[obs[t]].clone(),
        _ => {
            let row = tr.evidence.likelihoods().row(t);
            format!("~{}", l.hmm.states()[argmax(row)])
        }
    }
}

pub fn argmax(row: &[f64]) -> usize {
    (0..row.len()).fold(0, |best, i| if row[i] > row[best] { i } else { best })
}

/// One returned image as `select` shows it.
#[derive(Debug, Clone, Serialize)]
pub struct ImageRow {
    pub index: usize,
    pub id: String,
    pub observation: String,
    /// The most probable state given all evidence, and its probability.
    pub state: String,
    pub probability: f64,
    pub entropy_bits: f64,
}

/// The rows of the images `selected`.
pub fn image_rows(l: &Loaded, selected: &[usize]) -> Vec<ImageRow> {
    let m = l.chain.marginals();
    selected
        .iter()
        .map(|&t| {
            let row = m.row(t);
            let best = argmax(row);
            ImageRow {
                index: t,
                id: l.traverse.ids[t].clone(),
                observation: observation(l, t),
                state: l.hmm.states()[best].clone(),
                probability: row[best],
                entropy_bits: downlink::entropy::entropy_bits(row),
            }
        })
        .collect()
}

/// The returned images with their classification and posterior.
pub fn image_table(rows: &[ImageRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>7}  {:<16} {:<10} {:<14} {:>8}",
        "index", "id", "obs", "P(X|all Y)", "H bits"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:>7}  {:<16} {:<10} {:<14} {:>8.4}",
            r.index,
            r.id,
            r.observation,
            format!("{} {:.3}", r.state, r.probability),
            r.entropy_bits
        );
    }
    s
}

/// Every image: classification, posterior per state, entropy, Viterbi label.
pub fn posterior_table(
    states: &[String],
    ids: &[String],
    observations: &[String],
    marginals: &[Vec<f64>],
    entropies: &[f64],
    viterbi: &[String],
) -> String {
    let mut s = String::new();
    let _ = write!(s, "{:>7}  {:<16} {:<10}", "index", "id", "obs");
    for n in states {
        let _ = write!(s, " {:>10}", format!("P({n})"));
    }
    let _ = writeln!(s, " {:>8}  viterbi", "H bits");
    for t in 0..ids.len() {
        let _ = write!(s, "{:>7}  {:<16} {:<10}", t, ids[t], observations[t]);
        for &p in &marginals[t] {
            let _ = write!(s, " {:>10.4}", p);
        }
        let _ = writeln!(s, " {:>8.4}  {}", entropies[t], viterbi[t]);
    }
    s
}

/// A bar of eight heights for a probability.
pub fn bar(p: f64) -> char {
    const BARS: [char; 9] = [' ', '▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    BARS[((p.clamp(0.0, 1.0) * 8.0).round()) as usize]
}

/// Tens and units rulers over `t_len` columns.
pub fn ruler(t_len: usize, indent: usize) -> String {
    let pad = " ".repeat(indent);
    let tens: String =
        (0..t_len)
            .map(|t| {
                if t % 10 == 0 {
                    char::from_digit((t / 10 % 10) as u32, 10).unwrap()
                } else {
                    ' '
                }
            })
            .collect();
    let units: String =
        (0..t_len).map(|t| char::from_digit((t % 10) as u32, 10).unwrap()).collect();
    format!("{pad}{tens}\n{pad}{units}\n")
}

/// A row marking the chosen images with `^`.
pub fn marks(t_len: usize, selected: &[usize]) -> String {
    (0..t_len).map(|t| if selected.contains(&t) { '^' } else { '·' }).collect()
}

/// The one-character-per-image picture of a traverse: rulers, true units (if known),
/// classifications, Viterbi path, a bar of `P(last state)` (for two states) and of the marginal
/// entropy, then one row of `^` marks per method. Labels are state indices (first character).
pub struct Picture<'a> {
    pub truth: Option<&'a [usize]>,
    pub obs: &'a [usize],
    pub viterbi: &'a [usize],
    pub marginals: &'a downlink::Matrix,
    pub rows: Vec<(&'a str, &'a [usize])>,
}

impl Picture<'_> {
    pub fn render(&self) -> String {
        let t_len = self.obs.len();
        let w = 14;
        let digits = |v: &[usize]| -> String {
            v.iter().map(|&x| char::from_digit((x % 36) as u32, 36).unwrap_or('?')).collect()
        };
        let mut s = ruler(t_len, w);
        if let Some(truth) = self.truth {
            let _ = writeln!(s, "{:<w$}{}", "true unit", digits(truth));
        }
        let _ = writeln!(s, "{:<w$}{}", "classified", digits(self.obs));
        let _ = writeln!(s, "{:<w$}{}", "Viterbi", digits(self.viterbi));
        let d = self.marginals.cols();
        if d == 2 {
            let p: String = (0..t_len).map(|t| bar(self.marginals.get(t, 1))).collect();
            let _ = writeln!(s, "{:<w$}{p}", "P(unit 1|Y)");
        }
        let hmax = (d as f64).log2();
        let h: String = (0..t_len)
            .map(|t| bar(downlink::entropy::entropy_bits(self.marginals.row(t)) / hmax))
            .collect();
        let _ = writeln!(s, "{:<w$}{h}", "H(X_t|Y)");
        for (name, sel) in &self.rows {
            let _ = writeln!(s, "{:<w$}{}", name, marks(t_len, sel));
        }
        s
    }
}
