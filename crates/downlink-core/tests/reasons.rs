//! Reasons for returned images (`eval::reasons`) on traverses built so that the reason is
//! known: a clean boundary, an isolated flipped classification inside a long run, a long
//! stretch of ambiguous evidence, a long homogeneous run, and traverse pieces; the change
//! probabilities against enumeration of the joint.

mod common;

use common::{joint_table, random_evidence, random_hmm, rng};
use downlink_core::eval::{change_probabilities, reasons, EvalError, ReasonKind};
use downlink_core::hmm::{posterior_chain, Evidence, Hmm, PosteriorChain};
use downlink_core::select::{optimal, Budget, Constraints, SegmentCosts};
use downlink_core::Matrix;
use rand::Rng;

fn names() -> Vec<String> {
    vec!["bedrock".into(), "sand".into()]
}

fn model(stay: f64, accuracy: f64) -> Hmm {
    let n = names();
    Hmm::new(
        n.clone(),
        vec![0.5, 0.5],
        Matrix::symmetric_stochastic(2, stay),
        Some((n, Matrix::symmetric_stochastic(2, accuracy))),
    )
    .unwrap()
}

fn chain_of(hmm: &Hmm, obs: &[usize], starts: &[usize]) -> PosteriorChain {
    let mut ev = Evidence::from_symbols(hmm, obs).unwrap();
    ev.set_segment_starts(starts).unwrap();
    posterior_chain(hmm, &ev).unwrap()
}

/// `k` images returned by the optimum.
fn optimum(chain: &PosteriorChain, k: usize) -> Vec<usize> {
    let costs = SegmentCosts::compute(chain);
    optimal(&costs, &Budget::Count(k), &Constraints::default()).unwrap().selected
}

/// A clean boundary: the optimum's two images straddle it, and both say so.
#[test]
fn clean_boundary() {
    let hmm = model(0.9, 0.9);
    let obs: Vec<usize> = (0..20).map(|t| usize::from(t >= 10)).collect();
    let chain = chain_of(&hmm, &obs, &[]);
    let selected = optimum(&chain, 2);
    assert_eq!(selected, vec![9, 10]);
    let why = reasons(&chain, &[], &obs, &selected).unwrap();
    for r in &why {
        let ReasonKind::Boundary { left: 9, from: 0, to: 1, probability } = r.kind else {
            panic!("{r:?}");
        };
        assert!(probability > 0.5 && probability <= 1.0);
        assert!(r
            .describe(&names())
            .starts_with("likely bedrock -> sand boundary between images 9 and 10 (P(change) = "));
    }
    // Read the other way round, the boundary is sand -> bedrock.
    let back: Vec<usize> = obs.iter().map(|&x| 1 - x).collect();
    let chain = chain_of(&hmm, &back, &[]);
    let why = reasons(&chain, &[], &back, &[10]).unwrap();
    assert!(matches!(why[0].kind, ReasonKind::Boundary { left: 9, from: 1, to: 0, .. }));
}

/// One flipped classification in a long run: the optimum returns it, as an isolated contrary
/// classification that the posterior doubts.
#[test]
fn isolated_flipped_classification() {
    let hmm = model(0.95, 0.85);
    let mut obs = vec![0; 40];
    obs[17] = 1;
    let chain = chain_of(&hmm, &obs, &[]);
    assert!(optimum(&chain, 3).contains(&17));
    let why = reasons(&chain, &[], &obs, &[17]).unwrap();
    let ReasonKind::IsolatedClassification { classified: 1, neighbours: 0, probability } =
        why[0].kind
    else {
        panic!("{:?}", why[0]);
    };
    assert!((probability - chain.marginals().get(17, 1)).abs() < 1e-12);
    assert!(probability < 0.5);
    let text = why[0].describe(&names());
    assert!(
        text.starts_with(
            "isolated contrary classification (classified sand, neighbours bedrock; P(sand) = 0."
        ),
        "{text}"
    );
    // Its neighbours are no flip: they stand for the bedrock run.
    let why = reasons(&chain, &[], &obs, &[16]).unwrap();
    assert!(matches!(why[0].kind, ReasonKind::Stretch { state: 0, first: 0, last: 39, .. }));
}

/// A long stretch of evidence that says nothing, between confident runs of the same unit:
/// every image in it is uncertain, none next to a likely boundary.
#[test]
fn long_ambiguous_stretch() {
    let hmm = model(0.7, 0.9);
    let mut lik = Matrix::zeros(30, 2);
    for t in 0..30 {
        let row = if (10..16).contains(&t) { [0.5, 0.5] } else { [0.99, 0.01] };
        lik.row_mut(t).copy_from_slice(&row);
    }
    let ev = Evidence::from_likelihoods(&hmm, lik).unwrap();
    let chain = posterior_chain(&hmm, &ev).unwrap();
    // The construction: entropy of at least half a bit exactly on 10..=15.
    let h = chain.marginal_entropies();
    assert!((0..30).all(|t| (h[t] >= 0.5) == (10..16).contains(&t)), "{h:?}");
    let obs = vec![0; 30]; // the classifier said bedrock throughout
    let selected = optimum(&chain, 2);
    assert!(selected.iter().all(|s| (10..16).contains(s)), "{selected:?}");
    for r in reasons(&chain, &[], &obs, &selected).unwrap() {
        assert!(matches!(r.kind, ReasonKind::Uncertain { first: 10, last: 15, .. }), "{r:?}");
        assert_eq!(r.describe(&names()), "uncertain stretch of 6 images (images 10-15)");
    }
    // A single uncertain image names its two likeliest states (P(sand) stays below 1/2, so no
    // change next to it is likely).
    let mut lik = Matrix::zeros(9, 2);
    for t in 0..9 {
        let row = if t == 4 { [0.6, 0.4] } else { [0.999, 0.001] };
        lik.row_mut(t).copy_from_slice(&row);
    }
    let hmm = model(0.5, 0.9);
    let chain = posterior_chain(&hmm, &Evidence::from_likelihoods(&hmm, lik).unwrap()).unwrap();
    let why = reasons(&chain, &[], &[0; 9], &[4]).unwrap();
    assert_eq!(why[0].describe(&names()), "uncertain label (P(bedrock) = 0.60, P(sand) = 0.40)");
}

/// A long homogeneous run: one image stands for all of it, up to the end of its traverse
/// piece, and nothing is said across the join of two pieces.
#[test]
fn long_homogeneous_run_and_pieces() {
    let hmm = model(0.9, 0.9);
    let obs = vec![1; 30];
    let chain = chain_of(&hmm, &obs, &[]);
    let why = reasons(&chain, &[], &obs, &[15]).unwrap();
    assert!(matches!(why[0].kind, ReasonKind::Stretch { state: 1, first: 0, last: 29, .. }));
    assert_eq!(
        why[0].describe(&names()),
        "representative of a sand stretch of 30 images (images 0-29)"
    );
    // Two pieces, 0..20 all bedrock and 20..30 all sand: no boundary across the join.
    let obs: Vec<usize> = (0..30).map(|t| usize::from(t >= 20)).collect();
    let chain = chain_of(&hmm, &obs, &[20]);
    let q = change_probabilities(&chain, &[20]);
    assert_eq!(q.len(), 29);
    assert_eq!(q[19], 0.0);
    let why = reasons(&chain, &[20], &obs, &[19, 20, 5]).unwrap();
    assert_eq!(why.iter().map(|r| r.image).collect::<Vec<_>>(), vec![5, 19, 20]);
    assert!(matches!(why[0].kind, ReasonKind::Stretch { state: 0, first: 0, last: 19, .. }));
    assert!(matches!(why[1].kind, ReasonKind::Stretch { state: 0, first: 0, last: 19, .. }));
    assert!(matches!(why[2].kind, ReasonKind::Stretch { state: 1, first: 20, last: 29, .. }));
    // A piece of one image.
    let chain = chain_of(&hmm, &obs, &[20, 21]);
    let why = reasons(&chain, &[21, 20], &obs, &[20]).unwrap();
    assert!(matches!(why[0].kind, ReasonKind::OnlyImage { state: 1, .. }), "{:?}", why[0]);
    assert!(why[0]
        .describe(&names())
        .starts_with("the only image of its traverse (likely sand, P = "));
}

/// `P(X_t != X_{t+1} | C)` by summing the joint over every hidden sequence.
#[test]
fn change_probabilities_match_enumeration() {
    let mut r = rng(9);
    for _ in 0..30 {
        let d = r.gen_range(2..=3);
        let hmm = random_hmm(&mut r, d, d, false);
        let t_len = r.gen_range(2..=7);
        let ev = random_evidence(&mut r, &hmm, t_len);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let table = joint_table(&hmm, &ev);
        let z: f64 = table.iter().map(|(_, p)| p).sum();
        let q = change_probabilities(&chain, &[]);
        for t in 0..t_len - 1 {
            let oracle: f64 = table.iter().filter(|(x, _)| x[t] != x[t + 1]).map(|(_, p)| p).sum();
            assert!((q[t] - oracle / z).abs() < 1e-9);
        }
        // Every reason is one line and names only 0-based images of the traverse.
        let obs: Vec<usize> = (0..t_len).map(|_| r.gen_range(0..d)).collect();
        let all: Vec<usize> = (0..t_len).collect();
        let states: Vec<String> = hmm.states().to_vec();
        for why in reasons(&chain, &[], &obs, &all).unwrap() {
            let text = why.describe(&states);
            assert!(!text.is_empty() && !text.contains('\n') && !text.contains("NaN"), "{text}");
        }
    }
}

/// Inputs that do not fit the chain are errors, never panics.
#[test]
fn bad_inputs_are_errors() {
    let hmm = model(0.9, 0.9);
    let obs = [0, 1, 1, 0];
    let chain = chain_of(&hmm, &obs, &[]);
    let shape = |e: EvalError| matches!(e, EvalError::Shape { .. });
    assert!(shape(reasons(&chain, &[], &obs[..3], &[1]).unwrap_err()));
    assert!(shape(reasons(&chain, &[], &[0, 2, 0, 0], &[1]).unwrap_err()));
    assert!(shape(reasons(&chain, &[4], &obs, &[1]).unwrap_err()));
    assert!(matches!(reasons(&chain, &[], &obs, &[4]).unwrap_err(), EvalError::Select(_)));
    assert!(matches!(reasons(&chain, &[], &obs, &[1, 1]).unwrap_err(), EvalError::Select(_)));
    assert!(reasons(&chain, &[], &obs, &[]).unwrap().is_empty());
}
