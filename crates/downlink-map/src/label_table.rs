//! A table of image positions labelled from the map: the input's columns and rows as they were,
//! plus `unit`, `boundary_distance_m`, `label_probability` and the label column, ready for
//! `texture train` and `fit --supervised`.

use crate::{label_from_map, MapError, MapLabels, PositionParams, Projection, UnitMap};
use downlink_core::io::Table;
use serde::Serialize;

/// Parameters of [`label_table`].
#[derive(Debug, Clone, PartialEq)]
pub struct LabelTableParams {
    /// Where the positions and their sigmas are (default: the default column rule, no sigma:
    /// one must be given).
    pub positions: PositionParams,
    /// Labels need `boundary_distance_m >= margin * sigma` (default 2).
    pub margin: f64,
    /// Name of the label column written (default `label`).
    pub label_column: String,
}

impl Default for LabelTableParams {
    fn default() -> Self {
        Self {
            positions: PositionParams::default(),
            margin: crate::DEFAULT_MARGIN,
            label_column: "label".into(),
        }
    }
}

/// The columns [`label_table`] adds, before the label column.
pub const ADDED_COLUMNS: [&str; 3] = ["unit", "boundary_distance_m", "label_probability"];

/// The labelled table and what it holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LabelledTable {
    /// The CSV text: the input's header and rows, plus the added columns.
    #[serde(skip)]
    pub csv: Vec<u8>,
    /// The map's answer per row.
    pub labels: MapLabels,
    /// How lon/lat coordinates were projected (the identity for planar maps).
    pub projection: Projection,
}

/// Labels every row of `table` from `map` (see [`label_from_map`]): the positions are read
/// from the table, map and track are projected together, and the CSV keeps every input column
/// and row in order. A unit or label cell is empty where there is none; distances and
/// probabilities are written with enough digits to read back the same `f64`.
///
/// # Errors
/// [`MapError::Parameter`] for bad parameters or when the table already has one of the
/// columns to be added (name another `label_column`, or drop the old columns);
/// [`MapError::Table`] for a missing or malformed position or sigma column;
/// [`MapError::Placement`] when the track does not meet the map.
///
/// ```
/// use downlink_core::io::parse_table;
/// use downlink_map::{label_table, LabelTableParams, MapParams, PositionParams, UnitMap};
/// let text = r#"{"type": "FeatureCollection", "features": [
///   {"type": "Feature", "properties": {"unit": "sand"}, "geometry": {"type": "Polygon",
///    "coordinates": [[[0, 0], [100, 0], [100, 100], [0, 100], [0, 0]]]}}]}"#;
/// let map = UnitMap::from_geojson_str(text, "units.geojson", &Default::default()).unwrap();
/// let table = parse_table("file,x,y\na.png,50,50\nb.png,99,50\n".as_bytes(), "m.csv").unwrap();
/// let params = LabelTableParams { positions: PositionParams::with_sigma(2.0), ..Default::default() };
/// let out = label_table(&table, &map, &params).unwrap();
/// let csv = String::from_utf8(out.csv).unwrap();
/// let lines: Vec<&str> = csv.lines().collect();
/// assert_eq!(lines[0], "file,x,y,unit,boundary_distance_m,label_probability,label");
/// assert!(lines[1].starts_with("a.png,50,50,sand,50,") && lines[1].ends_with(",sand"));
/// assert!(lines[2].starts_with("b.png,99,50,sand,1,") && lines[2].ends_with(",")); // 1 m < 2 x 2 m
/// assert_eq!((out.labels.summary.labelled, out.labels.summary.ambiguous), (1, 1));
/// ```
pub fn label_table(
    table: &Table,
    map: &UnitMap,
    params: &LabelTableParams,
) -> Result<LabelledTable, MapError> {
    if params.label_column.is_empty() {
        return Err(MapError::parameter("label_column", "expected a column name, got \"\""));
    }
    let added = ADDED_COLUMNS.iter().copied().chain([params.label_column.as_str()]);
    for name in added {
        if table.column(name).is_some() {
            return Err(MapError::parameter(
                "label_column",
                format!(
                    "{}: already has a column {name:?}; name another label column, or drop the \
                     old columns",
                    table.file
                ),
            ));
        }
    }
    let track = crate::Track::from_table(table, map.crs(), &params.positions)?;
    let (projected, positions) = map.place(&track)?;
    let labels = label_from_map(&projected, &positions, params.margin)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = table.header.clone();
    header.extend(ADDED_COLUMNS.iter().map(|s| s.to_string()));
    header.push(params.label_column.clone());
    // Writing to memory cannot fail: errors are I/O errors of the sink.
    let _ = w.write_record(&header);
    for (row, l) in table.records.iter().zip(&labels.images) {
        let mut record = row.clone();
        record.push(l.unit.clone().unwrap_or_default());
        record.push(l.boundary_distance_m.to_string());
        record.push(l.label_probability.to_string());
        record.push(l.label.clone().unwrap_or_default());
        let _ = w.write_record(&record);
    }
    let csv = w.into_inner().unwrap_or_default();
    Ok(LabelledTable { csv, labels, projection: *projected.projection() })
}
