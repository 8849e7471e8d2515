//! The isotropic bivariate normal over polygons: Owen's T function and the edge terms of
//! the signed-triangle decomposition.
//!
//! For a point `p`, the Gaussian `N(p, sigma^2 I)` and a directed edge `a -> b` whose line
//! lies at distance `h` from `p`, the signed mass of the triangle `(p, a, b)` in polar
//! coordinates around `p` is
//!
//! ```text
//! M(p, a, b) = 1/(2 pi) * integral over theta from theta_a to theta_b of
//!              (1 - exp(-r(theta)^2 / (2 sigma^2))) d theta,   r(theta) = h / cos(theta - theta0)
//!            = (theta_b - theta_a) / (2 pi) - [T(h/sigma, t_b) - T(h/sigma, t_a)],
//! ```
//!
//! with `theta0` the direction of the foot of the perpendicular, `t = s / h` for `s` the
//! signed position of `a` or `b` along the line from that foot, and Owen's
//!
//! ```text
//! T(h, a) = 1/(2 pi) * integral from 0 to a of exp(-h^2 (1 + x^2) / 2) / (1 + x^2) dx
//!         = 1/(2 pi) * integral from 0 to atan(a) of exp(-h^2 / (2 cos^2 theta)) d theta.
//! ```
//!
//! [`edge_term`] is the bracket. Summed over a closed ring the angles add up to `2 pi` times
//! the winding number, so the mass inside the ring is `winding - sum of edge terms`; an edge
//! farther than `K sigma` from `p` has a term below `exp(-K^2 / 2) / 2` (`1e-22` at `K = 10`),
//! which is how far edges are pruned.
//!
//! Owen's T is evaluated for `a <= 1` by 20-point Gauss–Legendre quadrature, on the angle
//! when `h <= 1` and, when `h > 1`, on `y = h x` in pieces of unit length up to `y = 12`
//! (the integrand is a unit Gaussian times a smooth factor); for `a > 1` through
//! `T(h, a) = [Phi(h) Q(a h) + Phi(a h) Q(h)] / 2 - T(a h, 1/a)`, `Q = 1 - Phi`. Each value
//! is accurate to about `1e-16` absolute (tested against `T(h, 1) = Phi(h) Q(h) / 2` and
//! `T(0, a) = atan(a) / (2 pi)`).

use std::f64::consts::{FRAC_1_SQRT_2, PI};
use std::sync::OnceLock;

/// Number of Gauss–Legendre nodes per interval.
const NODES: usize = 20;

/// Gauss–Legendre nodes on `[-1, 1]` and their weights.
fn rule() -> &'static ([f64; NODES], [f64; NODES]) {
    static RULE: OnceLock<([f64; NODES], [f64; NODES])> = OnceLock::new();
    RULE.get_or_init(gauss_legendre::<NODES>)
}

/// The `N`-point Gauss–Legendre rule, by Newton's method on the Legendre polynomial.
fn gauss_legendre<const N: usize>() -> ([f64; N], [f64; N]) {
    let mut x = [0.0; N];
    let mut w = [0.0; N];
    let n = N as f64;
    for i in 0..N.div_ceil(2) {
        let mut z = (PI * (i as f64 + 0.75) / (n + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // Legendre P_N(z) and P_{N-1}(z) by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=N {
                let k = k as f64;
                let p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n * (z * p1 - p0) / (z * z - 1.0);
            let step = p1 / dp;
            z -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        let weight = 2.0 / ((1.0 - z * z) * dp * dp);
        x[i] = -z;
        x[N - 1 - i] = z;
        w[i] = weight;
        w[N - 1 - i] = weight;
    }
    (x, w)
}

/// `integral from lo to hi of f` by the 20-point rule.
fn quad(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let (x, w) = rule();
    let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    half * x.iter().zip(w).map(|(&xi, &wi)| wi * f(mid + half * xi)).sum::<f64>()
}

/// The standard normal distribution function `Phi(x)`.
///
/// ```
/// let p = downlink_map::gauss::normal_cdf(1.5);
/// assert!((p - 0.933_192_798_731_142).abs() < 1e-15);
/// ```
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x * FRAC_1_SQRT_2)
}

/// `Q(x) = 1 - Phi(x)`, without cancellation for large `x`.
fn normal_sf(x: f64) -> f64 {
    0.5 * libm::erfc(x * FRAC_1_SQRT_2)
}

/// Owen's T function `T(h, a)` (see the module docs), for any finite `h` and any `a`
/// (`a = ±inf` included: `T(h, inf) = Q(|h|) / 2`).
///
/// ```
/// use downlink_map::gauss::{normal_cdf, owen_t};
/// let h: f64 = 0.7;
/// let want = 0.5 * normal_cdf(h) * (1.0 - normal_cdf(h));
/// assert!((owen_t(h, 1.0) - want).abs() < 1e-16);
/// assert!((owen_t(0.0, 2.0) - 2f64.atan() / (2.0 * std::f64::consts::PI)).abs() < 1e-16);
/// ```
pub fn owen_t(h: f64, a: f64) -> f64 {
    let h = h.abs();
    if a < 0.0 {
        return -owen_t(h, -a);
    }
    if a == 0.0 || a.is_nan() || h.is_nan() {
        return 0.0;
    }
    if h == 0.0 {
        return a.atan() / (2.0 * PI);
    }
    if a <= 1.0 {
        return owen_t_small(h, a);
    }
    let ah = a * h;
    let reflected = 0.5 * (normal_cdf(h) * normal_sf(ah) + normal_cdf(ah) * normal_sf(h));
    reflected - owen_t_small(ah, 1.0 / a)
}

/// `T(h, a)` for `h > 0` and `0 <= a <= 1`.
fn owen_t_small(h: f64, a: f64) -> f64 {
    if a == 0.0 || h > 40.0 || h.is_infinite() {
        return 0.0;
    }
    if h <= 1.0 {
        t_on_angle(h, a)
    } else {
        t_on_scaled(h, a)
    }
}

/// `T(h, a)` by quadrature on the angle: `1/(2 pi) * integral from 0 to atan(a) of
/// exp(-h^2 (1 + tan^2 theta) / 2)`, smooth for small `h`.
fn t_on_angle(h: f64, a: f64) -> f64 {
    let f = |theta: f64| {
        let t = theta.tan();
        (-0.5 * h * h * (1.0 + t * t)).exp()
    };
    quad(0.0, a.atan(), f) / (2.0 * PI)
}

/// `T(h, a)` by quadrature on `y = h x`: `exp(-h^2/2) / (2 pi) * integral from 0 to a h of
/// exp(-y^2/2) h / (h^2 + y^2) dy`, in pieces of unit length up to `y = 12`, for `h > 1`
/// (the poles at `y = ±i h` stay a unit away from every piece).
fn t_on_scaled(h: f64, a: f64) -> f64 {
    let top = (a * h).min(12.0);
    let g = |y: f64| (-0.5 * y * y).exp() * h / (h * h + y * y);
    let pieces = top.ceil().max(1.0) as usize;
    let width = top / pieces as f64;
    let sum: f64 = (0..pieces).map(|i| quad(i as f64 * width, (i + 1) as f64 * width, g)).sum();
    (-0.5 * h * h).exp() * sum / (2.0 * PI)
}

/// The edge term of the directed edge `a -> b` seen from `p` under `N(p, sigma^2 I)`,
/// `sigma > 0`:
/// `1/(2 pi) * integral over the swept angle (signed, positive counter-clockwise) of
/// exp(-r(theta)^2 / (2 sigma^2))`. Zero when `p` lies on the edge's line (the edge sweeps
/// no angle, or, when `p` is on the edge itself, is left to the caller).
///
/// The signed Gaussian mass of the triangle `(p, a, b)` is the swept angle over `2 pi` minus
/// this term.
pub fn edge_term(p: [f64; 2], a: [f64; 2], b: [f64; 2], sigma: f64) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len = d[0].hypot(d[1]);
    if len == 0.0 {
        return 0.0;
    }
    let pa = [a[0] - p[0], a[1] - p[1]];
    let cross = pa[0] * d[1] - pa[1] * d[0];
    let h = cross.abs() / len;
    if h == 0.0 {
        return 0.0;
    }
    let s_a = (pa[0] * d[0] + pa[1] * d[1]) / len;
    let s_b = s_a + len;
    let hs = h / sigma;
    let term = owen_t(hs, s_b / h) - owen_t(hs, s_a / h);
    if cross > 0.0 {
        term
    } else {
        -term
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_of_degree_39_exactly() {
        for k in [0, 1, 2, 7, 20, 38, 39] {
            let got = quad(0.0, 1.0, |x: f64| x.powi(k));
            let want = 1.0 / (k as f64 + 1.0);
            assert!((got - want).abs() < 1e-15, "x^{k}: {got} vs {want}");
        }
        let (_, w) = rule();
        assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14);
    }

    #[test]
    fn owen_t_matches_its_closed_forms() {
        for &h in &[1e-3, 0.1, 0.5, 0.999, 1.0, 1.001, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0] {
            let want = 0.5 * normal_cdf(h) * normal_sf(h);
            let got = owen_t(h, 1.0);
            assert!((got - want).abs() <= 1e-16 + 1e-13 * want, "h={h}: {got} vs {want}");
            // a = inf: Q(h) / 2.
            let inf = owen_t(h, f64::INFINITY);
            assert!((inf - 0.5 * normal_sf(h)).abs() < 1e-16, "h={h}: {inf}");
        }
        for &a in &[0.01, 0.3, 1.0, 2.5, 100.0] {
            assert!((owen_t(0.0, a) - a.atan() / (2.0 * PI)).abs() < 1e-16);
        }
    }

    #[test]
    fn the_two_quadratures_agree_where_they_meet() {
        // h = 1 switches from the angle to the scaled form; both are accurate around it.
        for &h in &[0.6, 1.0, 1.4, 2.0] {
            for &a in &[0.05, 0.2, 0.7, 1.0] {
                let (x, y) = (t_on_angle(h, a), t_on_scaled(h, a));
                assert!((x - y).abs() < 1e-16, "T({h}, {a}): {x} vs {y}");
            }
        }
        // a = 1 switches to the reflection.
        for &h in &[0.3, 1.7, 4.0] {
            let (lo, hi) = (owen_t(h, 1.0), owen_t(h, 1.0 + 1e-15));
            assert!((lo - hi).abs() < 1e-16, "h={h}: {lo} vs {hi}");
        }
    }

    #[test]
    fn owen_t_matches_reference_values() {
        // The defining integral to 30 digits (mpmath quad), rounded to doubles.
        let cases = [
            (1.0, 0.2, 0.018930098729719975),
            (1.0, 0.7, 0.05493184870056361),
            (1.0, 3.0, 0.07929950474887258),
            (0.3, 0.4, 0.057761515039439444),
            (4.0, 1.0, 1.5835119382780334e-05),
            (2.5, 0.3, 0.001866015767800037),
        ];
        for (h, a, want) in cases {
            let got = owen_t(h, a);
            assert!((got - want).abs() < 2e-17 + 1e-15 * want, "T({h}, {a}) = {got}, want {want}");
        }
    }

    #[test]
    fn owen_t_matches_a_fine_simpson_integration() {
        for &(h, a) in &[(0.3, 0.4), (1.2, 0.9), (2.5, 0.3), (4.0, 1.0), (0.8, 5.0), (3.0, 20.0)] {
            let n = 200_000;
            let f = |x: f64| (-0.5 * h * h * (1.0 + x * x)).exp() / (1.0 + x * x);
            let step = a / n as f64;
            let mut s = f(0.0) + f(a);
            for i in 1..n {
                s += f(i as f64 * step) * if i % 2 == 1 { 4.0 } else { 2.0 };
            }
            let want = s * step / 3.0 / (2.0 * PI);
            let got = owen_t(h, a);
            assert!((got - want).abs() < 1e-14, "T({h}, {a}) = {got}, Simpson {want}");
        }
    }

    #[test]
    fn a_square_centred_on_the_point_holds_the_product_of_its_marginals() {
        // Counter-clockwise square [-L, L]^2 around the origin: winding 1 minus edge terms.
        for &(l, sigma) in &[(1.0, 1.0), (3.0, 2.0), (0.5, 4.0), (10.0, 1.0)] {
            let sq = [[-l, -l], [l, -l], [l, l], [-l, l], [-l, -l]];
            let terms: f64 = sq.windows(2).map(|e| edge_term([0.0, 0.0], e[0], e[1], sigma)).sum();
            let want = (2.0 * normal_cdf(l / sigma) - 1.0).powi(2);
            assert!((1.0 - terms - want).abs() < 1e-15, "L={l} sigma={sigma}");
        }
    }
}
