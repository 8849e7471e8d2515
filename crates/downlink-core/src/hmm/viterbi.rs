use super::{Evidence, Hmm, HmmError};

/// The most probable hidden sequence `argmax_x P(X = x | C)` and its log-probability.
#[derive(Debug, Clone, PartialEq)]
pub struct ViterbiPath {
    /// State index per image.
    pub states: Vec<usize>,
    /// `ln P(X = path, C)` in nats.
    pub log_joint: f64,
}

/// Viterbi decoding in the log domain:
///
/// ```text
/// delta_0(x) = ln pi(x) + ln e_0(x),
/// delta_t(v) = ln e_t(v) + max_u [delta_{t-1}(u) + ln A(u, v)],
/// ```
///
/// with back-pointers; ties go to the lowest state index. Zero probabilities are `-inf`, never
/// NaN.
///
/// # Errors
/// [`HmmError::ImpossibleEvidence`] when every path has probability zero.
///
/// # Complexity
/// `O(T d^2)` time, `O(T d)` memory.
///
/// ```
/// use downlink_core::hmm::{viterbi, Evidence, Hmm};
/// let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
/// // A single contrary reading inside a run is smoothed away: one flip of the classifier
/// // (0.1) is likelier than two unit changes (0.1 * 0.1).
/// let ev = Evidence::from_symbols(&hmm, &[0, 0, 1, 0, 0]).unwrap();
/// assert_eq!(viterbi(&hmm, &ev).unwrap().states, vec![0, 0, 0, 0, 0]);
/// ```
pub fn viterbi(hmm: &Hmm, ev: &Evidence) -> Result<ViterbiPath, HmmError> {
    let d = hmm.n_states();
    let t_len = ev.len();
    if t_len == 0 {
        return Err(HmmError::EmptySequence);
    }
    let ln = |p: f64| if p > 0.0 { p.ln() } else { f64::NEG_INFINITY };
    let log_a: Vec<f64> = (0..d * d).map(|i| ln(hmm.transition().get(i / d, i % d))).collect();
    // Into an image that starts a new traverse: ln pi(v) from every u.
    let log_reset: Vec<f64> = (0..d * d).map(|i| ln(hmm.initial()[i % d])).collect();
    let mut delta: Vec<f64> = (0..d).map(|x| ln(hmm.initial()[x]) + ln(ev.at(0, x))).collect();
    let mut next = vec![0.0; d];
    let mut back = vec![0u32; t_len * d];
    check(&delta, 0)?;
    for t in 1..t_len {
        let log_a = if ev.starts_segment(t) { &log_reset } else { &log_a };
        for v in 0..d {
            let mut best = f64::NEG_INFINITY;
            let mut arg = 0;
            for u in 0..d {
                let s = delta[u] + log_a[u * d + v];
                if s > best {
                    best = s;
                    arg = u;
                }
            }
            next[v] = best + ln(ev.at(t, v));
            back[t * d + v] = arg as u32;
        }
        std::mem::swap(&mut delta, &mut next);
        check(&delta, t)?;
    }
    let mut last = 0;
    for x in 1..d {
        if delta[x] > delta[last] {
            last = x;
        }
    }
    let log_joint = delta[last] + ev.log_scale();
    let mut states = vec![0; t_len];
    states[t_len - 1] = last;
    for t in (1..t_len).rev() {
        states[t - 1] = back[t * d + states[t]] as usize;
    }
    Ok(ViterbiPath { states, log_joint })
}

fn check(delta: &[f64], t: usize) -> Result<(), HmmError> {
    if delta.iter().all(|v| *v == f64::NEG_INFINITY) {
        Err(HmmError::ImpossibleEvidence { t })
    } else {
        Ok(())
    }
}
