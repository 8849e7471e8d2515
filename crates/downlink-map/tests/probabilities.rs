//! `unit_probabilities` against a fine polar integration (to 1e-12; 2e-14 measured) and
//! against Monte Carlo (to 5 standard errors), both
//! classifying points with the first-feature rule on the rings as given (independent of the
//! overlap resolution and of Owen's T).

mod common;

use common::{fixture_projected, geojson, rect, rings};
use downlink_map::{unit_probabilities, MapParams, ProjectedMap, Projection, UnitMap};
use rand::SeedableRng;
use rand_distr_free::standard_normal;
use std::f64::consts::PI;

/// Box–Muller normals without another dependency.
mod rand_distr_free {
    use rand::Rng;
    pub fn standard_normal(rng: &mut impl Rng) -> [f64; 2] {
        let u: f64 = 1.0 - rng.gen::<f64>();
        let v: f64 = rng.gen::<f64>();
        let r = (-2.0 * u.ln()).sqrt();
        let t = std::f64::consts::TAU * v;
        [r * t.cos(), r * t.sin()]
    }
}

/// 5-point Gauss–Legendre on [-1, 1].
const GL5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// The Gaussian mass of each unit (and of outside, last) around `p`: for each direction the
/// ray is cut at its crossings with every edge, each piece is classified by
/// `ProjectedMap::unit_at` at its midpoint and holds `exp(-r0^2/2s^2) - exp(-r1^2/2s^2)`;
/// the directions are integrated by 5-point Gauss–Legendre on pieces of at most 0.004 rad
/// between the directions of the vertices and edge crossings (where the integrand is smooth).
fn polar_masses(map: &ProjectedMap, p: [f64; 2], sigma: f64) -> Vec<f64> {
    let rings = rings(map);
    let edges: Vec<([f64; 2], [f64; 2])> =
        rings.iter().flat_map(|r| r.windows(2).map(|e| (e[0], e[1]))).collect();
    // The integrand has kinks in the directions of the vertices and of the points where
    // two edges cross (the corners of the first-feature regions).
    let mut corners: Vec<[f64; 2]> = rings.iter().flatten().copied().collect();
    for (i, &(a, b)) in edges.iter().enumerate() {
        for &(c, d) in &edges[i + 1..] {
            let (r, s) = ([b[0] - a[0], b[1] - a[1]], [d[0] - c[0], d[1] - c[1]]);
            let den = r[0] * s[1] - r[1] * s[0];
            if den != 0.0 {
                let t = ((c[0] - a[0]) * s[1] - (c[1] - a[1]) * s[0]) / den;
                let u = ((c[0] - a[0]) * r[1] - (c[1] - a[1]) * r[0]) / den;
                if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
                    corners.push([a[0] + t * r[0], a[1] + t * r[1]]);
                }
            }
        }
    }
    let mut breaks: Vec<f64> = corners
        .iter()
        .filter(|v| **v != p)
        .map(|v| (v[1] - p[1]).atan2(v[0] - p[0]).rem_euclid(2.0 * PI))
        .collect();
    breaks.extend([0.0, 2.0 * PI]);
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    let n = map.units().len();
    let mut mass = vec![0.0; n + 1];
    for w in breaks.windows(2) {
        let pieces = ((w[1] - w[0]) / 0.004).ceil().max(1.0) as usize;
        let width = (w[1] - w[0]) / pieces as f64;
        for k in 0..pieces {
            let mid = w[0] + (k as f64 + 0.5) * width;
            for (x, wt) in GL5 {
                let theta = mid + 0.5 * width * x;
                let u = [theta.cos(), theta.sin()];
                let mut cuts: Vec<f64> = edges
                    .iter()
                    .filter_map(|&(a, b)| {
                        let d = [b[0] - a[0], b[1] - a[1]];
                        let den = u[0] * d[1] - u[1] * d[0];
                        if den == 0.0 {
                            return None;
                        }
                        let ap = [a[0] - p[0], a[1] - p[1]];
                        let r = (ap[0] * d[1] - ap[1] * d[0]) / den;
                        let s = (ap[0] * u[1] - ap[1] * u[0]) / den;
                        (r > 0.0 && (0.0..=1.0).contains(&s)).then_some(r)
                    })
                    .collect();
                cuts.sort_by(f64::total_cmp);
                let mut r0 = 0.0;
                for r1 in cuts.into_iter().chain([f64::INFINITY]) {
                    let probe = if r1.is_finite() { 0.5 * (r0 + r1) } else { r0 + 1.0 };
                    let q = [p[0] + probe * u[0], p[1] + probe * u[1]];
                    let slot = map.unit_at(q).unwrap_or(n);
                    let radial =
                        (-0.5 * (r0 / sigma).powi(2)).exp() - (-0.5 * (r1 / sigma).powi(2)).exp();
                    mass[slot] += 0.5 * width * wt * radial / (2.0 * PI);
                    r0 = r1;
                }
            }
        }
    }
    mass
}

#[test]
fn probabilities_match_a_fine_polar_integration() {
    let map = fixture_projected();
    assert_eq!(map.overlapping_features(), 2, "crater and ejecta are cut by earlier features");
    let cases = [
        ([1060.0, 390.0], 20.0),  // where plains, dunes, crater and ejecta meet
        ([1150.0, 380.0], 15.0),  // inside crater and dunes: dunes by the rule
        ([1000.0, 200.0], 5.0),   // on the shared edge of plains and dunes
        ([0.0, 0.0], 3.0),        // a corner of both plains features
        ([300.0, 480.0], 10.0),   // next to the outcrop
        ([750.0, 600.0], 30.0),   // in the empty pit
        ([1150.0, 450.0], 200.0), // wide: ejecta's hole and every unit around
        ([1575.0, 720.0], 40.0),  // the second part of dunes
        ([2000.0, 2000.0], 900.0),
    ];
    let mut worst: f64 = 0.0;
    for (p, sigma) in cases {
        let ours = unit_probabilities(&map, p[0], p[1], sigma).unwrap();
        let polar = polar_masses(&map, p, sigma);
        assert!((ours.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((polar.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{polar:?}");
        for (u, (a, b)) in ours.iter().zip(&polar).enumerate() {
            assert!((a - b).abs() < 1e-12, "{p:?} sigma {sigma}: unit {u}: {a} vs polar {b}");
            worst = worst.max((a - b).abs());
        }
    }
    eprintln!("max difference to the polar integration: {worst:.1e}");
}

#[test]
fn probabilities_match_monte_carlo() {
    let map = fixture_projected();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let n = map.units().len();
    for (p, sigma) in [([1040.0, 410.0], 25.0), ([310.0, 330.0], 40.0)] {
        let ours = unit_probabilities(&map, p[0], p[1], sigma).unwrap();
        let draws = 200_000;
        let mut counts = vec![0usize; n + 1];
        for _ in 0..draws / 2 {
            let z = standard_normal(&mut rng);
            for q in [
                [p[0] + sigma * z[0], p[1] + sigma * z[1]],
                [p[0] - sigma * z[0], p[1] - sigma * z[1]],
            ] {
                counts[map.unit_at(q).unwrap_or(n)] += 1;
            }
        }
        for (u, &c) in counts.iter().enumerate() {
            let f = c as f64 / draws as f64;
            let se = (ours[u] * (1.0 - ours[u]) / draws as f64).sqrt().max(1e-6);
            assert!(
                (f - ours[u]).abs() < 5.0 * se,
                "{p:?}: unit {u}: {} vs Monte Carlo {f}",
                ours[u]
            );
        }
    }
}

#[test]
fn a_half_plane_and_a_corner_have_their_closed_forms() {
    // A huge square: near its edge and corner only the nearby edges matter.
    let text = geojson(&[("big", vec![rect(0.0, 0.0, 1e5, 1e5)])]);
    let map = UnitMap::from_geojson_str(&text, "big.geojson", &MapParams::default()).unwrap();
    let map = map.project(&Projection::Identity).unwrap();
    let phi = downlink_map::gauss::normal_cdf;
    for (p, sigma, want) in [
        ([3.0, 5e4], 2.0, phi(1.5)),
        ([-3.0, 5e4], 2.0, phi(-1.5)),
        ([0.0, 5e4], 7.0, 0.5),
        ([0.0, 0.0], 1.0, 0.25),
        ([2.0, 1.0], 1.5, phi(2.0 / 1.5) * phi(1.0 / 1.5)),
    ] {
        let got = unit_probabilities(&map, p[0], p[1], sigma).unwrap();
        assert!((got[0] - want).abs() < 1e-14, "{p:?}: {} vs {want}", got[0]);
        assert!((got[1] - (1.0 - want)).abs() < 1e-14);
    }
}

#[test]
fn sigma_zero_gives_the_indicator_of_the_rule() {
    let map = fixture_projected();
    let units = map.units().to_vec();
    let dunes = units.iter().position(|u| u == "dunes").unwrap();
    // In crater and dunes: dunes (earlier); on the plains/dunes edge: plains (first).
    let p = unit_probabilities(&map, 1150.0, 380.0, 0.0).unwrap();
    assert_eq!(p.iter().position(|&v| v == 1.0), Some(dunes));
    assert_eq!(p.iter().sum::<f64>(), 1.0);
    let p = unit_probabilities(&map, 1000.0, 200.0, 0.0).unwrap();
    assert_eq!(p[0], 1.0);
    let p = unit_probabilities(&map, 750.0, 600.0, 0.0).unwrap();
    assert_eq!(p[units.len()], 1.0);
}

#[test]
fn invalid_arguments_are_errors() {
    let map = fixture_projected();
    for (x, sigma) in [(f64::NAN, 1.0), (0.0, -1.0), (0.0, f64::INFINITY), (0.0, f64::NAN)] {
        assert!(unit_probabilities(&map, x, 0.0, sigma).is_err());
    }
    let e = unit_probabilities(&map, 0.0, 0.0, -2.0).unwrap_err();
    assert_eq!(e.to_string(), "parameter 'sigma': expected a finite number >= 0 (metres), got -2");
}
