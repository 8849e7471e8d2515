//! `downlink label-from-map`: training labels from the geologists' unit map and the rover's
//! localisations.

use super::map::MapOptions;
use crate::output::{emit, refuse_input_as_output, Output};
use anyhow::{bail, Result};
use clap::Args;
use downlink::io::{read_table, write_atomic};
use downlink::map::{label_table, LabelSummary, LabelTableParams, UnitMap, DEFAULT_MARGIN};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    about = "Label images from a unit map: the unit at each position, its distance to the nearest \
             boundary, the probability it is right, and a label where the image is far enough \
             from every boundary",
    after_help = "Example:\n  downlink label-from-map --map units.geojson --positions manifest.csv \
                  --position-sigma 5 --margin 2 --out labelled.csv\n\nThe output has the input's \
                  columns and rows, plus unit, boundary_distance_m, label_probability and the \
                  label column; it feeds `texture train` and `fit --supervised` as it is."
)]
pub struct LabelFromMapArgs {
    /// Unit map: GeoJSON FeatureCollection of Polygon/MultiPolygon features (holes allowed)
    #[arg(long, value_name = "FILE")]
    pub map: PathBuf,
    /// CSV with one row per image and its position (a manifest or a traverse)
    #[arg(long, value_name = "CSV")]
    pub positions: PathBuf,
    /// Labelled CSV to write
    #[arg(long, value_name = "CSV")]
    pub out: PathBuf,
    /// An image is labelled when its distance to every boundary is at least MARGIN sigmas
    #[arg(long, default_value_t = DEFAULT_MARGIN)]
    pub margin: f64,
    /// Name of the label column written
    #[arg(long, value_name = "NAME", default_value = "label")]
    pub label_column: String,
    #[command(flatten)]
    pub options: MapOptions,
    /// Print the summary as JSON
    #[arg(long)]
    pub json: bool,
}

/// What `label-from-map` prints.
#[derive(Serialize)]
struct Labelled {
    images: usize,
    #[serde(flatten)]
    summary: LabelSummary,
    margin: f64,
    units: Vec<String>,
    written: String,
}

impl Output for Labelled {
    fn text(&self) -> String {
        format!(
            "{} images: {} labelled, {} ambiguous (closer than {} sigma to a boundary), {} outside \
             every polygon\nunits: {}\nwrote {}\n",
            self.images,
            self.summary.labelled,
            self.summary.ambiguous,
            self.margin,
            self.summary.outside,
            self.units.join(", "),
            self.written
        )
    }
}

pub fn run(a: LabelFromMapArgs) -> Result<()> {
    if !(a.margin.is_finite() && a.margin >= 0.0) {
        bail!("--margin: expected a finite number >= 0, got {}", a.margin);
    }
    refuse_input_as_output(&a.out, &[&a.positions, &a.map])?;
    let map = UnitMap::read(&a.map, &a.options.map_params())?;
    let table = read_table(&a.positions)?;
    let params = LabelTableParams {
        positions: a.options.position_params()?,
        margin: a.margin,
        label_column: a.label_column.clone(),
    };
    let labelled = label_table(&table, &map, &params)?;
    write_atomic(&a.out, &labelled.csv)?;
    let out = Labelled {
        images: table.len(),
        summary: labelled.labels.summary,
        margin: a.margin,
        units: map.units().to_vec(),
        written: a.out.display().to_string(),
    };
    emit(&out, a.json)
}
