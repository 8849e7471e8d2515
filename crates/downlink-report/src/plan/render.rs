//! The report and the traverse figure, drawn from the plan alone.

use super::{Plan, PlanError};
use crate::report::{render_html, Highlight, MethodScore, ReportData, ReportImage, ReportMap};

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
                novelty: im.novelty.as_ref().map(|v| v.percentile),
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
            map: self.report_map(),
            highlights: self.highlights(),
        }
    }

    /// The report's map section, when the plan has a map.
    fn report_map(&self) -> Option<ReportMap> {
        let map = self.map.as_ref()?;
        let coordinates = match map.crs {
            downlink_map::Crs::Planar => "planar metres".to_owned(),
            downlink_map::Crs::LonLat => match map.projection {
                downlink_map::Projection::AzimuthalEquidistant {
                    centre_lon_deg,
                    centre_lat_deg,
                    radius_m,
                } => format!(
                    "longitude and latitude, projected azimuthally about {centre_lat_deg:.5}° N \
                     {centre_lon_deg:.5}° E on a sphere of {radius_m} m"
                ),
                downlink_map::Projection::Identity => "longitude and latitude".to_owned(),
            },
        };
        let trust = if map.trust_fitted {
            format!("its evidence weighted by a trust of {:.3}, fitted to the traverse", map.trust)
        } else {
            format!("its evidence weighted by a trust of {}", map.trust)
        };
        Some(ReportMap {
            chart: self.map_chart()?,
            about: format!("Unit map {} ({coordinates}), {trust}", map.file),
            crossings: map.crossings.clone(),
        })
    }

    /// The returned images that carry a large copy, in traverse order.
    fn highlights(&self) -> Vec<Highlight> {
        self.images
            .iter()
            .filter(|im| im.selected)
            .filter_map(|im| {
                let thumbnail = im.large_thumbnail.clone()?;
                let caption =
                    format!("image {}: {}, classified {}", im.index, im.file, im.classification);
                Some(Highlight { index: im.index, thumbnail, caption })
            })
            .collect()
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
