//! Why each returned image was chosen: a one-line reason in plain words, read off the posterior
//! around it.
//!
//! # Quantities
//! For image `t` of a traverse of `T` (0-based, as in every output), `C` all classifications:
//!
//! * `gamma_t = P(X_t | C)`, its most likely state `m_t = argmax gamma_t` (ties to the lower
//!   state) and its entropy `H_t = H(X_t | C)` in bits;
//! * the change probability `q_t = P(X_t != X_{t+1} | C) = 1 - sum_u P(X_t = u, X_{t+1} = u | C)`
//!   from the pairwise marginals ([`PosteriorChain::pairwise`]), for `t + 1` in the same
//!   traverse piece ([`change_probabilities`]; the pieces are those of
//!   [`crate::hmm::Evidence::set_segment_starts`], and nothing is said across their joins);
//! * `c_t`, the onboard classification.
//!
//! # Rules
//! For a returned image `s` in the piece `[lo, hi)`, the first rule that holds gives the reason:
//!
//! 1. **Isolated contrary classification** ([`ReasonKind::IsolatedClassification`]):
//!    `lo < s < hi - 1` and `c_{s-1} = c_{s+1} != c_s`. "isolated contrary classification
//!    (classified sand, neighbours bedrock; P(sand) = 0.23)".
//! 2. **Boundary** ([`ReasonKind::Boundary`]): the larger change probability of the image's
//!    two edges inside the piece, `q_{s-1}` or `q_s` (ties to the earlier), is at least
//!    [`BOUNDARY_PROBABILITY`]; the direction is the most probable pair `u != v` of
//!    `P(X_t = u, X_{t+1} = v | C)`. "likely bedrock -> sand boundary between images 34 and 35
//!    (P(change) = 0.93)".
//! 3. **Uncertain** ([`ReasonKind::Uncertain`]): `d > 1` and
//!    `H_s >= UNCERTAIN_FRACTION * log2 d` ([`UNCERTAIN_FRACTION`]); the stretch is the longest
//!    run of such images around `s` inside the piece. "uncertain stretch of 6 images (images
//!    41-46)", or for one image "uncertain label (P(sand) = 0.55, P(bedrock) = 0.45)".
//! 4. **The only image of its piece** ([`ReasonKind::OnlyImage`]): `hi - lo = 1`.
//! 5. **Representative** ([`ReasonKind::Stretch`]): the longest run around `s` inside the
//!    piece whose most likely state is `m_s`. "representative of a soil stretch of 21 images
//!    (images 10-30)", or for a run of one "likely sand (P = 0.62), unlike the images beside
//!    it".
//!
//! The rules follow what makes an image worth returning in the seed paper's experiments
//! (Thompson, Smith and Wettergreen, ICRA 2008, Fig. 3 and 9): the optimum spends images
//! across likely boundaries and on isolated contrary readings, then on stretches the posterior
//! is unsure of, and one image stands for a run it is sure of.
//!
//! # Complexity
//! `O(T d^2)` for the change probabilities and entropies, plus the length of each run found.
//!
//! ```
//! use downlink_core::eval::{reasons, ReasonKind};
//! use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
//! let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
//! let obs = [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1];
//! let chain = posterior_chain(&hmm, &Evidence::from_symbols(&hmm, &obs).unwrap()).unwrap();
//! let why = reasons(&chain, &[], &obs, &[5, 6]).unwrap();
//! assert!(matches!(why[0].kind, ReasonKind::Boundary { left: 5, from: 0, to: 1, .. }));
//! let names = ["soil".to_string(), "sand".to_string()];
//! assert!(why[1].describe(&names).starts_with("likely soil -> sand boundary between images 5 and 6"));
//! ```

use super::EvalError;
use crate::hmm::PosteriorChain;
use crate::io::one_line;
use crate::select::SelectError;

/// Change probability from which an edge next to a returned image is reported as its boundary.
pub const BOUNDARY_PROBABILITY: f64 = 0.5;

/// Fraction of the largest entropy, `log2 d` bits, from which an image counts as uncertain.
pub const UNCERTAIN_FRACTION: f64 = 0.5;

/// Why one returned image was chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct Reason {
    /// The image (0-based).
    pub image: usize,
    /// The rule that holds and its numbers.
    pub kind: ReasonKind,
}

/// The rule behind a [`Reason`] ([module documentation](self)); states are indices.
#[derive(Debug, Clone, PartialEq)]
pub enum ReasonKind {
    /// Rule 1: the image's classification differs from both neighbours', which agree.
    IsolatedClassification {
        /// The image's classification `c_s`.
        classified: usize,
        /// The neighbours' classification.
        neighbours: usize,
        /// `P(X_s = c_s | C)`.
        probability: f64,
    },
    /// Rule 2: a likely change of unit between images `left` and `left + 1`.
    Boundary {
        /// The image before the change.
        left: usize,
        /// The most probable state before it.
        from: usize,
        /// The most probable state after it.
        to: usize,
        /// `q_left = P(X_left != X_{left+1} | C)`.
        probability: f64,
    },
    /// Rule 3: the images `first..=last` are all uncertain.
    Uncertain {
        /// First image of the stretch.
        first: usize,
        /// Last image of the stretch.
        last: usize,
        /// The image's two most probable states with their probabilities.
        likeliest: [(usize, f64); 2],
    },
    /// Rule 4: the image is the whole of its traverse piece.
    OnlyImage {
        /// Its most likely state.
        state: usize,
        /// Its probability.
        probability: f64,
    },
    /// Rule 5: the images `first..=last` share the image's most likely state.
    Stretch {
        /// The most likely state.
        state: usize,
        /// First image of the run.
        first: usize,
        /// Last image of the run.
        last: usize,
        /// `P(X_s = state | C)`.
        probability: f64,
    },
}

impl Reason {
    /// The reason in plain words, one line, with `states` naming the states (a state without
    /// a name is written `?`; control characters in names are escaped).
    pub fn describe(&self, states: &[String]) -> String {
        let name = |x: usize| one_line(states.get(x).map_or("?", String::as_str));
        let text = match &self.kind {
            ReasonKind::IsolatedClassification { classified, neighbours, probability } => {
                let c = name(*classified);
                format!(
                    "isolated contrary classification (classified {c}, neighbours {}; P({c}) = {probability:.2})",
                    name(*neighbours)
                )
            }
            ReasonKind::Boundary { left, from, to, probability } => format!(
                "likely {} -> {} boundary between images {left} and {} (P(change) = {probability:.2})",
                name(*from),
                name(*to),
                left + 1
            ),
            ReasonKind::Uncertain { first, last, .. } if first < last => {
                format!("uncertain stretch of {} images (images {first}-{last})", last - first + 1)
            }
            ReasonKind::Uncertain { likeliest: [(a, pa), (b, pb)], .. } => {
                format!("uncertain label (P({}) = {pa:.2}, P({}) = {pb:.2})", name(*a), name(*b))
            }
            ReasonKind::OnlyImage { state, probability } => format!(
                "the only image of its traverse (likely {}, P = {probability:.2})",
                name(*state)
            ),
            ReasonKind::Stretch { state, first, last, .. } if first < last => format!(
                "representative of a {} stretch of {} images (images {first}-{last})",
                name(*state),
                last - first + 1
            ),
            ReasonKind::Stretch { state, probability, .. } => format!(
                "likely {} (P = {probability:.2}), unlike the images beside it",
                name(*state)
            ),
        };
        one_line(&text)
    }
}

/// `q_t = P(X_t != X_{t+1} | C)` for `t = 0..T-1` (`T - 1` values), `0` where `t + 1` starts a
/// new traverse piece (`segment_starts`, as [`crate::hmm::Evidence::segment_starts`]; indices
/// at or beyond `T` are ignored). Each value is clamped to `[0, 1]`.
///
/// # Complexity
/// `O(T d^2)`.
pub fn change_probabilities(chain: &PosteriorChain, segment_starts: &[usize]) -> Vec<f64> {
    let d = chain.n_states();
    let mut starts = segment_starts.to_vec();
    starts.sort_unstable();
    (1..chain.len())
        .map(|t| {
            if starts.binary_search(&t).is_ok() {
                return 0.0;
            }
            let p = chain.pairwise(t);
            (1.0 - (0..d).map(|u| p[u * d + u]).sum::<f64>()).clamp(0.0, 1.0)
        })
        .collect()
}

/// The reason for every image of `selected` (any order, no duplicates), in ascending image
/// order, by the rules of the [module documentation](self). `classification` holds the onboard
/// classification of every image (a state index); `segment_starts` the images that begin a new
/// traverse piece.
///
/// # Errors
/// [`EvalError::Shape`] for a classification of the wrong length or outside the states, or a
/// segment start beyond the traverse; [`EvalError::Select`] for a selected image out of range
/// or listed twice.
///
/// # Complexity
/// `O(T d^2)` plus the length of each run found (at most `O(k T)`).
pub fn reasons(
    chain: &PosteriorChain,
    segment_starts: &[usize],
    classification: &[usize],
    selected: &[usize],
) -> Result<Vec<Reason>, EvalError> {
    let t_len = chain.len();
    let d = chain.n_states();
    if classification.len() != t_len {
        return Err(EvalError::Shape {
            what: "classification",
            expected: format!("one label per image ({t_len})"),
            got: format!("{} labels", classification.len()),
        });
    }
    if let Some((t, &c)) = classification.iter().enumerate().find(|(_, &c)| c >= d) {
        return Err(EvalError::Shape {
            what: "classification",
            expected: format!("state indices below {d}"),
            got: format!("{c} at image {t}"),
        });
    }
    if let Some(&s) = segment_starts.iter().find(|&&s| s >= t_len) {
        return Err(EvalError::Shape {
            what: "segment start",
            expected: format!("an image index < {t_len}"),
            got: s.to_string(),
        });
    }
    let mut sorted = selected.to_vec();
    sorted.sort_unstable();
    if let Some(&index) = sorted.iter().find(|&&s| s >= t_len) {
        return Err(SelectError::IndexOutOfRange { index, len: t_len }.into());
    }
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(SelectError::Duplicate(w[0]).into());
    }
    let mut starts: Vec<usize> = segment_starts.iter().copied().filter(|&s| s > 0).collect();
    starts.sort_unstable();
    starts.dedup();
    let view = View {
        chain,
        classification,
        change: change_probabilities(chain, &starts),
        entropy: chain.marginal_entropies(),
        likeliest: (0..t_len).map(|t| likeliest(chain.marginals().row(t))).collect(),
        uncertain: UNCERTAIN_FRACTION * (d as f64).log2(),
    };
    Ok(sorted
        .iter()
        .map(|&s| {
            let lo = starts.partition_point(|&x| x <= s).checked_sub(1).map_or(0, |i| starts[i]);
            let hi = starts.get(starts.partition_point(|&x| x <= s)).copied().unwrap_or(t_len);
            Reason { image: s, kind: view.reason(s, lo, hi) }
        })
        .collect())
}

/// What the rules read, per image.
struct View<'a> {
    chain: &'a PosteriorChain,
    classification: &'a [usize],
    change: Vec<f64>,
    entropy: Vec<f64>,
    likeliest: Vec<usize>,
    /// `UNCERTAIN_FRACTION * log2 d`.
    uncertain: f64,
}

impl View<'_> {
    /// The reason for image `s` of the piece `lo..hi`.
    fn reason(&self, s: usize, lo: usize, hi: usize) -> ReasonKind {
        let c = self.classification;
        let gamma = self.chain.marginals().row(s);
        if s > lo && s + 1 < hi && c[s - 1] == c[s + 1] && c[s - 1] != c[s] {
            return ReasonKind::IsolatedClassification {
                classified: c[s],
                neighbours: c[s - 1],
                probability: gamma[c[s]],
            };
        }
        let edges = [(s > lo).then(|| s - 1), (s + 1 < hi).then_some(s)];
        let mut edge: Option<(usize, f64)> = None;
        for t in edges.into_iter().flatten() {
            if edge.is_none_or(|(_, q)| self.change[t] > q) {
                edge = Some((t, self.change[t]));
            }
        }
        if let Some((left, probability)) = edge.filter(|e| e.1 >= BOUNDARY_PROBABILITY) {
            let (from, to) = self.direction(left);
            return ReasonKind::Boundary { left, from, to, probability };
        }
        let uncertain = |t: usize| self.entropy[t] >= self.uncertain;
        if self.chain.n_states() > 1 && uncertain(s) {
            let (first, last) = run(s, lo, hi, uncertain);
            let mut order: Vec<usize> = (0..gamma.len()).collect();
            order.sort_by(|&a, &b| gamma[b].total_cmp(&gamma[a]).then(a.cmp(&b)));
            let likeliest = [(order[0], gamma[order[0]]), (order[1], gamma[order[1]])];
            return ReasonKind::Uncertain { first, last, likeliest };
        }
        let state = self.likeliest[s];
        let probability = gamma[state];
        if hi - lo == 1 {
            return ReasonKind::OnlyImage { state, probability };
        }
        let (first, last) = run(s, lo, hi, |t| self.likeliest[t] == state);
        ReasonKind::Stretch { state, first, last, probability }
    }

    /// The most probable pair `u != v` of `P(X_t = u, X_{t+1} = v | C)` (ties to the first in
    /// row-major order).
    fn direction(&self, t: usize) -> (usize, usize) {
        let d = self.chain.n_states();
        let p = self.chain.pairwise(t + 1);
        let mut best = (0, 1.min(d - 1), f64::NEG_INFINITY);
        for u in 0..d {
            for v in (0..d).filter(|&v| v != u) {
                if p[u * d + v] > best.2 {
                    best = (u, v, p[u * d + v]);
                }
            }
        }
        (best.0, best.1)
    }
}

/// The longest run `first..=last` around `s` inside `lo..hi` on which `keep` holds (`keep(s)`
/// is assumed).
fn run(s: usize, lo: usize, hi: usize, keep: impl Fn(usize) -> bool) -> (usize, usize) {
    let mut first = s;
    while first > lo && keep(first - 1) {
        first -= 1;
    }
    let mut last = s;
    while last + 1 < hi && keep(last + 1) {
        last += 1;
    }
    (first, last)
}

/// The most probable state (ties to the lower index).
fn likeliest(p: &[f64]) -> usize {
    (0..p.len()).fold(0, |b, x| if p[x] > p[b] { x } else { b })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descriptions_in_plain_words() {
        let names = ["bedrock".to_string(), "sand".to_string()];
        let say = |kind| Reason { image: 3, kind }.describe(&names);
        assert_eq!(
            say(ReasonKind::IsolatedClassification { classified: 1, neighbours: 0, probability: 0.234 }),
            "isolated contrary classification (classified sand, neighbours bedrock; P(sand) = 0.23)"
        );
        assert_eq!(
            say(ReasonKind::Boundary { left: 34, from: 0, to: 1, probability: 0.931 }),
            "likely bedrock -> sand boundary between images 34 and 35 (P(change) = 0.93)"
        );
        assert_eq!(
            say(ReasonKind::Uncertain { first: 41, last: 46, likeliest: [(1, 0.5), (0, 0.5)] }),
            "uncertain stretch of 6 images (images 41-46)"
        );
        assert_eq!(
            say(ReasonKind::Uncertain { first: 3, last: 3, likeliest: [(1, 0.55), (0, 0.45)] }),
            "uncertain label (P(sand) = 0.55, P(bedrock) = 0.45)"
        );
        assert_eq!(
            say(ReasonKind::Stretch { state: 0, first: 10, last: 30, probability: 0.99 }),
            "representative of a bedrock stretch of 21 images (images 10-30)"
        );
        assert_eq!(
            say(ReasonKind::Stretch { state: 1, first: 3, last: 3, probability: 0.62 }),
            "likely sand (P = 0.62), unlike the images beside it"
        );
        assert_eq!(
            say(ReasonKind::OnlyImage { state: 7, probability: 0.9 }),
            "the only image of its traverse (likely ?, P = 0.90)"
        );
        let odd = ["a\nb".to_string(), "c".to_string()];
        let text = Reason { image: 0, kind: ReasonKind::OnlyImage { state: 0, probability: 1.0 } }
            .describe(&odd);
        assert!(!text.contains('\n'), "{text}");
    }
}
