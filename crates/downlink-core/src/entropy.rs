//! Shannon entropy in bits, with the convention `0 log 0 = 0`.

/// `H(p) = -sum_i p_i log2 p_i` in bits. Entries `<= 0` contribute nothing (so tiny negative
/// rounding residue never produces a NaN).
///
/// ```
/// use approx::assert_abs_diff_eq;
/// assert_abs_diff_eq!(downlink_core::entropy::entropy_bits(&[0.5, 0.5]), 1.0, epsilon = 1e-15);
/// assert_abs_diff_eq!(downlink_core::entropy::entropy_bits(&[1.0, 0.0]), 0.0, epsilon = 1e-15);
/// ```
#[inline]
pub fn entropy_bits(p: &[f64]) -> f64 {
    let mut h = 0.0;
    for &x in p {
        if x > 0.0 {
            h -= x * x.log2();
        }
    }
    h
}

/// `-p log2 p` for one probability (0 for `p <= 0`).
#[inline]
pub fn plogp_bits(p: f64) -> f64 {
    if p > 0.0 {
        -p * p.log2()
    } else {
        0.0
    }
}
