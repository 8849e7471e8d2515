//! The size of an MR8 vector and its Weber contrast normalisation (Varma and Zisserman 2005,
//! after Malik et al. 2001). A leaf: the MR8 pipeline ([`super::mr8`]) and the vectorised
//! block loops of the FFT convolution (`product`) both use it, and it uses neither.

/// Number of MR8 values per pixel.
pub const MR8_CHANNELS: usize = 8;

/// The constant `L_0 = 0.03` of the Weber contrast normalisation `F log(1 + L / L_0) / L`.
pub const WEBER_L0: f64 = 0.03;

/// The Weber contrast normalisation of one response vector, in place:
/// `F <- F log(1 + L / 0.03) / L` with `L = ||F||_2`; a zero vector stays zero.
///
/// # Complexity
/// `O(len)`.
///
/// # References
/// Varma and Zisserman, IJCV 2005, section 2.1; Malik et al., IJCV 2001.
///
/// ```
/// use downlink_texture::texture::contrast_normalise;
/// let mut f = [3.0, 4.0]; // L = 5
/// contrast_normalise(&mut f);
/// let norm = (f[0] * f[0] + f[1] * f[1]).sqrt();
/// approx::assert_abs_diff_eq!(norm, (1.0 + 5.0 / 0.03f64).ln(), epsilon = 1e-12);
/// approx::assert_abs_diff_eq!(f[0] / f[1], 0.75, epsilon = 1e-15); // direction kept
/// ```
pub fn contrast_normalise(f: &mut [f64]) {
    let l = f.iter().map(|v| v * v).sum::<f64>().sqrt();
    if l > 0.0 {
        let k = weber_factor(l);
        f.iter_mut().for_each(|v| *v *= k);
    } else {
        f.fill(0.0);
    }
}

/// `log(1 + L / 0.03) / L`, for `L > 0`.
#[inline]
pub(crate) fn weber_factor(l: f64) -> f64 {
    weber_log(l / WEBER_L0) / l
}

/// `ln(1 + x)`: directly for `x >= 0.01` (accurate to 1e-14 relative there, and faster than
/// `ln_1p`), by `ln_1p` below.
#[inline]
pub(crate) fn weber_log(x: f64) -> f64 {
    if x < 0.01 {
        x.ln_1p()
    } else {
        (1.0 + x).ln()
    }
}
