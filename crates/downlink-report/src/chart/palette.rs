//! Colours of every picture: one colour per state (Okabe-Ito), the sequential (viridis) and
//! diverging (blue-white-red) maps of the heat maps, and the greys of text, axes and marks.

use std::fmt;

/// An sRGB colour, 8 bits per channel. Displays as `#rrggbb`.
///
/// ```
/// use downlink_report::chart::palette::{state, Rgb};
/// assert_eq!(state(0).to_string(), "#0072b2");
/// // BT.709 weights sum to 1: white has luminance 1.
/// assert!((Rgb(255, 255, 255).luminance() - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl fmt::Display for Rgb {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

impl Rgb {
    /// Relative luminance in `[0, 1]` (sRGB channels gamma-decoded, ITU-R BT.709 weights).
    pub fn luminance(self) -> f64 {
        let lin = |x: u8| {
            let x = f64::from(x) / 255.0;
            if x <= 0.04045 {
                x / 12.92
            } else {
                ((x + 0.055) / 1.055).powf(2.4)
            }
        };
        0.2126 * lin(self.0) + 0.7152 * lin(self.1) + 0.0722 * lin(self.2)
    }
}

/// Okabe-Ito colour-blind-safe palette, ordered so that the first two contrast most.
///
/// Source: M. Okabe and K. Ito, "Color Universal Design", 2008.
pub const STATES: [Rgb; 8] = [
    Rgb(0x00, 0x72, 0xb2), // blue
    Rgb(0xe6, 0x9f, 0x00), // orange
    Rgb(0x00, 0x9e, 0x73), // bluish green
    Rgb(0xcc, 0x79, 0xa7), // reddish purple
    Rgb(0x56, 0xb4, 0xe9), // sky blue
    Rgb(0xd5, 0x5e, 0x00), // vermillion
    Rgb(0x99, 0x99, 0x99), // grey
    Rgb(0xf0, 0xe4, 0x42), // yellow (last: weakest on white)
];

/// The most states with distinct colours.
pub const MAX_STATES: usize = STATES.len();

/// Colour of state `s` (the palette repeats beyond [`MAX_STATES`]).
pub fn state(s: usize) -> Rgb {
    STATES[s % STATES.len()]
}

/// Text and strong lines.
pub const INK: Rgb = Rgb(0x1f, 0x23, 0x28);
/// Secondary text, axes, the entropy after the return, the picks of other methods.
pub const MUTED: Rgb = Rgb(0x57, 0x60, 0x6a);
/// Returned images (frames, markers, lines): near-black, outside the state palette.
pub const RETURNED: Rgb = Rgb(0x11, 0x11, 0x11);
/// A mark whose state is not known (soft evidence, missing truth) and guide lines of rows.
pub const UNKNOWN: Rgb = Rgb(0xd9, 0xd9, 0xd9);
/// Background of a track.
pub const TRACK: Rgb = Rgb(0xf6, 0xf8, 0xfa);
/// The entropy before the return.
pub const BEFORE: Rgb = Rgb(0xc5, 0xcc, 0xd3);
/// Novel images on the novelty track (above its dashed line), outside the state palette.
pub const NOVEL: Rgb = Rgb(0x3b, 0x3b, 0x3b);
/// Dashed grid lines.
pub const GRID: Rgb = Rgb(0xd8, 0xde, 0xe4);
/// Heat-map cells without data.
pub const NO_DATA: Rgb = Rgb(0xc8, 0xc8, 0xc8);
/// The cross drawn over cells without data.
pub const NO_DATA_MARK: Rgb = Rgb(0x80, 0x80, 0x80);
/// White.
pub const WHITE: Rgb = Rgb(0xff, 0xff, 0xff);

/// Viridis (matplotlib's default perceptually uniform sequential map), sampled at `i / 8`.
///
/// Source: the `viridis` table of matplotlib (van der Walt and Smith, 2015), rounded to 8 bits.
const VIRIDIS: [Rgb; 9] = [
    Rgb(0x44, 0x01, 0x54),
    Rgb(0x47, 0x2d, 0x7b),
    Rgb(0x3b, 0x52, 0x8b),
    Rgb(0x2c, 0x72, 0x8e),
    Rgb(0x21, 0x91, 0x8c),
    Rgb(0x28, 0xae, 0x80),
    Rgb(0x5e, 0xc9, 0x62),
    Rgb(0xad, 0xdc, 0x30),
    Rgb(0xfd, 0xe7, 0x25),
];

/// ColorBrewer `RdBu` (9 classes) reversed: blue below the centre, near-white at it, red above.
///
/// Source: C. Brewer, colorbrewer2.org, diverging scheme RdBu.
const BLUE_WHITE_RED: [Rgb; 9] = [
    Rgb(0x21, 0x66, 0xac),
    Rgb(0x43, 0x93, 0xc3),
    Rgb(0x92, 0xc5, 0xde),
    Rgb(0xd1, 0xe5, 0xf0),
    Rgb(0xf7, 0xf7, 0xf7),
    Rgb(0xfd, 0xdb, 0xc7),
    Rgb(0xf4, 0xa5, 0x82),
    Rgb(0xd6, 0x60, 0x4d),
    Rgb(0xb2, 0x18, 0x2b),
];

/// Viridis at `u` in `[0, 1]` (clamped; NaN is 0), interpolated linearly between anchors.
///
/// ```
/// use downlink_report::chart::palette::{viridis, Rgb};
/// // The ends and the midpoint are anchors of matplotlib's table.
/// assert_eq!(viridis(0.0), Rgb(0x44, 0x01, 0x54));
/// assert_eq!(viridis(0.5), Rgb(0x21, 0x91, 0x8c));
/// assert_eq!(viridis(7.0), Rgb(0xfd, 0xe7, 0x25));
/// ```
pub fn viridis(u: f64) -> Rgb {
    interpolate(&VIRIDIS, u)
}

/// Blue-white-red at `u` in `[0, 1]` (clamped; NaN is 0): white at `0.5`.
pub fn diverging(u: f64) -> Rgb {
    interpolate(&BLUE_WHITE_RED, u)
}

/// Piecewise-linear interpolation between equally spaced anchors, `u` clamped to `[0, 1]`.
fn interpolate(anchors: &[Rgb; 9], u: f64) -> Rgb {
    let u = if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) };
    let n = anchors.len() - 1;
    let pos = u * n as f64;
    let i = (pos.floor() as usize).min(n - 1);
    let f = pos - i as f64;
    let (a, b) = (anchors[i], anchors[i + 1]);
    let mix = |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * f).round() as u8;
    Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The colour map of a heat map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColourScale {
    /// Viridis over `[lo, hi]`.
    Sequential {
        /// Value at the dark end.
        lo: f64,
        /// Value at the bright end.
        hi: f64,
    },
    /// Blue-white-red, white at `centre`, saturated at `centre -/+ half`.
    Diverging {
        /// Value drawn white.
        centre: f64,
        /// Distance from the centre to the saturated ends (> 0).
        half: f64,
    },
}

impl ColourScale {
    /// The value range the colour bar shows.
    pub fn range(&self) -> (f64, f64) {
        match *self {
            ColourScale::Sequential { lo, hi } => (lo, hi),
            ColourScale::Diverging { centre, half } => (centre - half, centre + half),
        }
    }

    /// Colour of a value (values outside the range take the colour of its ends).
    ///
    /// ```
    /// use downlink_report::chart::palette::{ColourScale, Rgb};
    /// let d = ColourScale::Diverging { centre: 1.0, half: 0.5 };
    /// // ColorBrewer RdBu: near-white at the centre, its darkest blue and red at the ends.
    /// assert_eq!(d.colour(1.0), Rgb(0xf7, 0xf7, 0xf7));
    /// assert_eq!(d.colour(0.5), Rgb(0x21, 0x66, 0xac));
    /// assert_eq!(d.colour(9.0), Rgb(0xb2, 0x18, 0x2b));
    /// ```
    pub fn colour(&self, v: f64) -> Rgb {
        let (lo, hi) = self.range();
        let u = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        match self {
            ColourScale::Sequential { .. } => viridis(u),
            ColourScale::Diverging { .. } => diverging(u),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_luminance_increases() {
        let l: Vec<f64> = (0..=20).map(|i| viridis(i as f64 / 20.0).luminance()).collect();
        assert!(l.windows(2).all(|w| w[1] > w[0]), "{l:?}");
        assert_eq!(viridis(f64::NAN), Rgb(0x44, 0x01, 0x54));
    }
}
