//! The downlink plan: everything one run decides and knows about a traverse, as one value.
//!
//! A [`Plan`] holds the inputs and their provenance, one row per image (file, classification
//! and class probabilities, posterior `P(X_t | all Y)`, Viterbi label, the expected entropy
//! `H(X_t | Y)` before and `E[H(X_t | X_S, Y)]` after the return, whether it is returned, the
//! truth when known, and for a returned image its place in the send order and why it was
//! chosen), the chosen subset `S` with `ER(S)`, the send order's prefix curve (`ER` of the first
//! `j` images sent beside the best `j` images: [`downlink_core::select::priority`]), and the
//! baselines of the same budget scored the same way ([`downlink_core::eval::score_methods`]). It is made by [`make_plan`], written as
//! `plan.csv` ([`Plan::to_csv`]) and `plan.json` ([`Plan::to_json`]), read back with every
//! field checked ([`Plan::from_json`]), and drawn as the ground report ([`Plan::render_report`])
//! and the traverse figure ([`Plan::traverse_figure`], feature `plot`). Because the report is
//! drawn from the plan alone, `report.html` can be redrawn from `plan.json` byte for byte.
//!
//! ```
//! use downlink_core::hmm::{Evidence, Hmm};
//! use downlink_report::plan::{make_plan, Plan, PlanInput};
//! use downlink_core::select::{Budget, Method};
//! let hmm = Hmm::new(
//!     vec!["soil".into(), "sand".into()], vec![0.5, 0.5],
//!     downlink_core::Matrix::symmetric_stochastic(2, 0.9),
//!     Some((vec!["soil".into(), "sand".into()], downlink_core::Matrix::symmetric_stochastic(2, 0.9))),
//! ).unwrap();
//! let obs = [0, 0, 0, 1, 1, 1];
//! let input = PlanInput {
//!     files: (0..6).map(|t| format!("img{t}.png")).collect(),
//!     classification: obs.to_vec(),
//!     class_probabilities: vec![],
//!     truth: None,
//!     budget: Budget::Count(2),
//!     ..PlanInput::new(&hmm, Evidence::from_symbols(&hmm, &obs).unwrap())
//! };
//! let plan = make_plan(&input).unwrap();
//! assert_eq!(plan.selected, vec![2, 3]); // both sides of the likely boundary
//! assert_eq!(plan.comparison[0].method, Method::Optimal);
//! // What is written is what is read back.
//! let back = Plan::from_json(&plan.to_json(), "plan.json").unwrap();
//! assert_eq!(back, plan);
//! assert_eq!(back.render_report().unwrap(), plan.render_report().unwrap());
//! // A corrupt file is an error naming the field, never a panic.
//! let bad = plan.to_json().replacen("\"viterbi\": 0", "\"viterbi\": 7", 1);
//! let err = Plan::from_json(&bad, "plan.json").unwrap_err().to_string();
//! assert!(err.contains("images[0].viterbi"), "{err}");
//! ```

mod build;
mod check_plan;
mod error;
mod files;
pub mod images;
mod input;
mod map;
mod priority;
mod render;
mod simulation;
mod thumbnail_json;

pub use build::make_plan;
pub use error::PlanError;
pub use images::{
    classify_table, from_images, input_provenance, plan_classified, BudgetSpec, Classified,
    EvidenceKind, ImagePlan, ImagePlanInput, ImagePlanParams, MapSource, PlanFit,
};
pub use input::{PlanInput, PlanNovelty};
pub use map::{PlanMap, PlanMapInput};
pub use simulation::SimulationRecord;

use crate::report::Thumbnail;
use downlink_core::eval::MethodOutcome;
use downlink_core::select::{Method, PrefixPoint};
use downlink_texture::texture::pipeline::Novelty;
use serde::{Deserialize, Serialize};

/// The format tag of `plan.json`; [`Plan::from_json`] refuses others.
pub const PLAN_FORMAT: &str = "downlink-plan/1";

/// One image of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanImage {
    /// 0-based position along the traverse (equal to the row's position in [`Plan::images`]).
    pub index: usize,
    /// The image file, as the manifest or folder names it.
    pub file: String,
    /// The onboard classification (a state name).
    pub classification: String,
    /// The classifier's probability of each state (empty when it gave none).
    pub class_probabilities: Vec<f64>,
    /// The posterior marginal `P(X_t | all Y)`, one probability per state.
    pub posterior: Vec<f64>,
    /// The state on the Viterbi path.
    pub viterbi: usize,
    /// The true state, when the manifest has it.
    pub truth: Option<usize>,
    /// The state already known (from an earlier downlink), used as evidence.
    pub known: Option<usize>,
    /// The traverse (e.g. site) the image belongs to, when the plan spans several.
    pub segment: Option<String>,
    /// The image's size in the unit of the cost budget, for a cost budget.
    pub cost: Option<u64>,
    /// Whether the chosen method returns this image.
    pub selected: bool,
    /// `H(X_t | Y)` before the return (bits).
    pub entropy_before_bits: f64,
    /// `E[H(X_t | X_S, Y)]` after the return (bits; 0 for a returned image).
    pub entropy_after_bits: f64,
    /// A small copy of the image for the report.
    pub thumbnail: Option<Thumbnail>,
    /// The place of a returned image in the send order (1 = send first;
    /// [`downlink_core::select::priority`]); `None` for the other images and in plans written
    /// without a send order.
    #[serde(default)]
    pub priority: Option<usize>,
    /// Why a returned image was chosen, one line ([`downlink_core::eval::reasons()`]; image
    /// numbers are 0-based indices); `None` for the other images and in plans written without
    /// a send order.
    #[serde(default)]
    pub reason: Option<String>,
    /// Where the image was taken, in the map's projected metres (`[x east, y north]`); only in
    /// plans with a map ([`Plan::map`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 2]>,
    /// The localisation sigma of that position (metres), with a map.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_sigma_m: Option<f64>,
    /// Distance along the track from the first image (metres), with a map.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub along_track_m: Option<f64>,
    /// The map's unit at the position (`None` off the map or without a map).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map_unit: Option<String>,
    /// A large copy of the image (the report's view of the first and last returned images).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub large_thumbnail: Option<Thumbnail>,
    /// How unlike the training images this image is, when the classifier has a novelty model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub novelty: Option<Novelty>,
    /// Whether the image is returned for its novelty (DEMUD's pick, or the novelty budget's).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub novel: bool,
}

macro_rules! plan_struct {
    ($(#[$sm:meta])* pub struct Plan { $($(#[$fm:meta])* pub $f:ident : $t:ty,)* }) => {
        $(#[$sm])*
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(try_from = "Unchecked")]
        pub struct Plan { $($(#[$fm])* pub $f: $t,)* }

        /// The same fields as read, before [`Plan::validate`].
        #[derive(Deserialize)]
        struct Unchecked { $($(#[$fm])* $f: $t,)* }

        impl TryFrom<Unchecked> for Plan {
            type Error = PlanError;
            fn try_from(u: Unchecked) -> Result<Self, PlanError> {
                let plan = Plan { $($f: u.$f,)* };
                plan.validate()?;
                Ok(plan)
            }
        }
    };
}

plan_struct! {
    /// A downlink plan (see the [module documentation](self)). Deserialising checks every field
    /// ([`Plan::validate`]).
    pub struct Plan {
        /// [`PLAN_FORMAT`].
        pub format: String,
        /// Version of downlink that made the plan.
        pub downlink_version: String,
        /// Title of the report.
        pub title: String,
        /// Inputs and their provenance, in order (e.g. `classifier`, `model`, `images`,
        /// `manifest`); a JSON object.
        #[serde(with = "ordered_pairs")]
        pub inputs: Vec<(String, String)>,
        /// Names of the states, in state-index order.
        pub states: Vec<String>,
        /// The method whose subset is returned.
        pub method: Method,
        /// The budget: a number of images, or a total cost in the unit of [`Plan::cost_column`].
        pub budget: u64,
        /// `"images"`, or the name of the cost column.
        pub budget_unit: String,
        /// The manifest column holding each image's cost, for a cost budget.
        pub cost_column: Option<String>,
        /// Seed of the random method.
        pub seed: u64,
        /// The returned images (0-based, ascending).
        pub selected: Vec<usize>,
        /// Their files.
        pub selected_files: Vec<String>,
        /// `ER(selected)` in bits.
        pub expected_residual_entropy_bits: f64,
        /// `ER({}) = sum_t H(X_t | Y)` in bits.
        pub prior_residual_entropy_bits: f64,
        /// `ER({}) - ER(selected)` in bits.
        pub information_gain_bits: f64,
        /// `ln P(Y)` under the model (nats).
        pub log_likelihood: f64,
        /// Fraction of images classified as their true state, when the truth is known.
        pub classification_accuracy: Option<f64>,
        /// Fraction of images whose Viterbi state is the truth, when the truth is known.
        pub viterbi_accuracy: Option<f64>,
        /// The chosen method first, then the baselines of the same budget.
        pub comparison: Vec<MethodOutcome>,
        /// One row per image, in traverse order.
        pub images: Vec<PlanImage>,
        /// Images left out because they could not be read or decoded (`run
        /// --skip-bad-images`), in manifest order; empty, and absent from older plan.json
        /// files, otherwise.
        #[serde(default)]
        pub skipped_images: Vec<SkippedImage>,
        /// The prefix curve of the send order: for `j = 0..=k`, `ER` of the first `j` images
        /// sent, the least `ER` of any `j` images when known, and their total cost under a cost
        /// budget ([`PrefixPoint`]); empty, and absent from older plan.json files, in plans
        /// written without a send order.
        #[serde(default)]
        pub priority_curve: Vec<PrefixPoint>,
        /// The unit map and every mapped boundary crossing with where the posterior places it
        /// ([`PlanMap`]); absent without a map.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub map: Option<PlanMap>,
        /// The novelty budget of the optimum (a count, or a share of a cost budget); absent
        /// without one.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub novelty_budget: Option<f64>,
        /// The model-fit check of the classifications ([`downlink_core::eval::ModelFit`]);
        /// absent when none was asked for.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub model_fit: Option<downlink_core::eval::ModelFit>,
    }
}

/// An image that `run --skip-bad-images` left out of the plan.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SkippedImage {
    /// The `file` value of its manifest row (or its name in the image folder).
    pub file: String,
    /// Why it was left out: the one-line error of reading it.
    pub error: String,
}

impl Plan {
    /// Number of images.
    pub fn len(&self) -> usize {
        self.images.len()
    }

    /// True for a plan without images (never, for a valid plan).
    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }
}

/// `Vec<(String, String)>` as a JSON object, keeping the order.
mod ordered_pairs {
    use serde::de::{MapAccess, Visitor};
    use serde::ser::SerializeMap;
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[(String, String)], s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(v.len()))?;
        for (k, x) in v {
            m.serialize_entry(k, x)?;
        }
        m.end()
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(String, String)>, D::Error> {
        struct Pairs;
        impl<'de> Visitor<'de> for Pairs {
            type Value = Vec<(String, String)>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of strings")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some(pair) = map.next_entry::<String, String>()? {
                    out.push(pair);
                }
                Ok(out)
            }
        }
        d.deserialize_map(Pairs)
    }
}
