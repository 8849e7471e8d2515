//! Resource limits shared by every front end (the command line, Python): work and memory a call
//! would need, estimated from its sizes and refused **before** anything is allocated or computed.
//!
//! Each check is `O(1)` (or `O(number of model sizes tried)`) and returns a [`LimitError`] whose
//! message gives the estimate, the formula it came from and the limit, so a caller sees one line
//! saying what to change. The limits are generous for the problems the method is for (a traverse
//! of 10^6 images on 3 states passes every check) and stop the inputs that would exhaust the
//! machine instead (a 10^12-symbol alphabet, a 4,096-state chain over 10^5 images).
//!
//! ```
//! use downlink_core::limits::{self, Work};
//! assert!(limits::check_chain_memory(1_000_000, 3).is_ok());
//! let err = limits::check_chain_memory(100_000, 200).unwrap_err();
//! assert!(err.to_string().starts_with("100000 images on 200 states need 29.8 GiB"));
//! assert!(limits::check_selection_work(5_000, 1024, Work::Select).is_err());
//! assert_eq!(limits::human_bytes(1536), "1.5 KiB");
//! ```

use thiserror::Error;

/// Largest posterior chain: its `T - 1` kernels of `d x d` values (`8 (T - 1) d^2` bytes).
pub const MAX_CHAIN_BYTES: u64 = 1 << 30;

/// Most multiply-adds a selection or an evaluation may need on models with more than 4 states
/// (about 10-20 s on one core).
pub const MAX_SELECTION_WORK: f64 = 2e10;

/// Most hidden states Baum-Welch estimates.
pub const MAX_FIT_STATES: usize = 64;
/// Most restarts of Baum-Welch.
pub const MAX_FIT_RESTARTS: usize = 1000;
/// Most iterations of one Baum-Welch run.
pub const MAX_FIT_ITER: usize = 100_000;
/// Largest `restarts x max_iter x T x sum of d^2` over the numbers of states tried: the
/// forward-backward passes Baum-Welch may run (5 restarts x 500 iterations on 10,000 images
/// with 3 states is 2.3e8).
pub const MAX_FIT_WORK: f64 = 3e9;
/// Most cells of a model's matrices (`d^2 + d m` for `d` states and `m` symbols): 2^26 cells
/// are 512 MiB of `f64`.
pub const MAX_MODEL_CELLS: u128 = 1 << 26;

/// A call refused because of its size.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LimitError {
    /// The posterior chain would exceed [`MAX_CHAIN_BYTES`].
    #[error(
        "{images} images on {states} states need {} for the posterior chain \
         (8 (T - 1) d^2 bytes), above the limit of {}; split the traverse or use fewer states",
        human_bytes(*bytes), human_bytes(MAX_CHAIN_BYTES)
    )]
    ChainMemory {
        /// Traverse length `T`.
        images: usize,
        /// States `d`.
        states: usize,
        /// `8 (T - 1) d^2`.
        bytes: u64,
    },
    /// Selection or evaluation work above [`MAX_SELECTION_WORK`].
    #[error(
        "{} {images} images on {states} states needs about {work:.1e} multiply-adds ({}), \
         above the limit of {MAX_SELECTION_WORK:.0e}; use fewer states or a shorter traverse",
        kind.verb(), kind.formula()
    )]
    SelectionWork {
        /// What the work is for.
        kind: Work,
        /// Traverse length `T`.
        images: usize,
        /// States `d`.
        states: usize,
        /// The estimate.
        work: f64,
    },
    /// One Baum-Welch parameter above its bound.
    #[error("Baum-Welch: at most {limit} {what}, got {got}")]
    FitParameter {
        /// `hidden states`, `restarts` or `iterations`.
        what: &'static str,
        /// The bound.
        limit: usize,
        /// The value given.
        got: usize,
    },
    /// Baum-Welch work above [`MAX_FIT_WORK`].
    #[error(
        "Baum-Welch on {images} images: restarts x max-iter x images x states^2 = {work:.3e} \
         exceeds the bound {MAX_FIT_WORK:.0e}; use fewer restarts, iterations or states"
    )]
    FitWork {
        /// Images over all sequences.
        images: usize,
        /// The estimate.
        work: f64,
    },
    /// A model with more cells than [`MAX_MODEL_CELLS`].
    #[error(
        "a model of {states} states and {symbols} symbols has {cells} matrix cells \
         (d^2 + d m), above the limit of {MAX_MODEL_CELLS}; use fewer symbols or states"
    )]
    ModelSize {
        /// States `d`.
        states: usize,
        /// Symbols `m`.
        symbols: u128,
        /// `d^2 + d m`.
        cells: u128,
    },
}

/// What a selection-work estimate is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Work {
    /// Choosing a subset: segment costs or greedy steps, `T min(T, 1024) d^3 / 2`.
    Select,
    /// Scoring a given subset: `T d^3`.
    Evaluate,
}

impl Work {
    fn verb(self) -> &'static str {
        match self {
            Work::Select => "selecting from",
            Work::Evaluate => "evaluating",
        }
    }

    fn formula(self) -> &'static str {
        match self {
            Work::Select => "T min(T, 1024) d^3 / 2",
            Work::Evaluate => "T d^3",
        }
    }
}

/// Refuses a traverse of `images` on `states` whose posterior chain would exceed
/// [`MAX_CHAIN_BYTES`].
///
/// # Errors
/// [`LimitError::ChainMemory`].
pub fn check_chain_memory(images: usize, states: usize) -> Result<(), LimitError> {
    let bytes = (images.saturating_sub(1) as u64)
        .saturating_mul((states as u64).saturating_mul(states as u64))
        .saturating_mul(8);
    if bytes > MAX_CHAIN_BYTES {
        return Err(LimitError::ChainMemory { images, states, bytes });
    }
    Ok(())
}

/// Refuses a selection or an evaluation on more than 4 states above [`MAX_SELECTION_WORK`].
/// Models of 2-4 states take the fixed-size routes (rows that stop once the chain forgets, the
/// banded route beyond the memory limit) and are not limited here.
///
/// # Errors
/// [`LimitError::SelectionWork`].
pub fn check_selection_work(images: usize, states: usize, kind: Work) -> Result<(), LimitError> {
    if states <= 4 {
        return Ok(());
    }
    let (t, d3) = (images as f64, (states as f64).powi(3));
    let work = match kind {
        Work::Select => t * t.min(1024.0) * d3 / 2.0,
        Work::Evaluate => t * d3,
    };
    if work > MAX_SELECTION_WORK {
        return Err(LimitError::SelectionWork { kind, images, states, work });
    }
    Ok(())
}

/// The sizes of a Baum-Welch run, checked by [`check_baum_welch`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FitSize {
    /// The numbers of states tried (one for a plain fit, `1..=max` for a model-size search).
    pub states: Vec<usize>,
    /// Restarts per number of states.
    pub restarts: usize,
    /// Iterations per run.
    pub max_iter: usize,
    /// Images over all sequences.
    pub images: usize,
    /// Symbols of the alphabet.
    pub symbols: usize,
}

/// Refuses a Baum-Welch run beyond [`MAX_FIT_STATES`], [`MAX_FIT_RESTARTS`], [`MAX_FIT_ITER`],
/// [`MAX_MODEL_CELLS`] or [`MAX_FIT_WORK`].
///
/// # Errors
/// [`LimitError::FitParameter`], [`LimitError::ModelSize`] or [`LimitError::FitWork`].
pub fn check_baum_welch(size: &FitSize) -> Result<(), LimitError> {
    let most = size.states.iter().copied().max().unwrap_or(0);
    for (what, limit, got) in [
        ("hidden states", MAX_FIT_STATES, most),
        ("restarts", MAX_FIT_RESTARTS, size.restarts),
        ("iterations", MAX_FIT_ITER, size.max_iter),
    ] {
        if got > limit {
            return Err(LimitError::FitParameter { what, limit, got });
        }
    }
    check_model_size(most, size.symbols as u128)?;
    let squares: f64 = size.states.iter().map(|&d| (d * d) as f64).sum();
    let work =
        size.restarts.max(1) as f64 * size.max_iter.max(1) as f64 * size.images as f64 * squares;
    if work > MAX_FIT_WORK {
        return Err(LimitError::FitWork { images: size.images, work });
    }
    Ok(())
}

/// Refuses a model of `states` and `symbols` whose matrices exceed [`MAX_MODEL_CELLS`].
///
/// # Errors
/// [`LimitError::ModelSize`].
pub fn check_model_size(states: usize, symbols: u128) -> Result<(), LimitError> {
    let d = states as u128;
    let cells = d.saturating_mul(d).saturating_add(d.saturating_mul(symbols));
    if cells > MAX_MODEL_CELLS {
        return Err(LimitError::ModelSize { states, symbols, cells });
    }
    Ok(())
}

/// Bytes as a short figure in the largest binary unit that keeps it at 1 or more (B, KiB, MiB,
/// GiB, TiB), one decimal: `human_bytes(3 << 29) == "1.5 GiB"`, `human_bytes(12) == "12 B"`.
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if bytes < 1024 {
        return format!("{bytes} B");
    }
    let mut v = bytes as f64 / 1024.0;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    format!("{v:.1} {}", UNITS[unit])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_figures_name_their_unit() {
        assert_eq!(human_bytes(0), "0 B");
        assert_eq!(human_bytes(1023), "1023 B");
        assert_eq!(human_bytes(64 << 10), "64.0 KiB");
        assert_eq!(human_bytes(2 << 30), "2.0 GiB");
        assert_eq!(human_bytes(5 << 40), "5.0 TiB");
    }

    #[test]
    fn chain_memory_is_refused_above_the_limit_only() {
        // 8 (T - 1) d^2 = 2^30 exactly passes; one image more does not.
        assert!(check_chain_memory((1 << 21) + 1, 8).is_ok());
        let e = check_chain_memory((1 << 21) + 2, 8).unwrap_err();
        assert!(e.to_string().contains("above the limit of 1.0 GiB"), "{e}");
        assert!(check_chain_memory(usize::MAX, usize::MAX).is_err());
    }

    #[test]
    fn fit_sizes_name_the_parameter() {
        let ok =
            FitSize { states: vec![3], restarts: 5, max_iter: 500, images: 10_000, symbols: 3 };
        assert!(check_baum_welch(&ok).is_ok());
        let e = check_baum_welch(&FitSize { restarts: 1001, ..ok.clone() }).unwrap_err();
        assert_eq!(e.to_string(), "Baum-Welch: at most 1000 restarts, got 1001");
        let e = check_baum_welch(&FitSize { symbols: 1 << 30, ..ok.clone() }).unwrap_err();
        assert!(matches!(e, LimitError::ModelSize { .. }), "{e}");
        let e = check_baum_welch(&FitSize { images: 10_000_000, ..ok }).unwrap_err();
        assert!(matches!(e, LimitError::FitWork { .. }), "{e}");
    }

    #[test]
    fn selection_work_spares_small_models() {
        assert!(check_selection_work(10_000_000, 4, Work::Select).is_ok());
        assert!(check_selection_work(5_000, 1024, Work::Select).is_err());
        assert!(check_selection_work(5_000, 64, Work::Evaluate).is_ok());
    }
}
