//! # downlink
//!
//! Information-optimal selective data return on a hidden Markov chain, after
//! D. R. Thompson, T. Smith and D. Wettergreen, "Information-optimal selective data return
//! for autonomous rover traverse science and survey", ICRA 2008 (the *seed paper*).
//!
//! An explorer collects an ordered sequence of images `t = 0..T`; each has a hidden unit label
//! `X_t` (one of `d` states) and an onboard, noisy classification `Y_t`. The sequence is a
//! hidden Markov model ([`hmm`]). Returning a subset `S` of the images reveals their true labels on
//! the ground; [`select`] chooses `S` to minimise the *expected residual entropy*
//!
//! ```text
//! ER(S) = E_{x_S ~ P(X_S | C)} [ sum_{t not in S} H(X_t | X_S = x_S, C) ],   C = all Y,
//! ```
//!
//! exactly, by a dynamic program over segment costs (Krause and Guestrin 2005) that is exact on a
//! chain. All entropies are in **bits**.
//!
//! This crate is the facade over the layers, each its own crate with the dependencies of its
//! role: `downlink-core` (the model: [`hmm`], [`select`], [`eval`], [`sim`], [`io`]; no image,
//! FFT or plotting crate), `downlink-texture` ([`texture`], [`classify`], [`defaults`]) and
//! `downlink-report` ([`plan`], [`chart`], [`report`], and `plot` with the feature `plot`).
//!
//! ```
//! use downlink::hmm::{Hmm, Evidence};
//! use downlink::select::{self, Budget, Constraints, SegmentCosts};
//!
//! // The seed paper's symmetric binary model: stay with probability 0.9, classifier right 90%.
//! let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
//! let obs = [0, 0, 0, 0, 1, 1, 1, 1];
//! let evidence = Evidence::from_symbols(&hmm, &obs).unwrap();
//! let chain = downlink::hmm::posterior_chain(&hmm, &evidence).unwrap();
//! let costs = SegmentCosts::compute(&chain);
//! let plan = select::optimal(&costs, &Budget::Count(2), &Constraints::default()).unwrap();
//! // The two returned images straddle the likely boundary between images 3 and 4.
//! assert_eq!(plan.selected, vec![3, 4]);
//! // 1.4619 bits are expected to be left unknown with nothing returned, 0.4438 after the two.
//! assert!((costs.prior_residual_entropy_bits() - 1.4619).abs() < 5e-5);
//! assert!((plan.expected_residual_entropy_bits - 0.4438).abs() < 5e-5);
//! ```
#![deny(missing_docs)]

pub use downlink_core::{entropy, eval, field, hmm, io, limits, matrix, novelty, select, sim};
pub use downlink_core::{FieldError, Matrix};
pub use downlink_map as map;
#[cfg(feature = "plot")]
pub use downlink_report::plot;
pub use downlink_report::{chart, plan, report};
pub use downlink_texture::{classify, defaults, texture};
