//! Parameters of reading a map ([`MapParams`]) and a table of positions
//! ([`PositionParams`]), each validated in one place (`validate`).

use crate::MapError;
use serde::{Deserialize, Serialize};

/// The most bytes a map file may have: 256 MiB. [`crate::UnitMap::read`] refuses a larger
/// file before parsing it, and reads at most one byte more than this from any source (a
/// device such as `/dev/zero` included). Parsing holds the JSON tree in memory, up to about
/// ten times the file size.
pub const MAX_MAP_BYTES: u64 = 256 * 1024 * 1024;

/// Mean radius of Mars in metres (the IAU sphere, 3396.19 km): the default
/// [`MapParams::body_radius_m`].
pub const MARS_RADIUS_M: f64 = 3_396_190.0;

/// The coordinate reference system of a map and of the positions placed on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Crs {
    /// Planar coordinates in metres (`x` east, `y` north, e.g. a map-projected easting and
    /// northing), used as they are.
    #[default]
    Planar,
    /// Longitude and latitude in degrees on a sphere of radius [`MapParams::body_radius_m`],
    /// projected around the track (see [`crate::Projection`]). Longitudes lie in
    /// `[-360, 360]` (both the `-180..180` and the `0..360` conventions, east or west
    /// positive), latitudes in `[-90, 90]`. A ring must not jump across the seam of its own
    /// longitude range (use `0..360` for a map across 180°, `-180..180` for one across 0°).
    #[serde(rename = "lonlat")]
    LonLat,
}

/// How to read a map. Defaults: `unit_property = "unit"`, `crs = Planar`,
/// `body_radius_m = MARS_RADIUS_M`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapParams {
    /// The feature property that names the unit (a JSON string). Default `"unit"`.
    pub unit_property: String,
    /// The coordinate reference system of the map. Default [`Crs::Planar`].
    pub crs: Crs,
    /// Radius of the sphere for [`Crs::LonLat`], in metres (unused for [`Crs::Planar`]).
    /// Default [`MARS_RADIUS_M`].
    pub body_radius_m: f64,
}

impl Default for MapParams {
    fn default() -> Self {
        MapParams { unit_property: "unit".into(), crs: Crs::Planar, body_radius_m: MARS_RADIUS_M }
    }
}

impl MapParams {
    /// Checks every field: a non-empty `unit_property`, a finite positive `body_radius_m`.
    ///
    /// ```
    /// let mut p = downlink_map::MapParams::default();
    /// assert!(p.validate().is_ok());
    /// p.body_radius_m = -1.0;
    /// assert_eq!(
    ///     p.validate().unwrap_err().to_string(),
    ///     "parameter 'body_radius_m': expected a finite number > 0 (metres), got -1"
    /// );
    /// ```
    pub fn validate(&self) -> Result<(), MapError> {
        if self.unit_property.is_empty() {
            return Err(MapError::parameter("unit_property", "expected a property name, got \"\""));
        }
        if !(self.body_radius_m.is_finite() && self.body_radius_m > 0.0) {
            return Err(MapError::parameter(
                "body_radius_m",
                format!("expected a finite number > 0 (metres), got {}", self.body_radius_m),
            ));
        }
        Ok(())
    }
}

/// How to read image positions from a table (one row per image, in image order).
///
/// Defaults: no explicit columns (the default rule below), no sigma. One source of the
/// position uncertainty is required: `sigma_column` or `position_sigma_m` (not both), so
/// the default does not validate until one is set.
///
/// **Default column rule.** For a [`Crs::Planar`] map: `easting,northing` when both columns
/// are present, else `x,y`, else `lon,lat` (read as the map's planar coordinates: when those
/// are degrees, placing the track fails and says so). For a [`Crs::LonLat`] map: `lon,lat`
/// (degrees) first, then `easting,northing`, then `x,y` (each read as degrees).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct PositionParams {
    /// The `(x, y)` or `(lon, lat)` columns; `None` for the default rule. Default `None`.
    pub position_columns: Option<(String, String)>,
    /// A column with each image's localisation sigma in metres (finite, `>= 0`).
    /// Default `None`.
    pub sigma_column: Option<String>,
    /// One localisation sigma in metres for every image (finite, `>= 0`). Default `None`.
    pub position_sigma_m: Option<f64>,
}

impl PositionParams {
    /// Positions from the default columns with one sigma for every image.
    pub fn with_sigma(sigma_m: f64) -> Self {
        PositionParams { position_sigma_m: Some(sigma_m), ..Self::default() }
    }

    /// Checks every field: exactly one sigma source, a finite `position_sigma_m >= 0`,
    /// non-empty and distinct column names.
    ///
    /// ```
    /// use downlink_map::PositionParams;
    /// assert!(PositionParams::with_sigma(2.0).validate().is_ok());
    /// let e = PositionParams::default().validate().unwrap_err();
    /// assert!(e.to_string().starts_with("parameter 'position_sigma_m': no position uncertainty"));
    /// ```
    pub fn validate(&self) -> Result<(), MapError> {
        match (&self.sigma_column, self.position_sigma_m) {
            (None, None) => {
                return Err(MapError::parameter(
                    "position_sigma_m",
                    "no position uncertainty: give position_sigma_m (metres) or sigma_column",
                ))
            }
            (Some(_), Some(_)) => {
                return Err(MapError::parameter(
                    "position_sigma_m",
                    "give one of position_sigma_m and sigma_column, not both",
                ))
            }
            (Some(c), None) if c.is_empty() => {
                return Err(MapError::parameter("sigma_column", "expected a column name, got \"\""))
            }
            (None, Some(s)) if !(s.is_finite() && s >= 0.0) => {
                return Err(MapError::parameter(
                    "position_sigma_m",
                    format!("expected a finite number >= 0 (metres), got {s}"),
                ))
            }
            _ => {}
        }
        if let Some((x, y)) = &self.position_columns {
            if x.is_empty() || y.is_empty() || x == y {
                return Err(MapError::parameter(
                    "position_columns",
                    format!("expected two different column names, got {x:?} and {y:?}"),
                ));
            }
        }
        Ok(())
    }
}
