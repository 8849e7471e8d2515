//! Several traverses in one sequence (`Evidence::set_segment_starts`): the oracle is the same
//! computation on each piece alone.

mod common;

use approx::assert_abs_diff_eq;
use common::{random_evidence, random_hmm, rng};
use downlink_core::hmm::{forward_backward, posterior_chain, viterbi};
use downlink_core::select::{
    expected_residual_entropy, optimal_reference, Budget, Constraints, SegmentCosts,
};
use rand::Rng;

#[test]
fn pieces_are_independent_chains() {
    let mut r = rng(17);
    for case in 0..60 {
        let d = r.gen_range(2..=4);
        let hmm = random_hmm(&mut r, d, d, case % 3 == 0);
        let t_len = r.gen_range(3..=10);
        let mut ev = random_evidence(&mut r, &hmm, t_len);
        let cut = r.gen_range(1..t_len);
        ev.set_segment_starts(&[cut, 0]).unwrap();
        assert_eq!(ev.segment_starts(), &[cut]);
        let (left, right) = (ev.window(0..cut).unwrap(), ev.window(cut..t_len).unwrap());
        assert!(left.segment_starts().is_empty() && right.segment_starts().is_empty());
        let (whole, a, b) = (
            forward_backward(&hmm, &ev).unwrap(),
            forward_backward(&hmm, &left).unwrap(),
            forward_backward(&hmm, &right).unwrap(),
        );
        // ln P(Y) adds up, and every marginal is that of its own piece.
        assert_abs_diff_eq!(
            whole.log_likelihood,
            a.log_likelihood + b.log_likelihood,
            epsilon = 1e-9
        );
        let (mw, ma, mb) = (whole.marginals(), a.marginals(), b.marginals());
        for t in 0..t_len {
            let piece = if t < cut { ma.row(t) } else { mb.row(t - cut) };
            for (x, &p) in piece.iter().enumerate() {
                assert_abs_diff_eq!(mw.get(t, x), p, epsilon = 1e-9);
            }
        }
        // The Viterbi path is the two paths joined, up to ties (compare the joint).
        let (vw, va, vb) = (
            viterbi(&hmm, &ev).unwrap(),
            viterbi(&hmm, &left).unwrap(),
            viterbi(&hmm, &right).unwrap(),
        );
        assert_abs_diff_eq!(vw.log_joint, va.log_joint + vb.log_joint, epsilon = 1e-9);
        // ER of any subset is the sum of the pieces' ERs, so the joint optimum is exact.
        let (cw, ca, cb) = (
            posterior_chain(&hmm, &ev).unwrap(),
            posterior_chain(&hmm, &left).unwrap(),
            posterior_chain(&hmm, &right).unwrap(),
        );
        let subset: Vec<usize> = (0..t_len).filter(|_| r.gen_bool(0.4)).collect();
        let (sa, sb): (Vec<usize>, Vec<usize>) = subset.iter().partition(|&&t| t < cut);
        let sb: Vec<usize> = sb.iter().map(|t| t - cut).collect();
        let er = expected_residual_entropy(&cw, &subset).unwrap();
        let parts = expected_residual_entropy(&ca, &sa).unwrap()
            + expected_residual_entropy(&cb, &sb).unwrap();
        assert_abs_diff_eq!(er, parts, epsilon = 1e-9);
        let k = r.gen_range(0..=t_len);
        let best = optimal_reference(
            &SegmentCosts::compute(&cw),
            &Budget::Count(k),
            &Constraints::default(),
        )
        .unwrap();
        // The best split of k between the pieces, by enumeration of the split.
        let split_best = (0..=k)
            .filter(|&j| j <= cut && k - j <= t_len - cut)
            .map(|j| {
                let x = optimal_reference(
                    &SegmentCosts::compute(&ca),
                    &Budget::Count(j),
                    &Constraints::default(),
                )
                .unwrap();
                let y = optimal_reference(
                    &SegmentCosts::compute(&cb),
                    &Budget::Count(k - j),
                    &Constraints::default(),
                )
                .unwrap();
                x.expected_residual_entropy_bits + y.expected_residual_entropy_bits
            })
            .fold(f64::INFINITY, f64::min);
        assert_abs_diff_eq!(best.expected_residual_entropy_bits, split_best, epsilon = 1e-9);
    }
}

#[test]
fn bad_segment_starts_are_errors() {
    let mut r = rng(3);
    let hmm = random_hmm(&mut r, 2, 2, false);
    let mut ev = random_evidence(&mut r, &hmm, 5);
    assert!(ev.set_segment_starts(&[5]).is_err());
    assert!(ev.window(2..2).is_err() && ev.window(3..6).is_err());
}
