//! The fused fixed-size `posterior` (d <= 4) against the general `forward_backward`.

mod common;

use common::*;
use downlink_core::hmm::{forward_backward, posterior};
use proptest::prelude::*;
use rand::Rng;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Same marginals to 1e-12 and the same ln P(Y), with known labels and segment starts.
    #[test]
    fn fused_posterior_matches_forward_backward(seed in any::<u64>(), d in 2usize..=5,
                                                t_len in 1usize..=300, sparse in any::<bool>()) {
        let mut r = rng(seed);
        let m = r.gen_range(2..=4);
        let hmm = random_hmm(&mut r, d, m, sparse);
        let mut ev = random_evidence(&mut r, &hmm, t_len);
        if t_len > 3 {
            let starts: Vec<usize> = (0..r.gen_range(0..3)).map(|_| r.gen_range(1..t_len)).collect();
            ev.set_segment_starts(&starts).unwrap();
            let t = r.gen_range(0..t_len);
            let _ = ev.set_known(t, r.gen_range(0..d));
        }
        let general = forward_backward(&hmm, &ev);
        let fused = posterior(&hmm, &ev);
        match (general, fused) {
            (Ok(fb), Ok(p)) => {
                let g = fb.marginals();
                for (x, y) in g.as_slice().iter().zip(p.marginals.as_slice()) {
                    prop_assert!((x - y).abs() <= 1e-12, "{x} vs {y}");
                }
                let tol = 1e-12 * fb.log_likelihood.abs().max(1.0);
                prop_assert!((fb.log_likelihood - p.log_likelihood).abs() <= tol);
            }
            (Err(a), Err(b)) => prop_assert_eq!(a, b),
            (a, b) => prop_assert!(false, "{:?} vs {:?}", a.err(), b.err()),
        }
    }
}
