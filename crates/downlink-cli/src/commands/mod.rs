//! One module per subcommand.

pub mod demo;
pub mod evaluate;
pub mod evaluate_traverses;
pub mod fit;
pub mod fit_classifier;
pub mod fitted;
pub mod label_from_map;
pub mod map;
pub mod model_fit;
pub mod novelty;
pub mod plot;
pub mod posterior;
pub mod run;
pub mod select;
pub mod simulate;
pub mod sweep;
pub mod texture;
pub mod traverse_common;
