//! The checks every plan passes, whether made here or read from `plan.json`.

use super::{Plan, PlanError, PlanImage, PLAN_FORMAT};
use downlink_core::eval::MethodOutcome;

/// Tolerance of sums of probabilities and of entropy identities (bits).
const TOL: f64 = 1e-6;

fn fail<T>(field: impl Into<String>, reason: impl Into<String>) -> Result<T, PlanError> {
    Err(PlanError::invalid(field, reason))
}

/// A finite number in `[lo, hi]`.
fn within(field: &str, v: f64, lo: f64, hi: f64) -> Result<(), PlanError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        fail(field, format!("expected a number in [{lo}, {hi}], got {v}"))
    }
}

/// `d` probabilities summing to 1.
fn distribution(field: &str, p: &[f64], d: usize) -> Result<(), PlanError> {
    if p.len() != d {
        return fail(field, format!("expected {d} probabilities (one per state), got {}", p.len()));
    }
    for (x, &v) in p.iter().enumerate() {
        within(&format!("{field}[{x}]"), v, 0.0, 1.0)?;
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > TOL {
        return fail(field, format!("sums to {sum:.9}, expected 1 within {TOL:e}"));
    }
    Ok(())
}

/// Image indices below `n`, strictly ascending.
fn subset(field: &str, s: &[usize], n: usize) -> Result<(), PlanError> {
    if let Some(&i) = s.iter().find(|&&i| i >= n) {
        return fail(field, format!("image {i} is beyond the {n} images of the plan"));
    }
    if s.windows(2).any(|w| w[0] >= w[1]) {
        return fail(field, "expected strictly ascending image indices");
    }
    Ok(())
}

fn state(field: &str, x: Option<usize>, d: usize) -> Result<(), PlanError> {
    match x {
        Some(x) if x >= d => fail(field, format!("state {x} of a {d}-state plan")),
        _ => Ok(()),
    }
}

impl Plan {
    /// Checks every field: the format tag; at least one state (distinct names) and one image;
    /// per image its index, probabilities (each in `[0, 1]`, summing to 1 within `1e-6`), state
    /// indices, classification among the states, costs of at least 1, entropies in
    /// `[0, log2 d]` with the after-return entropy at most the one before (and 0 for returned
    /// images); the selection ascending, within the budget, equal to the flagged images and to
    /// the first comparison entry; `ER` in `[0, ER({})]`, `ER({})` the sum of the entropies
    /// before; the send order, when the plan has one (priorities, reasons and the prefix curve,
    /// see [`super::PlanImage::priority`] and [`Plan::priority_curve`]); accuracies and error rates in
    /// `[0, 1]`.
    ///
    /// # Complexity
    /// `O(T d + sum of the comparison subsets)`.
    pub fn validate(&self) -> Result<(), PlanError> {
        if self.format != PLAN_FORMAT {
            return fail("format", format!("expected {PLAN_FORMAT:?}, got {:?}", self.format));
        }
        let d = self.states.len();
        if d == 0 {
            return fail("states", "expected at least one state");
        }
        if let Some(i) = (1..d).find(|&i| self.states[..i].contains(&self.states[i])) {
            return fail(format!("states[{i}]"), format!("{:?} is listed twice", self.states[i]));
        }
        if self.images.is_empty() {
            return fail("images", "expected at least one image");
        }
        let hmax = (d as f64).log2() + TOL;
        for (t, im) in self.images.iter().enumerate() {
            self.check_image(t, im, d, hmax)?;
        }
        self.check_selection()?;
        self.check_send_order()?;
        self.check_map()?;
        let n = self.images.len();
        if self.comparison.is_empty() {
            return fail("comparison", "expected the chosen method at least");
        }
        for (j, o) in self.comparison.iter().enumerate() {
            check_outcome(&format!("comparison[{j}]"), o, n, self.prior_residual_entropy_bits)?;
        }
        let first = &self.comparison[0];
        if first.method != self.method || first.selected != self.selected {
            return fail("comparison[0]", "expected the chosen method and its selection first");
        }
        let has_truth = self.images.iter().all(|im| im.truth.is_some());
        for (field, v) in [
            ("classification_accuracy", self.classification_accuracy),
            ("viterbi_accuracy", self.viterbi_accuracy),
        ] {
            match v {
                Some(a) => within(field, a, 0.0, 1.0)?,
                None if has_truth => {
                    return fail(field, "missing although every image has its truth")
                }
                None => {}
            }
        }
        within("log_likelihood", self.log_likelihood, f64::MIN, f64::MAX)
    }

    fn check_image(&self, t: usize, im: &PlanImage, d: usize, hmax: f64) -> Result<(), PlanError> {
        let at = |f: &str| format!("images[{t}].{f}");
        if im.index != t {
            return fail(
                at("index"),
                format!("expected {t} (rows in traverse order), got {}", im.index),
            );
        }
        if !self.states.contains(&im.classification) {
            return fail(at("classification"), format!("{:?} is not a state", im.classification));
        }
        if !im.class_probabilities.is_empty() {
            distribution(&at("class_probabilities"), &im.class_probabilities, d)?;
        }
        distribution(&at("posterior"), &im.posterior, d)?;
        state(&at("viterbi"), Some(im.viterbi), d)?;
        state(&at("truth"), im.truth, d)?;
        state(&at("known"), im.known, d)?;
        if im.cost == Some(0) {
            return fail(at("cost"), "expected a positive integer, got 0");
        }
        within(&at("entropy_before_bits"), im.entropy_before_bits, 0.0, hmax)?;
        within(
            &at("entropy_after_bits"),
            im.entropy_after_bits,
            0.0,
            im.entropy_before_bits + TOL,
        )?;
        if im.selected && im.entropy_after_bits > TOL {
            return fail(
                at("entropy_after_bits"),
                "a returned image has no entropy left, expected 0",
            );
        }
        Ok(())
    }

    fn check_selection(&self) -> Result<(), PlanError> {
        let n = self.images.len();
        subset("selected", &self.selected, n)?;
        let flagged: Vec<usize> =
            self.images.iter().filter(|im| im.selected).map(|im| im.index).collect();
        if flagged != self.selected {
            return fail("selected", "differs from the images flagged as selected");
        }
        let files: Vec<&String> = self.selected.iter().map(|&s| &self.images[s].file).collect();
        if files.len() != self.selected_files.len()
            || files.iter().zip(&self.selected_files).any(|(a, b)| *a != b)
        {
            return fail("selected_files", "expected the files of the selected images");
        }
        match &self.cost_column {
            None if self.budget_unit != "images" => {
                return fail(
                    "budget_unit",
                    format!(
                        "expected \"images\" without a cost column, got {:?}",
                        self.budget_unit
                    ),
                )
            }
            None if self.selected.len() as u64 > self.budget => {
                return fail(
                    "selected",
                    format!("{} images exceed the budget of {}", self.selected.len(), self.budget),
                )
            }
            Some(_) => {
                let mut total: u128 = 0;
                for (t, im) in self.images.iter().enumerate() {
                    let Some(c) = im.cost else {
                        return fail(format!("images[{t}].cost"), "missing under a cost budget");
                    };
                    total += u128::from(c) * u128::from(im.selected);
                }
                if total > u128::from(self.budget) {
                    return fail(
                        "selected",
                        format!("total cost {total} exceeds the budget of {}", self.budget),
                    );
                }
            }
            None => {}
        }
        let prior: f64 = self.images.iter().map(|im| im.entropy_before_bits).sum();
        if (prior - self.prior_residual_entropy_bits).abs() > TOL * (1.0 + prior) {
            return fail(
                "prior_residual_entropy_bits",
                format!(
                    "expected the sum of the entropies before, {prior:.9}, got {}",
                    self.prior_residual_entropy_bits
                ),
            );
        }
        within(
            "expected_residual_entropy_bits",
            self.expected_residual_entropy_bits,
            0.0,
            self.prior_residual_entropy_bits + TOL,
        )?;
        let gain = self.prior_residual_entropy_bits - self.expected_residual_entropy_bits;
        if (gain - self.information_gain_bits).abs() > TOL * (1.0 + prior) {
            return fail(
                "information_gain_bits",
                format!("expected {gain:.9}, got {}", self.information_gain_bits),
            );
        }
        Ok(())
    }
}

fn check_outcome(field: &str, o: &MethodOutcome, n: usize, prior: f64) -> Result<(), PlanError> {
    subset(&format!("{field}.selected"), &o.selected, n)?;
    within(
        &format!("{field}.expected_residual_entropy_bits"),
        o.expected_residual_entropy_bits,
        0.0,
        prior + TOL,
    )?;
    within(&format!("{field}.gap_variance"), o.gap_variance, 0.0, f64::MAX)?;
    let optional = [
        ("realised_residual_entropy_bits", o.realised_residual_entropy_bits, f64::MAX),
        ("label_error", o.label_error, 1.0),
        ("boundary_distance", o.boundary_distance, f64::MAX),
    ];
    for (name, v, hi) in optional {
        if let Some(v) = v {
            within(&format!("{field}.{name}"), v, 0.0, hi)?;
        }
    }
    Ok(())
}
