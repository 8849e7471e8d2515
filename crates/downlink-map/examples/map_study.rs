//! The map as evidence on simulated traverses: state-estimation accuracy and realised residual
//! entropy with the map at several trust weights, with the true boundaries where the map puts
//! them and displaced from them.
//!
//! The world: a track of `T` images `SPACING` metres apart heading east with a gentle meander;
//! long stretches of one unit (20 images plus a geometric number with mean 40) with boundaries
//! across the track, and short inclusions (1-5 images) of another unit that the map does not
//! show, so that the map is right for about 84 % of the images. The map: one rectangle per
//! stretch, its boundaries at the true ones, or all moved `DISPLACED` images' spacing along the
//! track. Localisation: each position is off by `N(0, SIGMA^2 I)`, and the map's evidence uses
//! the measured position and `SIGMA`. Classifications: right with probability `ACCURACY`, else
//! one of the other units. The model is fitted by counting on 20 training traverses of the same
//! world (`fit_supervised`, pseudocount 1). Every traverse is scored by the field protocol
//! (windows of 50, 10 returned: `evaluate_field_data`).
//!
//! Usage: `cargo run --release -p downlink-map --example map_study [TRAVERSES] [SEED]`
//! (defaults 100 and 1). Prints one table row per condition.

use downlink_core::eval::{evaluate_field_data, FieldData, FieldParams, Segment};
use downlink_core::hmm::estimate::{fit_supervised, LabelledSequence, SupervisedParams};
use downlink_core::hmm::{fit_mixing_weight, mixed_factors, Evidence, Hmm, MixingFitParams};
use downlink_core::select::Method;
use downlink_map::{state_probabilities, MapParams, Positions, Projection, UnitMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const T: usize = 200;
const SPACING: f64 = 2.0;
const SIGMA: f64 = 5.0;
const ACCURACY: f64 = 0.85;
const INCLUSION_START: f64 = 0.045;
const DISPLACED: f64 = 20.0;
const UNITS: [&str; 3] = ["bedrock", "sand", "soil"];

/// One simulated traverse.
struct World {
    truth: Vec<usize>,
    obs: Vec<usize>,
    /// Measured positions (metres).
    measured: Vec<[f64; 2]>,
    /// Stretches: first image and unit.
    stretches: Vec<(usize, usize)>,
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.gen::<f64>().max(1e-300);
    let v: f64 = rng.gen();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn other(rng: &mut ChaCha8Rng, x: usize) -> usize {
    (x + 1 + rng.gen_range(0..UNITS.len() - 1)) % UNITS.len()
}

fn world(rng: &mut ChaCha8Rng) -> World {
    let mut stretches = vec![(0, rng.gen_range(0..UNITS.len()))];
    let mut t = 0;
    loop {
        let mut len = 20;
        while rng.gen::<f64>() > 1.0 / 40.0 {
            len += 1;
        }
        t += len;
        if t >= T {
            break;
        }
        let last = stretches.last().unwrap().1;
        stretches.push((t, other(rng, last)));
    }
    let mut truth: Vec<usize> =
        (0..T).map(|t| stretches.iter().rev().find(|s| s.0 <= t).unwrap().1).collect();
    let mut t = 0;
    while t < T {
        if rng.gen::<f64>() < INCLUSION_START {
            let len = rng.gen_range(1..=5);
            let x = other(rng, truth[t]);
            truth[t..(t + len).min(T)].iter_mut().for_each(|v| *v = x);
            t += len + 1;
        } else {
            t += 1;
        }
    }
    // Classifier errors come in runs (neighbouring frames see the same ground): a run of
    // 1-6 images given one wrong unit starts at a rate that leaves ACCURACY right.
    let mut obs = truth.clone();
    let start = (1.0 - ACCURACY) / 3.5;
    let mut t = 0;
    while t < T {
        if rng.gen::<f64>() < start {
            let len = rng.gen_range(1..=6);
            let y = other(rng, truth[t]);
            for s in t..(t + len).min(T) {
                obs[s] = if truth[s] == y { other(rng, y) } else { y };
            }
            t += len;
        } else {
            t += 1;
        }
    }
    let measured = (0..T)
        .map(|t| {
            let (x, y) = (t as f64 * SPACING, 8.0 * (t as f64 / 15.0).sin());
            [x + SIGMA * normal(rng), y + SIGMA * normal(rng)]
        })
        .collect();
    World { truth, obs, measured, stretches }
}

/// The map of a world's stretches, every boundary moved `shift` metres east.
fn map_geojson(w: &World, shift: f64) -> String {
    let mut edges: Vec<f64> = vec![-1000.0];
    edges.extend(w.stretches.iter().skip(1).map(|s| (s.0 as f64 - 0.5) * SPACING + shift));
    edges.push(T as f64 * SPACING + 1000.0);
    let features: Vec<String> = w
        .stretches
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let (a, b) = (edges[i], edges[i + 1]);
            format!(
                r#"{{"type":"Feature","properties":{{"unit":"{}"}},"geometry":{{"type":"Polygon","coordinates":[[[{a},-500],[{b},-500],[{b},500],[{a},500],[{a},-500]]]}}}}"#,
                UNITS[s.1]
            )
        })
        .collect();
    format!(r#"{{"type":"FeatureCollection","features":[{}]}}"#, features.join(","))
}

#[derive(Default, Clone, Copy)]
struct Tally {
    viterbi: f64,
    optimal_realised: f64,
    periodic_realised: f64,
    boundary_m: f64,
    map_right: f64,
    weight: f64,
    n: f64,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let traverses: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let names: Vec<String> = UNITS.iter().map(|s| s.to_string()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let training: Vec<LabelledSequence> = (0..20)
        .map(|_| {
            let w = world(&mut rng);
            LabelledSequence { states: w.truth, symbols: Some(w.obs) }
        })
        .collect();
    let hmm =
        fit_supervised(names.clone(), Some(names.clone()), &training, &SupervisedParams::default())
            .expect("training model");
    let trusts: [Option<f64>; 5] = [Some(0.0), Some(0.25), Some(0.5), Some(0.9), None];
    let mut tallies = vec![[Tally::default(); 5]; 2];
    for r in 0..traverses {
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(1_000_003) ^ r as u64);
        let w = world(&mut rng);
        for (k, shift) in [0.0, DISPLACED * SPACING].into_iter().enumerate() {
            let text = map_geojson(&w, shift);
            let map = UnitMap::from_geojson_str(&text, "sim.geojson", &MapParams::default())
                .and_then(|m| m.project(&Projection::Identity))
                .expect("simulated map");
            let positions = Positions::new(w.measured.clone(), vec![SIGMA; T]).expect("positions");
            let p = state_probabilities(&map, &positions, &names).expect("map evidence");
            let right = (0..T)
                .filter(|&t| {
                    let x = t as f64 * SPACING;
                    let unit = map.unit_at([x, 8.0 * (t as f64 / 15.0).sin()]);
                    unit.map(|u| map.units()[u].as_str()) == Some(UNITS[w.truth[t]])
                })
                .count() as f64
                / T as f64;
            for (j, trust) in trusts.iter().enumerate() {
                let tally = &mut tallies[k][j];
                let ev0 = Evidence::from_symbols(&hmm, &w.obs).expect("evidence");
                let weight = match trust {
                    Some(v) => *v,
                    None => {
                        fit_mixing_weight(&ev0, &p, &MixingFitParams::default())
                            .expect("fit")
                            .weight
                    }
                };
                let mut ev = ev0;
                ev.multiply_rows(&mixed_factors(&p, weight).expect("factors")).expect("multiply");
                score(&hmm, &ev, &w, tally);
                tally.map_right += right;
                tally.weight += weight;
            }
        }
    }
    println!(
        "{traverses} traverses of {T} images per condition, seed {seed}; windows of 50, 10 returned"
    );
    println!(
        "{:<12} {:>7} {:>7} {:>9} {:>10} {:>10} {:>11} {:>9}",
        "boundaries", "trust", "map ok", "Viterbi", "ER opt", "ER per", "bdist opt m", "mean W"
    );
    for (k, label) in ["as mapped", "displaced"].iter().enumerate() {
        for (j, trust) in trusts.iter().enumerate() {
            let t = tallies[k][j];
            let n = t.n;
            let shown = trust.map_or("auto".to_string(), |v| format!("{v}"));
            println!(
                "{label:<12} {shown:>7} {:>7.3} {:>9.4} {:>10.3} {:>10.3} {:>11.2} {:>9.3}",
                t.map_right / traverses as f64,
                t.viterbi / n,
                t.optimal_realised / n,
                t.periodic_realised / n,
                t.boundary_m / n,
                t.weight / traverses as f64,
            );
        }
    }
}

/// Adds one traverse's field-protocol means to `tally`.
fn score(hmm: &Hmm, ev: &Evidence, w: &World, tally: &mut Tally) {
    let along: Vec<f64> = (0..T).map(|t| t as f64 * SPACING).collect();
    let segments = [Segment { name: "sim".into(), rows: 0..T }];
    let data = FieldData {
        evidence: ev,
        classification: &w.obs,
        truth: &w.truth,
        segments: &segments,
        along_track_m: Some(&along),
        novelty: None,
    };
    let params = FieldParams {
        window: 50,
        budget: 10,
        methods: vec![Method::Optimal, Method::Periodic],
        ..FieldParams::default()
    };
    let report = evaluate_field_data(hmm, &data, &params).expect("field protocol");
    let s = &report.summary;
    tally.viterbi += s.viterbi_accuracy;
    tally.optimal_realised += s.methods[0].1.realised_residual_entropy_bits;
    tally.periodic_realised += s.methods[1].1.realised_residual_entropy_bits;
    tally.boundary_m += s.methods[0].1.boundary_distance_m.unwrap_or(0.0);
    tally.n += 1.0;
}
