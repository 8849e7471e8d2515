//! Colour maps and palettes, interpolated here from a handful of published anchor colours.

use plotters::style::RGBColor;

/// Viridis (matplotlib's default perceptually uniform sequential map), sampled at `i / 8`.
///
/// Source: the `viridis` table of matplotlib (van der Walt and Smith, 2015), rounded to 8 bits.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (0x44, 0x01, 0x54),
    (0x47, 0x2d, 0x7b),
    (0x3b, 0x52, 0x8b),
    (0x2c, 0x72, 0x8e),
    (0x21, 0x91, 0x8c),
    (0x28, 0xae, 0x80),
    (0x5e, 0xc9, 0x62),
    (0xad, 0xdc, 0x30),
    (0xfd, 0xe7, 0x25),
];

/// ColorBrewer `RdBu` (9 classes) reversed: blue below the centre, near-white at it, red above.
///
/// Source: C. Brewer, colorbrewer2.org, diverging scheme RdBu.
const BLUE_WHITE_RED: [(u8, u8, u8); 9] = [
    (0x21, 0x66, 0xac),
    (0x43, 0x93, 0xc3),
    (0x92, 0xc5, 0xde),
    (0xd1, 0xe5, 0xf0),
    (0xf7, 0xf7, 0xf7),
    (0xfd, 0xdb, 0xc7),
    (0xf4, 0xa5, 0x82),
    (0xd6, 0x60, 0x4d),
    (0xb2, 0x18, 0x2b),
];

/// Okabe-Ito colour-blind-safe palette, ordered so that the first two contrast most.
///
/// Source: M. Okabe and K. Ito, "Color Universal Design", 2008.
const STATES: [(u8, u8, u8); 8] = [
    (0x00, 0x72, 0xb2), // blue
    (0xe6, 0x9f, 0x00), // orange
    (0x00, 0x9e, 0x73), // bluish green
    (0xcc, 0x79, 0xa7), // reddish purple
    (0x56, 0xb4, 0xe9), // sky blue
    (0xd5, 0x5e, 0x00), // vermillion
    (0x99, 0x99, 0x99), // grey
    (0xf0, 0xe4, 0x42), // yellow (last: weakest on white)
];

/// The most states the traverse figure has distinct colours for.
pub(crate) const MAX_STATES: usize = STATES.len();

/// Colour of state `s` (`s < MAX_STATES`).
pub(crate) fn state(s: usize) -> RGBColor {
    let (r, g, b) = STATES[s % STATES.len()];
    RGBColor(r, g, b)
}

/// Grey for heat-map cells without data.
pub(crate) const NO_DATA: RGBColor = RGBColor(0xc8, 0xc8, 0xc8);
/// Darker grey for the cross drawn over cells without data.
pub(crate) const NO_DATA_MARK: RGBColor = RGBColor(0x80, 0x80, 0x80);

/// Which colour map a heat map uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Scale {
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

impl Scale {
    /// The value range the colour bar shows.
    pub(crate) fn range(&self) -> (f64, f64) {
        match *self {
            Scale::Sequential { lo, hi } => (lo, hi),
            Scale::Diverging { centre, half } => (centre - half, centre + half),
        }
    }

    /// Colour of a finite value (values outside the range are clamped to its ends).
    pub(crate) fn colour(&self, v: f64) -> RGBColor {
        let (lo, hi) = self.range();
        let u = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        match self {
            Scale::Sequential { .. } => interpolate(&VIRIDIS, u),
            Scale::Diverging { .. } => interpolate(&BLUE_WHITE_RED, u),
        }
    }
}

/// Piecewise-linear interpolation between equally spaced anchors, `u` clamped to `[0, 1]`.
fn interpolate(anchors: &[(u8, u8, u8)], u: f64) -> RGBColor {
    let u = if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) };
    let n = anchors.len() - 1;
    let pos = u * n as f64;
    let i = (pos.floor() as usize).min(n - 1);
    let f = pos - i as f64;
    let (a, b) = (anchors[i], anchors[i + 1]);
    let mix = |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Relative luminance (sRGB, ITU-R BT.709 weights on gamma-decoded channels), in `[0, 1]`.
pub(crate) fn luminance(c: RGBColor) -> f64 {
    let lin = |x: u8| {
        let x = f64::from(x) / 255.0;
        if x <= 0.04045 {
            x / 12.92
        } else {
            ((x + 0.055) / 1.055).powf(2.4)
        }
    };
    0.2126 * lin(c.0) + 0.7152 * lin(c.1) + 0.0722 * lin(c.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_midpoints_hit_the_anchors() {
        assert_eq!(interpolate(&VIRIDIS, 0.0), RGBColor(0x44, 0x01, 0x54));
        assert_eq!(interpolate(&VIRIDIS, 1.0), RGBColor(0xfd, 0xe7, 0x25));
        assert_eq!(interpolate(&VIRIDIS, 0.5), RGBColor(0x21, 0x91, 0x8c));
        assert_eq!(interpolate(&VIRIDIS, 7.0), RGBColor(0xfd, 0xe7, 0x25));
        assert_eq!(interpolate(&VIRIDIS, f64::NAN), RGBColor(0x44, 0x01, 0x54));
        let d = Scale::Diverging { centre: 1.0, half: 0.5 };
        assert_eq!(d.colour(1.0), RGBColor(0xf7, 0xf7, 0xf7));
        assert_eq!(d.colour(0.5), RGBColor(0x21, 0x66, 0xac));
        assert_eq!(d.colour(9.0), RGBColor(0xb2, 0x18, 0x2b));
    }

    #[test]
    fn viridis_luminance_increases() {
        let l: Vec<f64> =
            (0..=20).map(|i| luminance(interpolate(&VIRIDIS, i as f64 / 20.0))).collect();
        assert!(l.windows(2).all(|w| w[1] > w[0]), "{l:?}");
    }
}
