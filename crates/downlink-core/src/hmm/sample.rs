//! Drawing labelled sequences from a model (synthetic traverses for tests and studies).

use super::{Hmm, HmmError};
use rand::Rng;

/// A sequence drawn from an [`Hmm`]: the hidden labels `X_0..X_{T-1}` and the observed symbols
/// `Y_0..Y_{T-1}` (indices into [`Hmm::states`] and [`Hmm::symbols`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sample {
    /// Hidden state index per image, `X_t`.
    pub states: Vec<usize>,
    /// Observed symbol index per image, `Y_t`.
    pub symbols: Vec<usize>,
}

/// The longest traverse [`sample`] draws: 10^8 images (its two index vectors take 0.75 GiB
/// each). Longer requests are refused with [`HmmError::InvalidParameter`] before any memory is
/// allocated, instead of aborting the process when the allocation fails.
pub const MAX_SAMPLE_LENGTH: usize = 100_000_000;

/// Draws a sequence of `len` images from `hmm`:
///
/// ```text
/// X_0 ~ pi,    X_t | X_{t-1} = u ~ A(u, .),    Y_t | X_t = x ~ B(x, .).
/// ```
///
/// Each categorical draw uses exactly one `rng.gen::<f64>()` (a uniform `U` in `[0, 1)`) and
/// returns the first index whose cumulative probability exceeds `U`; if rounding leaves `U`
/// above the last cumulative sum, the last index with positive probability is returned, so a
/// zero-probability outcome is never drawn. Draws are taken in the order
/// `X_0, Y_0, X_1, Y_1, ...`, so a seeded generator gives the same sample on every platform, and
/// the first `k` images of a longer sample equal a sample of length `k` from the same seed.
///
/// # Errors
/// [`HmmError::NoEmission`] when the model has no emission matrix `B`;
/// [`HmmError::EmptySequence`] when `len == 0`; [`HmmError::InvalidParameter`] when
/// `len >` [`MAX_SAMPLE_LENGTH`].
///
/// # Complexity
/// `O(T (d + m))` time for `T = len`, `d` states and `m` symbols; `O(T)` memory.
///
/// ```
/// use downlink_core::hmm::{sample, Hmm};
/// use downlink_core::Matrix;
/// use rand::SeedableRng;
/// // A deterministic model: start in state 0, always switch, the classifier is always right.
/// // Every draw has one outcome of probability 1, so the sample is known whatever the seed.
/// let names = vec!["a".to_string(), "b".to_string()];
/// let swap = Matrix::from_rows(&[[0.0, 1.0], [1.0, 0.0]]).unwrap();
/// let eye = Matrix::from_rows(&[[1.0, 0.0], [0.0, 1.0]]).unwrap();
/// let hmm = Hmm::new(names.clone(), vec![1.0, 0.0], swap, Some((names, eye))).unwrap();
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
/// let s = sample(&hmm, 5, &mut rng).unwrap();
/// assert_eq!(s.states, vec![0, 1, 0, 1, 0]);
/// assert_eq!(s.symbols, s.states);
/// assert!(sample(&hmm, 0, &mut rng).is_err());
/// // Absurd lengths are refused before anything is allocated.
/// assert!(sample(&hmm, usize::MAX, &mut rng).unwrap_err().to_string().contains("at most"));
/// ```
pub fn sample<R: Rng + ?Sized>(hmm: &Hmm, len: usize, rng: &mut R) -> Result<Sample, HmmError> {
    let b = hmm.emission().ok_or(HmmError::NoEmission)?;
    if len == 0 {
        return Err(HmmError::EmptySequence);
    }
    if len > MAX_SAMPLE_LENGTH {
        return Err(HmmError::InvalidParameter {
            name: "length",
            reason: format!(
                "at most {MAX_SAMPLE_LENGTH} images can be drawn (two index vectors of {:.1} GiB \
                 each), got {len}",
                (MAX_SAMPLE_LENGTH * std::mem::size_of::<usize>()) as f64 / (1u64 << 30) as f64
            ),
        });
    }
    let a = hmm.transition();
    let mut states = Vec::with_capacity(len);
    let mut symbols = Vec::with_capacity(len);
    let mut x = categorical(hmm.initial(), rng);
    for t in 0..len {
        if t > 0 {
            x = categorical(a.row(x), rng);
        }
        states.push(x);
        symbols.push(categorical(b.row(x), rng));
    }
    Ok(Sample { states, symbols })
}

/// One categorical draw from `p` (a validated, non-empty probability row), using one uniform.
fn categorical<R: Rng + ?Sized>(p: &[f64], rng: &mut R) -> usize {
    let u: f64 = rng.gen();
    let mut cum = 0.0;
    for (i, &pi) in p.iter().enumerate() {
        cum += pi;
        if pi > 0.0 && u < cum {
            return i;
        }
    }
    // Rounding (row sums are only 1 within tolerance): the last outcome that can occur.
    p.iter().rposition(|&pi| pi > 0.0).unwrap_or(p.len().saturating_sub(1))
}
