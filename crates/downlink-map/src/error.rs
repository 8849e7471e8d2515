//! [`MapError`]: every way reading a map, reading positions or placing a track on a map fails.

use downlink_core::io::{clip_quoted, one_line, IoError};
use thiserror::Error;

/// Errors of the map layer.
///
/// Every message is one line that names the file, the feature (0-based: feature `0` is the
/// first element of the collection's `features` array) and the field, and says what was
/// expected:
///
/// ```text
/// units.geojson: feature 3: geometry: expected Polygon or MultiPolygon, got LineString
/// units.geojson: feature 0: properties.unit: expected a string, got 7
/// units.geojson: feature 2: geometry.coordinates[1]: ring is not closed: first position [10, 0] differs from last [10, 5]
/// track.csv:7: field 'sigma_m': expected a finite number >= 0 (metres), got "-1"
/// ```
///
/// Errors about a table of positions carry the table's 1-based file line, as
/// [`downlink_core::io::Table::error_at`] gives it. Line breaks and other control characters
/// taken from the input are escaped, and long quoted values are cut
/// ([`downlink_core::io::clip_quoted`]), so a message never spans several lines.
///
/// ```
/// use downlink_map::{MapParams, UnitMap};
/// let text = r#"{"type": "FeatureCollection", "features": [
///   {"type": "Feature", "properties": {"unit": "sand"},
///    "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}]}"#;
/// let e = UnitMap::from_geojson_str(text, "units.geojson", &MapParams::default()).unwrap_err();
/// assert_eq!(
///     e.to_string(),
///     "units.geojson: feature 0: geometry: expected Polygon or MultiPolygon, got LineString"
/// );
/// assert_eq!(e.feature(), Some(0));
/// ```
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MapError {
    /// The operating system failed to open or read a file.
    #[error("{}: {}: {}", one(.file), .action, one(&.source.to_string()))]
    Io {
        /// The file, as given by the caller.
        file: String,
        /// What failed, e.g. `cannot open`.
        action: &'static str,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is larger than the limit ([`crate::MAX_MAP_BYTES`] for [`crate::UnitMap::read`]).
    #[error("{}: larger than {limit} bytes, the most a map may have", one(.file))]
    TooLarge {
        /// The file, as given by the caller.
        file: String,
        /// The limit in bytes.
        limit: u64,
    },
    /// The file is not JSON (syntax error, invalid UTF-8, a number out of range, nesting too deep).
    #[error("{}:{line}:{column}: invalid JSON: {}", one(.file), one(.message))]
    Json {
        /// The file, as given by the caller.
        file: String,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the JSON parser expected.
        message: String,
    },
    /// The document as a whole is not a map: not a `FeatureCollection`, no features.
    #[error("{}: {}", one(.file), one(.message))]
    Document {
        /// The file, as given by the caller.
        file: String,
        /// What was wrong and what was expected.
        message: String,
    },
    /// One feature of the collection is not a unit polygon.
    #[error("{}: feature {feature}: {}: {}", one(.file), one(.field), one(.message))]
    Feature {
        /// The file, as given by the caller.
        file: String,
        /// 0-based index of the feature in the collection's `features` array.
        feature: usize,
        /// The member at fault, as a path: `geometry`, `properties.unit`,
        /// `geometry.coordinates[1]` (ring 1 of a Polygon), `geometry.coordinates[2][0]` (outer
        /// ring of polygon 2 of a MultiPolygon), `geometry.coordinates[0][3]` (a position).
        field: String,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A parameter is out of its range (see [`crate::MapParams`], [`crate::PositionParams`]).
    #[error("parameter '{name}': {}", one(.message))]
    Parameter {
        /// The parameter, e.g. `body_radius_m`.
        name: &'static str,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A table of positions is malformed: a missing column, a non-numeric coordinate, a
    /// negative sigma (file, 1-based line and column, as the core's table reader reports them).
    #[error(transparent)]
    Table(#[from] IoError),
    /// The positions cannot be placed on the map: a coordinate system mismatch, or a track
    /// whose bounding box does not meet the map's.
    #[error("{}: {}", one(.file), one(.message))]
    Placement {
        /// The positions' file (or the map's, when the mismatch is the map's).
        file: String,
        /// What was wrong, with a hint.
        message: String,
    },
    /// The map's evidence cannot be combined with the images' (the map rules out every state
    /// the images allow at one image, or a bad trust weight).
    #[error("{}: {}", one(.file), one(.message))]
    Evidence {
        /// The map's file.
        file: String,
        /// What was wrong.
        message: String,
    },
}

impl MapError {
    /// The file the error is about, when there is one.
    pub fn file(&self) -> Option<&str> {
        match self {
            MapError::Io { file, .. }
            | MapError::TooLarge { file, .. }
            | MapError::Json { file, .. }
            | MapError::Document { file, .. }
            | MapError::Feature { file, .. }
            | MapError::Placement { file, .. }
            | MapError::Evidence { file, .. } => Some(file),
            MapError::Table(e) => Some(e.file()),
            MapError::Parameter { .. } => None,
        }
    }

    /// The 0-based feature index, for an error about one feature.
    pub fn feature(&self) -> Option<usize> {
        match self {
            MapError::Feature { feature, .. } => Some(*feature),
            _ => None,
        }
    }

    /// The field at fault (feature member path, table column or parameter), when known.
    pub fn field(&self) -> Option<&str> {
        match self {
            MapError::Feature { field, .. } => Some(field),
            MapError::Parameter { name, .. } => Some(name),
            MapError::Table(e) => e.field(),
            _ => None,
        }
    }

    pub(crate) fn feature_error(
        file: &str,
        feature: usize,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        MapError::Feature {
            file: file.to_owned(),
            feature,
            field: field.into(),
            message: message.into(),
        }
    }

    pub(crate) fn parameter(name: &'static str, message: impl Into<String>) -> Self {
        MapError::Parameter { name, message: message.into() }
    }
}

/// `s` on one line, with long quoted values cut.
fn one(s: &str) -> String {
    clip_quoted(&one_line(s))
}
