//! `downlink.UnitMap`, `downlink.MapLabels`, `downlink.label_from_map`,
//! `downlink.map_probabilities`, `downlink.map_state_probabilities`, and the map's evidence of
//! `select`, `evaluate` and `Hmm.posterior` (`map`, `positions`, `sigma`, `map_trust`).
//!
//! Positions arrive as an `(n, 2)` array in the map's coordinates (planar metres, or longitude
//! and latitude in degrees) with a localisation sigma in metres (one number, or one per image);
//! every call places them on the map as the command line does (`UnitMap::place`: the
//! projection about the track for a lon/lat map, and the check that track and map meet), so the
//! answers are the command line's on the same positions.

use crate::args;
use crate::convert::{
    asarray, error, f64_arg, matrix, matrix_out, names, path_arg, shape_text, str_arg, vector,
};
use crate::model::Hmm;
use downlink::hmm::Evidence;
use downlink::map::{
    self as lib, Crs, MapError, MapEvidence, MapParams, MapTrust, Positions, ProjectedMap, Track,
    DEFAULT_MAP_TRUST, DEFAULT_MARGIN, MARS_RADIUS_M, MAX_MAP_BYTES,
};
use downlink::Matrix;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyDict, PyString};
use std::io::Read;

// The defaults written in the Python signatures (`text_signature`, which takes literals only)
// and in python/downlink/__init__.pyi are the library's; a build fails here when one changes.
// margin: label_from_map. body_radius_m: UnitMap.load and UnitMap.from_geojson. map_trust:
// select and evaluate (selection.rs) and Hmm.posterior (model.rs).
const _: () = assert!(DEFAULT_MARGIN.to_bits() == 2.0f64.to_bits(), "margin=2.0");
const _: () = assert!(MARS_RADIUS_M.to_bits() == 3_396_190.0f64.to_bits(), "body_radius_m");
const _: () = match DEFAULT_MAP_TRUST {
    MapTrust::Fixed(w) => assert!(w.to_bits() == 0.25f64.to_bits(), "map_trust=0.25"),
    MapTrust::Auto => panic!("map_trust=0.25"),
};

/// The name of positions given as an array, in messages (a file name for the command line).
const POSITIONS: &str = "positions";

/// The name of a map given as GeoJSON text or a mapping, in messages.
const GEOJSON: &str = "geojson";

/// A geologists' unit map: a GeoJSON FeatureCollection of Polygon and MultiPolygon features
/// (holes allowed) whose string property `unit_property` names the unit. Read one with
/// `UnitMap.load(path)` or `UnitMap.from_geojson(text_or_mapping)`.
#[pyclass(name = "UnitMap", module = "downlink", frozen)]
pub struct UnitMap {
    /// The library's map.
    pub inner: lib::UnitMap,
    /// The GeoJSON it was read from (for pickling).
    source: Vec<u8>,
}

impl UnitMap {
    /// A map from GeoJSON bytes, with the interpreter released.
    fn parse(py: Python<'_>, bytes: Vec<u8>, file: &str, params: &MapParams) -> PyResult<Self> {
        let inner = py
            .detach(|| lib::UnitMap::from_reader(&bytes[..], file, params, MAX_MAP_BYTES))
            .map_err(|e| match e {
                MapError::Json { .. } if file == GEOJSON && looks_like_a_file(&bytes) => {
                    error(format!(
                        "{GEOJSON}: expected GeoJSON text, got the file name {:?}; read a file \
                         with UnitMap.load(path)",
                        String::from_utf8_lossy(&bytes)
                    ))
                }
                e => error(e),
            })?;
        Ok(Self { inner, source: bytes })
    }
}

/// The reading parameters from the arguments (their defaults: "unit", "planar", Mars).
fn map_params(
    unit_property: &Bound<'_, PyAny>,
    crs: &Bound<'_, PyAny>,
    body_radius_m: &Bound<'_, PyAny>,
) -> PyResult<MapParams> {
    let mut p = MapParams {
        unit_property: str_arg(unit_property, "unit_property")?,
        ..MapParams::default()
    };
    p.crs = match str_arg(crs, "crs")?.as_str() {
        "planar" => Crs::Planar,
        "lonlat" => Crs::LonLat,
        other => {
            return Err(error(format!("crs: expected \"planar\" or \"lonlat\", got {other:?}")))
        }
    };
    p.body_radius_m = f64_arg(body_radius_m, "body_radius_m")?;
    p.validate().map_err(error)?;
    Ok(p)
}

fn crs_name(crs: Crs) -> &'static str {
    match crs {
        Crs::Planar => "planar",
        Crs::LonLat => "lonlat",
    }
}

#[pymethods]
impl UnitMap {
    /// Reads a GeoJSON map file (at most 256 MiB), as the command line's --map does.
    #[staticmethod]
    #[pyo3(
        signature = (path, unit_property=args::text("unit"), crs=args::text("planar"),
                     body_radius_m=args::float(MARS_RADIUS_M)),
        text_signature = "(path, unit_property=\"unit\", crs=\"planar\", body_radius_m=3396190.0)"
    )]
    fn load(
        py: Python<'_>,
        path: &Bound<'_, PyAny>,
        unit_property: Py<PyAny>,
        crs: Py<PyAny>,
        body_radius_m: Py<PyAny>,
    ) -> PyResult<Self> {
        let path = path_arg(path, "path")?;
        let params = map_params(unit_property.bind(py), crs.bind(py), body_radius_m.bind(py))?;
        let file = path.display().to_string();
        py.detach(|| {
            // The bytes are kept for pickling; any failure to read them is the library's
            // reading error, with its message.
            let bytes = std::fs::File::open(&path).ok().and_then(|f| {
                let small = f.metadata().is_ok_and(|m| m.is_file() && m.len() <= MAX_MAP_BYTES);
                let mut bytes = Vec::new();
                (small && f.take(MAX_MAP_BYTES + 1).read_to_end(&mut bytes).is_ok())
                    .then_some(bytes)
            });
            match bytes {
                Some(bytes) => {
                    let inner =
                        lib::UnitMap::from_reader(&bytes[..], &file, &params, MAX_MAP_BYTES)?;
                    Ok(Self { inner, source: bytes })
                }
                None => lib::UnitMap::read(&path, &params)
                    .map(|inner| Self { inner, source: Vec::new() }),
            }
        })
        .map_err(error)
    }

    /// A map from GeoJSON text (str or bytes) or a GeoJSON mapping (a dict, or an object with
    /// `__geo_interface__`); messages name it "geojson".
    #[staticmethod]
    #[pyo3(
        signature = (geojson, unit_property=args::text("unit"), crs=args::text("planar"),
                     body_radius_m=args::float(MARS_RADIUS_M)),
        text_signature = "(geojson, unit_property=\"unit\", crs=\"planar\", body_radius_m=3396190.0)"
    )]
    fn from_geojson(
        py: Python<'_>,
        geojson: &Bound<'_, PyAny>,
        unit_property: Py<PyAny>,
        crs: Py<PyAny>,
        body_radius_m: Py<PyAny>,
    ) -> PyResult<Self> {
        let params = map_params(unit_property.bind(py), crs.bind(py), body_radius_m.bind(py))?;
        let bytes = geojson_bytes(geojson)?;
        Self::parse(py, bytes, GEOJSON, &params)
    }

    #[staticmethod]
    #[pyo3(name = "_from_pickle")]
    fn from_pickle(
        py: Python<'_>,
        source: Vec<u8>,
        file: String,
        unit_property: String,
        crs: String,
        body_radius_m: f64,
    ) -> PyResult<Self> {
        let params = map_params(
            &unit_property.into_pyobject(py)?.into_any(),
            &crs.into_pyobject(py)?.into_any(),
            &body_radius_m.into_pyobject(py)?.into_any(),
        )?;
        Self::parse(py, source, &file, &params)
    }

    /// Pickles as its GeoJSON bytes and reading parameters.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>, String, String, String, f64))> {
        if self.source.is_empty() {
            return Err(error(format!(
                "{}: the map's file could not be kept to pickle it; read it again with \
                 UnitMap.load",
                self.inner.file()
            )));
        }
        let make = py.get_type::<UnitMap>().getattr("_from_pickle")?;
        let p = self.inner.params();
        Ok((
            make,
            (
                PyBytes::new(py, &self.source),
                self.inner.file().to_owned(),
                p.unit_property.clone(),
                crs_name(p.crs).to_owned(),
                p.body_radius_m,
            ),
        ))
    }

    /// Unit names in order of first appearance in the file: the columns of map_probabilities.
    #[getter]
    fn units(&self) -> Vec<String> {
        self.inner.units().to_vec()
    }

    /// The coordinates of the map and of positions placed on it: "planar" (metres) or
    /// "lonlat" (degrees).
    #[getter]
    fn crs(&self) -> &'static str {
        crs_name(self.inner.crs())
    }

    /// The feature property that names the unit.
    #[getter]
    fn unit_property(&self) -> String {
        self.inner.params().unit_property.clone()
    }

    /// Radius of the sphere for a lon/lat map, metres.
    #[getter]
    fn body_radius_m(&self) -> f64 {
        self.inner.params().body_radius_m
    }

    /// The name of the map in messages: the path it was read from, or "geojson".
    #[getter]
    fn file(&self) -> String {
        self.inner.file().to_owned()
    }

    /// Number of features.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<UnitMap>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "UnitMap(file={:?}, crs={:?}, features={}, units={:?})",
            self.inner.file(),
            crs_name(self.inner.crs()),
            self.inner.len(),
            self.inner.units()
        )
    }
}

/// The bytes of GeoJSON given as text, bytes or a mapping.
fn geojson_bytes(obj: &Bound<'_, PyAny>) -> PyResult<Vec<u8>> {
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(s.to_cow()?.as_bytes().to_vec());
    }
    if let Ok(b) = obj.cast::<PyBytes>() {
        return Ok(b.as_bytes().to_vec());
    }
    if let Ok(b) = obj.cast::<PyByteArray>() {
        return Ok(b.to_vec());
    }
    let type_name = || obj.get_type().name().map_or_else(|_| "object".into(), |n| n.to_string());
    if obj.hasattr("__fspath__").unwrap_or(false) {
        return Err(error(format!(
            "{GEOJSON}: expected GeoJSON text or a mapping, got a path ({}); read a file with \
             UnitMap.load(path)",
            type_name()
        )));
    }
    let mapping = if obj.is_instance_of::<PyDict>() {
        obj.clone()
    } else if let Ok(g) = obj.getattr("__geo_interface__") {
        g
    } else {
        return Err(error(format!(
            "{GEOJSON}: expected GeoJSON text (str or bytes) or a mapping (a dict, or an object \
             with __geo_interface__), got {}",
            type_name()
        )));
    };
    let py = obj.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("allow_nan", false)?;
    let text = py
        .import("json")?
        .call_method("dumps", (mapping,), Some(&kwargs))
        .map_err(|e| error(format!("{GEOJSON}: cannot be written as JSON: {}", e.value(py))))?;
    Ok(str_arg(&text, GEOJSON)?.into_bytes())
}

/// Whether text that is not JSON names an existing file (a path given for GeoJSON text).
fn looks_like_a_file(bytes: &[u8]) -> bool {
    let Ok(s) = std::str::from_utf8(bytes) else { return false };
    s.len() < 4096 && !s.trim_start().starts_with('{') && std::path::Path::new(s).is_file()
}

/// The `UnitMap` behind a Python argument.
pub fn map_arg<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, UnitMap>> {
    obj.cast::<UnitMap>().cloned().map_err(|_| {
        let t = obj.get_type().name().map_or_else(|_| "object".into(), |n| n.to_string());
        error(format!(
            "map: expected a downlink.UnitMap (read one with UnitMap.load(path)), got {t}"
        ))
    })
}

/// The localisation sigma of `n` images: one number for all, or one per image.
fn sigmas(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    if asarray(obj, "sigma")?.ndim() == 0 {
        return Ok(vec![f64_arg(obj, "sigma")?; n]);
    }
    let v = vector(obj, "sigma")?;
    if v.len() != n {
        return Err(error(format!(
            "sigma: expected a number or one value per image ({n}), got {} values",
            v.len()
        )));
    }
    Ok(v)
}

/// The track of `(n, 2)` positions in the map's coordinates with their sigmas.
fn track(
    map: &lib::UnitMap,
    positions: &Bound<'_, PyAny>,
    sigma: &Bound<'_, PyAny>,
) -> PyResult<Track> {
    let what = match map.crs() {
        Crs::Planar => "x, y in metres",
        Crs::LonLat => "lon, lat in degrees",
    };
    let arr = asarray(positions, POSITIONS)?;
    if arr.ndim() != 2 || arr.shape()[1] != 2 {
        return Err(error(format!(
            "{POSITIONS}: expected an (n, 2) array ({what}, one row per image), got an array of \
             shape {}",
            shape_text(arr.shape())
        )));
    }
    let m = matrix(positions, POSITIONS)?;
    let xy: Vec<[f64; 2]> = (0..m.rows()).map(|t| [m.get(t, 0), m.get(t, 1)]).collect();
    let sigma = sigmas(sigma, xy.len())?;
    Track::new(POSITIONS, map.crs(), xy, sigma).map_err(|e| match e {
        MapError::Parameter { name: "coordinates", message } => {
            error(format!("{POSITIONS}: {message}"))
        }
        MapError::Parameter { name: "sigma_m", message } => error(format!("sigma: {message}")),
        e => error(e),
    })
}

/// Map and positions projected together and checked to meet (`UnitMap::place`), with the
/// interpreter released.
fn place(
    py: Python<'_>,
    map: &lib::UnitMap,
    positions: &Bound<'_, PyAny>,
    sigma: &Bound<'_, PyAny>,
) -> PyResult<(ProjectedMap, Positions)> {
    let track = track(map, positions, sigma)?;
    py.detach(|| map.place(&track)).map_err(error)
}

/// What label_from_map returns: per image, its unit, distance to the nearest boundary, the
/// probability that the unit is right, and the label; and the counts.
#[pyclass(module = "downlink", frozen)]
pub struct MapLabels {
    /// The unit at each position by the first-feature rule (None outside every polygon).
    #[pyo3(get)]
    unit: Vec<Option<String>>,
    /// Distance in metres to the nearest polygon edge of any feature (holes and the map's
    /// outer edges included), (n,) float64; 0 on a boundary.
    #[pyo3(get)]
    boundary_distance_m: Py<PyArray1<f64>>,
    /// Gaussian mass of the unit's region under N(position, sigma^2 I) (outside every polygon:
    /// the mass outside every polygon), (n,) float64.
    #[pyo3(get)]
    label_probability: Py<PyArray1<f64>>,
    /// The unit where boundary_distance_m >= margin x sigma, else None.
    #[pyo3(get)]
    label: Vec<Option<String>>,
    /// Images with a label.
    #[pyo3(get)]
    labelled: usize,
    /// Images inside a unit but closer than margin x sigma to a boundary.
    #[pyo3(get)]
    ambiguous: usize,
    /// Images outside every polygon.
    #[pyo3(get)]
    outside: usize,
    /// The margin in sigmas the labels were made with.
    #[pyo3(get)]
    margin: f64,
}

/// The pickled state of MapLabels.
type LabelsState =
    (Vec<Option<String>>, Vec<f64>, Vec<f64>, Vec<Option<String>>, (usize, usize, usize), f64);

#[pymethods]
impl MapLabels {
    #[staticmethod]
    #[pyo3(name = "_from_state")]
    fn from_state(py: Python<'_>, state: LabelsState) -> Self {
        let (unit, distance, probability, label, (labelled, ambiguous, outside), margin) = state;
        MapLabels {
            unit,
            boundary_distance_m: PyArray1::from_vec(py, distance).unbind(),
            label_probability: PyArray1::from_vec(py, probability).unbind(),
            label,
            labelled,
            ambiguous,
            outside,
            margin,
        }
    }

    /// Pickles as its lists and numbers.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (LabelsState,))> {
        let make = py.get_type::<MapLabels>().getattr("_from_state")?;
        let state = (
            self.unit.clone(),
            self.boundary_distance_m.bind(py).to_vec()?,
            self.label_probability.bind(py).to_vec()?,
            self.label.clone(),
            (self.labelled, self.ambiguous, self.outside),
            self.margin,
        );
        Ok((make, (state,)))
    }

    /// Number of images.
    fn __len__(&self) -> usize {
        self.unit.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "MapLabels(images={}, labelled={}, ambiguous={}, outside={}, margin={:?})",
            self.unit.len(),
            self.labelled,
            self.ambiguous,
            self.outside,
            self.margin
        )
    }
}

/// Labels every image from the map, as `downlink label-from-map` does: the unit at its
/// position (the first feature in file order that holds it; a point on a ring is held), its
/// distance to the nearest boundary, the probability that the unit is right under
/// N(position, sigma^2 I), and the unit as a label when the position is at least `margin`
/// sigmas from every boundary. `positions` is an (n, 2) array in the map's coordinates
/// (planar metres, or lon/lat degrees), `sigma` the localisation sigma in metres (one number or
/// one per image).
#[pyfunction]
#[pyo3(
    signature = (map, positions, sigma, margin=args::float(DEFAULT_MARGIN)),
    text_signature = "(map, positions, sigma, margin=2.0)"
)]
pub fn label_from_map(
    py: Python<'_>,
    map: &Bound<'_, PyAny>,
    positions: &Bound<'_, PyAny>,
    sigma: &Bound<'_, PyAny>,
    margin: Py<PyAny>,
) -> PyResult<MapLabels> {
    let map = map_arg(map)?;
    let margin = f64_arg(margin.bind(py), "margin")?;
    let (projected, at) = place(py, &map.get().inner, positions, sigma)?;
    let labels = py.detach(|| lib::label_from_map(&projected, &at, margin)).map_err(error)?;
    let images = &labels.images;
    Ok(MapLabels {
        unit: images.iter().map(|i| i.unit.clone()).collect(),
        boundary_distance_m: PyArray1::from_iter(py, images.iter().map(|i| i.boundary_distance_m))
            .unbind(),
        label_probability: PyArray1::from_iter(py, images.iter().map(|i| i.label_probability))
            .unbind(),
        label: images.iter().map(|i| i.label.clone()).collect(),
        labelled: labels.summary.labelled,
        ambiguous: labels.summary.ambiguous,
        outside: labels.summary.outside,
        margin: labels.margin,
    })
}

/// The probability of every unit at each position under N(position, sigma^2 I): an
/// (n, len(map.units) + 1) float64 array, columns in `map.units` order and last the
/// probability of falling outside every polygon; rows sum to 1.
#[pyfunction]
pub fn map_probabilities<'py>(
    py: Python<'py>,
    map: &Bound<'py, PyAny>,
    positions: &Bound<'py, PyAny>,
    sigma: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let map = map_arg(map)?;
    let (projected, at) = place(py, &map.get().inner, positions, sigma)?;
    let out = py
        .detach(|| {
            let cols = projected.units().len() + 1;
            let mut out = Matrix::zeros(at.len(), cols);
            for (t, (xy, &s)) in at.xy().iter().zip(at.sigma_m()).enumerate() {
                let p = lib::unit_probabilities(&projected, xy[0], xy[1], s)?;
                out.row_mut(t).copy_from_slice(&p);
            }
            Ok::<_, MapError>(out)
        })
        .map_err(error)?;
    matrix_out(py, &out)
}

/// The state names of a model or a list of str.
fn state_names(obj: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    match obj.cast::<Hmm>() {
        Ok(h) => Ok(h.get().inner.states().to_vec()),
        Err(_) => names(Some(obj), "state_names", 0),
    }
}

/// The map's evidence about a model's states at each position, p_t(x) = P_map(unit x) +
/// P_map(outside) / d: an (n, d) float64 array, columns in the order of `state_names` (a list
/// of state names, or a downlink.Hmm); rows sum to 1. Every unit of the map must be a state.
/// (The former keyword `states=` still works, with a DeprecationWarning.)
#[pyfunction]
#[pyo3(
    signature = (map, positions, sigma, state_names=None, **renamed),
    text_signature = "(map, positions, sigma, state_names)"
)]
pub fn map_state_probabilities<'py>(
    py: Python<'py>,
    map: &Bound<'py, PyAny>,
    positions: &Bound<'py, PyAny>,
    sigma: &Bound<'py, PyAny>,
    state_names: Option<&Bound<'py, PyAny>>,
    renamed: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let old = args::renamed(py, "map_state_probabilities", renamed, &[("states", "state_names")])?;
    let given = args::either(state_names, old[0].as_ref(), "state_names", "states")?;
    let given = args::required(given, "map_state_probabilities", "state_names")?;
    let map = map_arg(map)?;
    let states = self::state_names(given)?;
    let (projected, at) = place(py, &map.get().inner, positions, sigma)?;
    let out = py.detach(|| lib::state_probabilities(&projected, &at, &states)).map_err(error)?;
    matrix_out(py, &out)
}

/// `map_trust`: a weight in [0, 1], or "auto"; without it the library's default (the command
/// line's).
pub fn trust_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<MapTrust> {
    let Some(obj) = obj else { return Ok(DEFAULT_MAP_TRUST) };
    if let Ok(s) = obj.cast::<PyString>() {
        return s.to_cow()?.parse::<MapTrust>().map_err(|e| error(format!("map_trust: {e}")));
    }
    let w = f64_arg(obj, "map_trust")
        .map_err(|_| error("map_trust: expected a weight in [0, 1] or \"auto\""))?;
    if (0.0..=1.0).contains(&w) {
        Ok(MapTrust::Fixed(w))
    } else {
        Err(error(format!("map_trust: expected a weight in [0, 1] or \"auto\", got {w}")))
    }
}

/// The map arguments of select, evaluate and Hmm.posterior.
pub struct MapArgs<'a, 'py> {
    /// The `downlink.UnitMap`, or None.
    pub map: Option<&'a Bound<'py, PyAny>>,
    /// (T, 2) positions in the map's coordinates.
    pub positions: Option<&'a Bound<'py, PyAny>>,
    /// Localisation sigma in metres: a number or (T,).
    pub sigma: Option<&'a Bound<'py, PyAny>>,
    /// A weight in [0, 1] or "auto" (checked, and unused, without a map).
    pub trust: Option<&'a Bound<'py, PyAny>>,
}

impl<'a, 'py> MapArgs<'a, 'py> {
    /// The map's arguments of a call: the map, positions and sigma when given, and the trust.
    pub fn new(
        map: Option<&'a Bound<'py, PyAny>>,
        positions: Option<&'a Bound<'py, PyAny>>,
        sigma: Option<&'a Bound<'py, PyAny>>,
        trust: &'a Bound<'py, PyAny>,
    ) -> Self {
        Self { map, positions, sigma, trust: Some(trust) }
    }

    /// Multiplies the map's evidence into `evidence` as the command line's --map does
    /// (`downlink::map::apply_map_evidence`, on the model's state names); None without a map.
    pub fn apply(
        &self,
        py: Python<'_>,
        states: &[String],
        evidence: &mut Evidence,
    ) -> PyResult<Option<MapEvidence>> {
        let trust = trust_arg(self.trust)?;
        let Some(map) = self.map else {
            if self.positions.is_some() || self.sigma.is_some() {
                return Err(error(
                    "positions and sigma are used with map (a downlink.UnitMap); give map too, or \
                     leave them out",
                ));
            }
            return Ok(None);
        };
        let map = map_arg(map)?;
        let (Some(positions), Some(sigma)) = (self.positions, self.sigma) else {
            return Err(error(
                "map needs positions (an (n, 2) array, one row per image, in the map's \
                 coordinates) and sigma (the localisation sigma in metres: a number or one per \
                 image)",
            ));
        };
        let map = &map.get().inner;
        let track = track(map, positions, sigma)?;
        if track.len() != evidence.len() {
            return Err(error(format!(
                "{POSITIONS}: expected {} rows (one per image), got {}",
                evidence.len(),
                track.len()
            )));
        }
        py.detach(|| {
            let (projected, at) = map.place(&track)?;
            lib::apply_map_evidence(&projected, &at, evidence, states, trust)
        })
        .map(Some)
        .map_err(error)
    }
}
