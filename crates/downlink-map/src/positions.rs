//! Image positions: [`Track`] (as given, in the map's coordinates) and [`Positions`]
//! (projected metres, with each image's localisation sigma).

use crate::params::{Crs, PositionParams};
use crate::{BoundingBox, MapError, Projection};
use downlink_core::io::Table;
use serde::{Deserialize, Serialize};

/// Image positions as given, one per image in image order: planar metres or lon/lat
/// degrees, with a localisation sigma in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Track {
    file: String,
    crs: Crs,
    coordinates: Vec<[f64; 2]>,
    sigma_m: Vec<f64>,
}

impl Track {
    /// A track from coordinates and sigmas (one each per image).
    ///
    /// # Errors
    /// [`MapError::Parameter`] for lists of different lengths, a non-finite coordinate, a
    /// longitude outside `[-360, 360]` or latitude outside `[-90, 90]` (lon/lat), or a sigma
    /// that is negative or not finite.
    pub fn new(
        file_label: &str,
        crs: Crs,
        coordinates: Vec<[f64; 2]>,
        sigma_m: Vec<f64>,
    ) -> Result<Track, MapError> {
        if coordinates.len() != sigma_m.len() {
            return Err(MapError::parameter(
                "sigma_m",
                format!("{} sigmas for {} positions", sigma_m.len(), coordinates.len()),
            ));
        }
        for (i, (c, &s)) in coordinates.iter().zip(&sigma_m).enumerate() {
            if let Some(problem) = coordinate_problem(crs, *c) {
                return Err(MapError::parameter("coordinates", format!("image {i}: {problem}")));
            }
            if !(s.is_finite() && s >= 0.0) {
                return Err(MapError::parameter(
                    "sigma_m",
                    format!("image {i}: expected a finite number >= 0 (metres), got {s}"),
                ));
            }
        }
        Ok(Track { file: file_label.to_owned(), crs, coordinates, sigma_m })
    }

    /// A track from a table with one row per image (see [`PositionParams`] for the columns).
    ///
    /// # Errors
    /// [`MapError::Parameter`] for invalid parameters; [`MapError::Table`] naming the file,
    /// the 1-based line and the column for a missing column, a coordinate that is not a
    /// finite number (or, lon/lat, out of range), a sigma that is not a finite number `>= 0`.
    ///
    /// ```
    /// use downlink_core::io::parse_table;
    /// use downlink_map::{Crs, PositionParams, Track};
    /// let t = parse_table("id,x,y,sig\na,1,2,0.5\nb,3,4,-1\n".as_bytes(), "track.csv").unwrap();
    /// let p = PositionParams { sigma_column: Some("sig".into()), ..Default::default() };
    /// let e = Track::from_table(&t, Crs::Planar, &p).unwrap_err();
    /// assert_eq!(
    ///     e.to_string(),
    ///     "track.csv:3: field 'sig': expected a finite number >= 0 (metres), got \"-1\""
    /// );
    /// ```
    pub fn from_table(table: &Table, crs: Crs, params: &PositionParams) -> Result<Track, MapError> {
        params.validate()?;
        let (cx, cy) = match &params.position_columns {
            Some((x, y)) => (table.require(x)?, table.require(y)?),
            None => default_columns(table, crs)?,
        };
        let sigma_col = match &params.sigma_column {
            Some(c) => Some(table.require(c)?),
            None => None,
        };
        let mut coordinates = Vec::with_capacity(table.len());
        let mut sigma_m = Vec::with_capacity(table.len());
        for (i, row) in table.records.iter().enumerate() {
            let number = |j: usize, what: &str| -> Result<f64, MapError> {
                let text = &row[j];
                text.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                    table
                        .error_at(i, &table.header[j], format!("expected {what}, got {text:?}"))
                        .into()
                })
            };
            let what = match crs {
                Crs::Planar => "a finite number (metres)",
                Crs::LonLat => "a finite number (degrees)",
            };
            let c = [number(cx, what)?, number(cy, what)?];
            if let Some(problem) = coordinate_problem(crs, c) {
                let j = if (-360.0..=360.0).contains(&c[0]) { cy } else { cx };
                return Err(table.error_at(i, &table.header[j], problem).into());
            }
            let s = match (sigma_col, params.position_sigma_m) {
                (Some(j), _) => {
                    let s = number(j, "a finite number >= 0 (metres)")?;
                    if s < 0.0 {
                        return Err(table
                            .error_at(
                                i,
                                &table.header[j],
                                format!("expected a finite number >= 0 (metres), got {:?}", row[j]),
                            )
                            .into());
                    }
                    s
                }
                (None, Some(s)) => s,
                (None, None) => 0.0,
            };
            coordinates.push(c);
            sigma_m.push(s);
        }
        Ok(Track { file: table.file.clone(), crs, coordinates, sigma_m })
    }

    /// The file the positions came from.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The coordinate reference system of the positions.
    pub fn crs(&self) -> Crs {
        self.crs
    }

    /// The positions as given (`[x, y]` or `[lon, lat]`), in image order.
    pub fn coordinates(&self) -> &[[f64; 2]] {
        &self.coordinates
    }

    /// The localisation sigma of each image, metres.
    pub fn sigma_m(&self) -> &[f64] {
        &self.sigma_m
    }

    /// Number of images.
    pub fn len(&self) -> usize {
        self.coordinates.len()
    }

    /// True for a track without images.
    pub fn is_empty(&self) -> bool {
        self.coordinates.is_empty()
    }

    /// The positions in projected metres.
    ///
    /// # Complexity
    /// `O(n)`.
    pub fn project(&self, projection: &Projection) -> Positions {
        Positions {
            xy: self.coordinates.iter().map(|&c| projection.forward(c)).collect(),
            sigma_m: self.sigma_m.clone(),
        }
    }
}

/// What is wrong with a coordinate pair, if anything.
fn coordinate_problem(crs: Crs, c: [f64; 2]) -> Option<String> {
    if !(c[0].is_finite() && c[1].is_finite()) {
        return Some(format!("expected finite coordinates, got [{}, {}]", c[0], c[1]));
    }
    if crs == Crs::LonLat {
        if !(-360.0..=360.0).contains(&c[0]) {
            return Some(format!(
                "longitude {}: expected degrees in [-360, 360] (are the positions planar metres?)",
                c[0]
            ));
        }
        if !(-90.0..=90.0).contains(&c[1]) {
            return Some(format!(
                "latitude {}: expected degrees in [-90, 90] (are the positions planar metres?)",
                c[1]
            ));
        }
    }
    None
}

/// The default position columns of a table (see [`PositionParams`]).
fn default_columns(table: &Table, crs: Crs) -> Result<(usize, usize), MapError> {
    let order: [(&str, &str); 3] = match crs {
        Crs::Planar => [("easting", "northing"), ("x", "y"), ("lon", "lat")],
        Crs::LonLat => [("lon", "lat"), ("easting", "northing"), ("x", "y")],
    };
    for (x, y) in order {
        if let (Some(i), Some(j)) = (table.column(x), table.column(y)) {
            return Ok((i, j));
        }
    }
    let wanted = order.map(|(x, y)| format!("{x},{y}")).join(" or ");
    Err(downlink_core::io::IoError::parse(
        &table.file,
        Some(table.header_line),
        None::<&str>,
        format!(
            "no position columns: expected {wanted} (or name them); the header has {}",
            downlink_core::io::quoted_list(&table.header)
        ),
    )
    .into())
}

/// Image positions in projected metres with each image's localisation sigma: the
/// position of image `t` is `N(xy[t], sigma_m[t]^2 I)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Positions {
    xy: Vec<[f64; 2]>,
    sigma_m: Vec<f64>,
}

impl Positions {
    /// Positions from projected coordinates (metres) and sigmas, e.g. for a planar map.
    ///
    /// # Errors
    /// [`MapError::Parameter`] for lists of different lengths, a non-finite coordinate, or
    /// a sigma that is negative or not finite.
    pub fn new(xy: Vec<[f64; 2]>, sigma_m: Vec<f64>) -> Result<Positions, MapError> {
        let track = Track::new("", Crs::Planar, xy, sigma_m)?;
        Ok(Positions { xy: track.coordinates, sigma_m: track.sigma_m })
    }

    /// Projected `[x, y]` of every image, metres.
    pub fn xy(&self) -> &[[f64; 2]] {
        &self.xy
    }

    /// Localisation sigma of every image, metres.
    pub fn sigma_m(&self) -> &[f64] {
        &self.sigma_m
    }

    /// Number of images.
    pub fn len(&self) -> usize {
        self.xy.len()
    }

    /// True without images.
    pub fn is_empty(&self) -> bool {
        self.xy.is_empty()
    }

    /// The bounding box of the positions (an empty box, min > max, without images).
    pub fn bbox(&self) -> BoundingBox {
        BoundingBox::of(self.xy.iter().copied())
    }
}
