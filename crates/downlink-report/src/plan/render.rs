//! The report and the traverse figure, drawn from the plan alone.

use super::{Plan, PlanError};
use crate::report::{render_html, MethodScore, ReportData, ReportImage};

impl Plan {
    /// The report's view of the plan: every image, the chosen method and the baselines, the
    /// inputs and the version.
    pub fn report_data(&self) -> ReportData {
        let images = self
            .images
            .iter()
            .map(|im| ReportImage {
                index: im.index,
                file: im.file.clone(),
                thumbnail: im.thumbnail.clone(),
                classification: im.classification.clone(),
                class_probabilities: im.class_probabilities.clone(),
                posterior: im.posterior.clone(),
                viterbi: im.viterbi,
                truth: im.truth,
                selected: im.selected,
                entropy_before_bits: im.entropy_before_bits,
                entropy_after_bits: im.entropy_after_bits,
                priority: im.priority,
                reason: im.reason.clone(),
            })
            .collect();
        let scores = self
            .comparison
            .iter()
            .map(|o| MethodScore {
                method: o.method.name().to_owned(),
                selected: o.selected.clone(),
                expected_residual_entropy_bits: o.expected_residual_entropy_bits,
                realised_residual_entropy_bits: o.realised_residual_entropy_bits,
                label_error: o.label_error,
            })
            .collect();
        let mut inputs = self.inputs.clone();
        inputs.push(("downlink".into(), self.downlink_version.clone()));
        ReportData {
            title: self.title.clone(),
            states: self.states.clone(),
            images,
            method: self.method.name().to_owned(),
            budget: format!("{} {}", self.budget, self.budget_unit),
            prior_residual_entropy_bits: self.prior_residual_entropy_bits,
            scores,
            classification_accuracy: self.classification_accuracy,
            viterbi_accuracy: self.viterbi_accuracy,
            inputs,
            priority_curve: self.priority_curve.clone(),
            cost_unit: self.cost_column.is_some().then(|| self.budget_unit.clone()),
        }
    }

    /// `report.html`, one self-contained page ([`crate::report`]). The same plan gives the same
    /// bytes, so the page can be redrawn from `plan.json`.
    pub fn render_report(&self) -> Result<String, PlanError> {
        Ok(render_html(&self.report_data())?)
    }

    /// The traverse figure (the seed paper's Fig. 3 style): truth, classification, posterior,
    /// the returned images and the first baseline for comparison.
    #[cfg(feature = "plot")]
    pub fn traverse_figure(&self) -> Result<crate::plot::TraverseFigure, PlanError> {
        let rows: Vec<&[f64]> = self.images.iter().map(|im| im.posterior.as_slice()).collect();
        let posterior = downlink_core::Matrix::from_rows(&rows)
            .ok_or_else(|| PlanError::invalid("images", "posteriors of unequal lengths"))?;
        let truth: Option<Vec<usize>> = self.images.iter().map(|im| im.truth).collect();
        Ok(crate::plot::TraverseFigure {
            title: self.title.clone(),
            state_names: self.states.clone(),
            truth,
            classification: self
                .images
                .iter()
                .map(|im| self.states.iter().position(|s| *s == im.classification))
                .collect(),
            posterior,
            selected: self.selected.clone(),
            selected_label: self.method.name().to_owned(),
            comparison: self
                .comparison
                .get(1)
                .map(|o| (o.method.name().to_owned(), o.selected.clone())),
        })
    }
}
