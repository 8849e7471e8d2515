//! [`UnitMap`]: a geologists' unit map read from a GeoJSON FeatureCollection.

use crate::params::{Crs, MapParams, MAX_MAP_BYTES};
use crate::validity::{overlapping_parts, polygon_problem};
use crate::{MapError, Positions, ProjectedMap, Projection, Track};
use downlink_core::io::clip;
use geo::{Coord, LineString, Polygon};
use geojson::{Geometry, GeometryValue, Position};
use serde_json::{Map, Value};
use std::io::Read;
use std::path::Path;

/// One feature of a map: its unit and its polygons (a Polygon is one, a MultiPolygon
/// several), in the file's coordinates.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MapFeature {
    pub unit: usize,
    pub polygons: Vec<Polygon<f64>>,
}

/// A unit map: features in file order, each a Polygon or MultiPolygon (holes allowed)
/// naming its unit in a string property.
///
/// Units are numbered in order of first appearance in the file ([`UnitMap::units`]). Where
/// features overlap, the **first feature in file order** that holds a point gives its unit:
/// that rule defines each unit's region everywhere in this crate (point labels, Gaussian
/// probabilities, crossings). Polygons are closed sets: a point on a ring is held.
///
/// Every polygon is checked when read: closed rings of at least 4 positions, finite
/// coordinates (within range for [`Crs::LonLat`]), and validity as an OGC simple feature
/// (no self-intersecting ring, holes inside their exterior, rings that meet only at single
/// points; the polygons of one MultiPolygon must not overlap). For lon/lat maps the checks
/// run on the degrees as given.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitMap {
    file: String,
    params: MapParams,
    units: Vec<String>,
    features: Vec<MapFeature>,
}

impl UnitMap {
    /// Reads a GeoJSON map, refusing files over [`MAX_MAP_BYTES`] before parsing.
    ///
    /// # Errors
    /// [`MapError::Io`], [`MapError::TooLarge`], and those of [`UnitMap::from_geojson_str`].
    pub fn read(path: &Path, params: &MapParams) -> Result<UnitMap, MapError> {
        params.validate()?;
        let file = path.display().to_string();
        let io = |action, source| MapError::Io { file: file.clone(), action, source };
        let f = std::fs::File::open(path).map_err(|e| io("cannot open", e))?;
        if let Ok(meta) = f.metadata() {
            if meta.is_file() && meta.len() > MAX_MAP_BYTES {
                return Err(MapError::TooLarge { file, limit: MAX_MAP_BYTES });
            }
        }
        Self::from_reader(f, &file, params, MAX_MAP_BYTES)
    }

    /// Reads a GeoJSON map from any reader, taking at most `limit + 1` bytes from it: a
    /// source longer than `limit` bytes is [`MapError::TooLarge`].
    pub fn from_reader(
        reader: impl Read,
        file_label: &str,
        params: &MapParams,
        limit: u64,
    ) -> Result<UnitMap, MapError> {
        params.validate()?;
        let mut bytes = Vec::new();
        reader.take(limit.saturating_add(1)).read_to_end(&mut bytes).map_err(|source| {
            MapError::Io { file: file_label.to_owned(), action: "cannot read", source }
        })?;
        if bytes.len() as u64 > limit {
            return Err(MapError::TooLarge { file: file_label.to_owned(), limit });
        }
        Self::from_bytes(&bytes, file_label, params)
    }

    /// Parses a GeoJSON FeatureCollection of Polygon and MultiPolygon features.
    ///
    /// `file_label` names the source in error messages.
    ///
    /// # Errors
    /// One [`MapError`] for the first problem: invalid JSON ([`MapError::Json`], with line
    /// and column), a document that is not a non-empty FeatureCollection
    /// ([`MapError::Document`]), and per feature ([`MapError::Feature`], 0-based index): a
    /// malformed GeoJSON member, a missing or non-string unit property, a geometry other
    /// than Polygon or MultiPolygon, a ring with fewer than 4 positions, not closed, with a
    /// non-finite or (lon/lat) out-of-range coordinate, or an invalid polygon.
    pub fn from_geojson_str(
        text: &str,
        file_label: &str,
        params: &MapParams,
    ) -> Result<UnitMap, MapError> {
        params.validate()?;
        Self::from_bytes(text.as_bytes(), file_label, params)
    }

    fn from_bytes(bytes: &[u8], file: &str, params: &MapParams) -> Result<UnitMap, MapError> {
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        let doc: Value = serde_json::from_slice(bytes).map_err(|e| json_error(file, &e))?;
        let document = |message: String| MapError::Document { file: file.to_owned(), message };
        let Value::Object(mut doc) = doc else {
            return Err(document(format!(
                "expected a GeoJSON FeatureCollection object, got {}",
                json_kind(&doc)
            )));
        };
        match doc.get("type") {
            Some(Value::String(t)) if t == "FeatureCollection" => {}
            Some(Value::String(t)) => {
                return Err(document(format!(
                    "type: expected \"FeatureCollection\", got {:?}",
                    clip(t)
                )))
            }
            other => {
                return Err(document(format!(
                    "type: expected \"FeatureCollection\", got {}",
                    other.map_or("nothing".into(), json_kind)
                )))
            }
        }
        let features = match doc.remove("features") {
            Some(Value::Array(f)) => f,
            other => {
                return Err(document(format!(
                    "features: expected an array of features, got {}",
                    other.as_ref().map_or("nothing".into(), json_kind)
                )))
            }
        };
        if features.is_empty() {
            return Err(document(
                "features: empty collection: expected at least one Polygon or MultiPolygon feature"
                    .into(),
            ));
        }
        let mut map = UnitMap {
            file: file.to_owned(),
            params: params.clone(),
            units: Vec::new(),
            features: Vec::new(),
        };
        for (i, value) in features.into_iter().enumerate() {
            let (unit, polygons) = map.read_feature(i, value)?;
            let unit = match map.units.iter().position(|u| *u == unit) {
                Some(k) => k,
                None => {
                    map.units.push(unit);
                    map.units.len() - 1
                }
            };
            map.features.push(MapFeature { unit, polygons });
        }
        Ok(map)
    }

    /// The unit name and the checked polygons of feature `i`.
    fn read_feature(
        &self,
        i: usize,
        value: Value,
    ) -> Result<(String, Vec<Polygon<f64>>), MapError> {
        let err =
            |field: &str, message: String| MapError::feature_error(&self.file, i, field, message);
        let Value::Object(mut obj) = value else {
            return Err(err(
                "type",
                format!("expected a Feature object, got {}", json_kind(&value)),
            ));
        };
        match obj.get("type") {
            Some(Value::String(t)) if t == "Feature" => {}
            other => {
                let got = match other {
                    Some(Value::String(t)) => format!("{:?}", clip(t)),
                    Some(v) => json_kind(v),
                    None => "nothing".into(),
                };
                return Err(err("type", format!("expected \"Feature\", got {got}")));
            }
        }
        let unit = self.unit_of(i, obj.get("properties"))?;
        let geometry = match obj.remove("geometry") {
            None | Some(Value::Null) => {
                return Err(err("geometry", "expected Polygon or MultiPolygon, got null".into()))
            }
            Some(g) => serde_json::from_value::<Geometry>(g).map_err(|e| {
                err("geometry", format!("invalid GeoJSON geometry: {}", strip_position(&e)))
            })?,
        };
        let parts: Vec<(String, &Vec<Vec<Position>>)> = match &geometry.value {
            GeometryValue::Polygon { coordinates } => {
                vec![("geometry.coordinates".to_owned(), coordinates)]
            }
            GeometryValue::MultiPolygon { coordinates } => coordinates
                .iter()
                .enumerate()
                .map(|(k, p)| (format!("geometry.coordinates[{k}]"), p))
                .collect(),
            other => {
                return Err(err(
                    "geometry",
                    format!("expected Polygon or MultiPolygon, got {}", other.type_name()),
                ))
            }
        };
        if parts.is_empty() {
            return Err(err(
                "geometry.coordinates",
                "empty MultiPolygon: expected at least one polygon".into(),
            ));
        }
        let mut polygons = Vec::with_capacity(parts.len());
        for (path, rings) in parts {
            polygons.push(self.polygon(i, &path, rings)?);
        }
        if let Some((a, b)) = overlapping_parts(&polygons) {
            return Err(err(
                "geometry.coordinates",
                format!(
                    "polygons {a} and {b} of the MultiPolygon overlap: expected disjoint interiors"
                ),
            ));
        }
        Ok((unit, polygons))
    }

    /// The unit property of feature `i`.
    fn unit_of(&self, i: usize, properties: Option<&Value>) -> Result<String, MapError> {
        let key = &self.params.unit_property;
        let field = format!("properties.{}", clip(key));
        let err = |message: String| MapError::feature_error(&self.file, i, &field, message);
        let props: &Map<String, Value> = match properties {
            Some(Value::Object(p)) => p,
            Some(Value::Null) | None => {
                return Err(err(format!(
                    "missing unit property {:?}: the feature has no properties",
                    clip(key)
                )))
            }
            Some(other) => {
                return Err(MapError::feature_error(
                    &self.file,
                    i,
                    "properties",
                    format!("expected an object, got {}", json_kind(other)),
                ))
            }
        };
        match props.get(key) {
            Some(Value::String(s)) if !s.is_empty() => Ok(s.clone()),
            Some(Value::String(_)) => Err(err("expected a unit name, got \"\"".into())),
            Some(v) => Err(err(format!("expected a string, got {}", json_kind(v)))),
            None => {
                let names: Vec<String> = props.keys().cloned().collect();
                Err(err(format!(
                    "missing unit property {:?}; the feature's properties are {}",
                    clip(key),
                    if names.is_empty() {
                        "none".to_owned()
                    } else {
                        downlink_core::io::quoted_list(&names)
                    }
                )))
            }
        }
    }

    /// One polygon (rings at `path[r]`), checked.
    fn polygon(
        &self,
        i: usize,
        path: &str,
        rings: &[Vec<Position>],
    ) -> Result<Polygon<f64>, MapError> {
        let err =
            |field: String, message: String| MapError::feature_error(&self.file, i, field, message);
        if rings.is_empty() {
            return Err(err(path.to_owned(), "empty polygon: expected an outer ring".into()));
        }
        let mut lines = Vec::with_capacity(rings.len());
        for (r, ring) in rings.iter().enumerate() {
            let field = format!("{path}[{r}]");
            if ring.len() < 4 {
                return Err(err(
                    field,
                    format!(
                        "expected a ring of at least 4 positions (the last repeating the first), got {}",
                        ring.len()
                    ),
                ));
            }
            let mut coords = Vec::with_capacity(ring.len());
            for (k, pos) in ring.iter().enumerate() {
                let (x, y) = match pos.as_slice() {
                    [x, y, ..] => (*x, *y),
                    _ => {
                        return Err(err(
                            format!("{field}[{k}]"),
                            "expected a position [x, y]".into(),
                        ))
                    }
                };
                if !(x.is_finite() && y.is_finite()) {
                    return Err(err(
                        format!("{field}[{k}]"),
                        format!("expected finite coordinates, got [{x}, {y}]"),
                    ));
                }
                if self.params.crs == Crs::LonLat {
                    if !(-360.0..=360.0).contains(&x) {
                        return Err(err(
                            format!("{field}[{k}]"),
                            format!("longitude {x}: expected degrees in [-360, 360] (is the map planar?)"),
                        ));
                    }
                    if !(-90.0..=90.0).contains(&y) {
                        return Err(err(
                            format!("{field}[{k}]"),
                            format!(
                                "latitude {y}: expected degrees in [-90, 90] (is the map planar?)"
                            ),
                        ));
                    }
                }
                coords.push(Coord { x, y });
            }
            let (first, last) = (coords[0], coords[coords.len() - 1]);
            if first != last {
                return Err(err(
                    field,
                    format!(
                        "ring is not closed: first position [{}, {}] differs from last [{}, {}]",
                        first.x, first.y, last.x, last.y
                    ),
                ));
            }
            lines.push(LineString(coords));
        }
        let exterior = lines.remove(0);
        let poly = Polygon::new(exterior, lines);
        if let Some((r, message)) = polygon_problem(&poly) {
            return Err(err(format!("{path}[{r}]"), message));
        }
        Ok(poly)
    }

    /// The file name used in error messages.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The parameters the map was read with.
    pub fn params(&self) -> &MapParams {
        &self.params
    }

    /// The map's coordinate reference system.
    pub fn crs(&self) -> Crs {
        self.params.crs
    }

    /// Unit names in order of first appearance in the file; unit `k` of every index in this
    /// crate is `units()[k]`.
    pub fn units(&self) -> &[String] {
        &self.units
    }

    /// Number of features (at least one).
    pub fn len(&self) -> usize {
        self.features.len()
    }

    /// Always false: a map has at least one feature.
    pub fn is_empty(&self) -> bool {
        self.features.is_empty()
    }

    /// The unit index of feature `i` (0-based, file order).
    pub fn feature_unit(&self, i: usize) -> Option<usize> {
        self.features.get(i).map(|f| f.unit)
    }

    /// The projection for a track on this map: [`Projection::Identity`] for a planar map,
    /// the azimuthal equidistant projection centred on the track
    /// ([`Projection::centred_on`]) for a lon/lat map.
    pub fn projection_for(&self, track: &Track) -> Projection {
        match self.params.crs {
            Crs::Planar => Projection::Identity,
            Crs::LonLat => Projection::centred_on(track.coordinates(), self.params.body_radius_m),
        }
    }

    /// The map in planar metres under `projection`, indexed for queries (see
    /// [`ProjectedMap`]).
    ///
    /// # Errors
    /// [`MapError::Placement`] when the projection is for the other coordinate system.
    ///
    /// # Complexity
    /// `O(E log E)` for `E` edges, plus the resolution of overlapping features (see
    /// [`ProjectedMap`]).
    pub fn project(&self, projection: &Projection) -> Result<ProjectedMap, MapError> {
        if projection.crs() != self.params.crs {
            return Err(MapError::Placement {
                file: self.file.clone(),
                message: format!(
                    "the map is {} but the projection reads {} coordinates",
                    crs_name(self.params.crs),
                    crs_name(projection.crs())
                ),
            });
        }
        let features = self.features.iter().map(|f| (f.unit, f.polygons.as_slice()));
        Ok(ProjectedMap::new(&self.file, &self.units, features, *projection))
    }

    /// Projects the map and the track together ([`UnitMap::projection_for`]) and checks that
    /// they meet.
    ///
    /// # Errors
    /// [`MapError::Placement`] when the track has no positions, when its coordinate system is
    /// not the map's, or when the bounding boxes of the projected map and track do not meet (the message suggests a
    /// coordinate system mix-up, such as lon/lat degrees read as planar metres).
    ///
    /// ```
    /// use downlink_map::{Crs, MapParams, Track, UnitMap};
    /// let text = r#"{"type": "FeatureCollection", "features": [{"type": "Feature",
    ///   "properties": {"unit": "sand"}, "geometry": {"type": "Polygon",
    ///   "coordinates": [[[500000, 4000000], [501000, 4000000], [501000, 4001000],
    ///                    [500000, 4001000], [500000, 4000000]]]}}]}"#;
    /// let map = UnitMap::from_geojson_str(text, "utm.geojson", &MapParams::default()).unwrap();
    /// // Degrees given for a map in metres.
    /// let track = Track::new("track.csv", Crs::Planar, vec![[137.4, -4.6]], vec![1.0]).unwrap();
    /// let e = map.place(&track).unwrap_err().to_string();
    /// assert!(e.starts_with("track.csv: the track (x 137.4..137.4, y -4.6..-4.6) and the map"), "{e}");
    /// assert!(e.contains("do not meet"), "{e}");
    /// ```
    pub fn place(&self, track: &Track) -> Result<(ProjectedMap, Positions), MapError> {
        if track.crs() != self.params.crs {
            return Err(MapError::Placement {
                file: track.file().to_owned(),
                message: format!(
                    "the positions are {} but the map {} is {}",
                    crs_name(track.crs()),
                    self.file,
                    crs_name(self.params.crs)
                ),
            });
        }
        if track.is_empty() {
            return Err(MapError::Placement {
                file: track.file().to_owned(),
                message: "no positions: expected one per image".into(),
            });
        }
        let projection = self.projection_for(track);
        let map = self.project(&projection)?;
        let positions = track.project(&projection);
        let (m, t) = (map.bbox(), positions.bbox());
        let meet = t.min[0] <= m.max[0]
            && m.min[0] <= t.max[0]
            && t.min[1] <= m.max[1]
            && m.min[1] <= t.max[1];
        if !meet {
            let hint = match self.params.crs {
                Crs::Planar => {
                    "are the positions and the map in the same planar coordinates (not lon/lat \
                     degrees read as metres, nor another projection or zone)?"
                }
                Crs::LonLat => {
                    "are both lon/lat in degrees, with the same longitude convention (0..360 or \
                     -180..180, east positive)?"
                }
            };
            return Err(MapError::Placement {
                file: track.file().to_owned(),
                message: format!(
                    "the track (x {}..{}, y {}..{}) and the map {} (x {}..{}, y {}..{}) do not meet \
                     (projected metres): {hint}",
                    short(t.min[0]),
                    short(t.max[0]),
                    short(t.min[1]),
                    short(t.max[1]),
                    self.file,
                    short(m.min[0]),
                    short(m.max[0]),
                    short(m.min[1]),
                    short(m.max[1]),
                ),
            });
        }
        Ok((map, positions))
    }
}

/// A number for a message: at most 7 significant digits.
fn short(v: f64) -> String {
    let s = format!("{v}");
    if s.len() <= 10 {
        s
    } else {
        format!("{v:.7e}").parse::<f64>().map_or(s, |r| format!("{r}"))
    }
}

fn crs_name(crs: Crs) -> &'static str {
    match crs {
        Crs::Planar => "planar (metres)",
        Crs::LonLat => "lon/lat (degrees)",
    }
}

/// A JSON value's kind for messages: `null`, `a number (7)`, `a string "x"`, ...
fn json_kind(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => format!("{b}"),
        Value::Number(n) => format!("{n}"),
        Value::String(s) => format!("{:?}", clip(s)),
        Value::Array(_) => "an array".into(),
        Value::Object(_) => "an object".into(),
    }
}

/// A JSON syntax error at its line and column.
fn json_error(file: &str, e: &serde_json::Error) -> MapError {
    MapError::Json {
        file: file.to_owned(),
        line: e.line(),
        column: e.column(),
        message: strip_position(e),
    }
}

/// A serde_json message without its trailing ` at line L column C`.
fn strip_position(e: &serde_json::Error) -> String {
    let s = e.to_string();
    match s.rfind(" at line ") {
        Some(k) => s[..k].to_owned(),
        None => s,
    }
}
