//! `downlink.TextureClassifier` and the iterator of `TextureClassifier.classify_iter`.

use crate::args;
use crate::convert::{asarray, contiguous, error, is_path, path_arg, shape_text, str_arg};
use crate::interrupt::interruptible;
use downlink::texture::array::predict_grey_images;
use downlink::texture::pipeline::{self, PipelineError};
use downlink::texture::{GreyImage, Mr8, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyArrayDescrMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyIterator, PyList};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;

/// The onboard texture classifier (MR8 filter responses, texton histogram, SVM) that turns a
/// navigation image into a terrain class and class probabilities. Pickles as its
/// classifier.json text.
#[pyclass(module = "downlink", frozen)]
pub struct TextureClassifier {
    /// Shared with the worker threads of classify (crate::interrupt).
    pub inner: Arc<pipeline::TextureClassifier>,
}

impl TextureClassifier {
    pub(crate) fn wrap(inner: pipeline::TextureClassifier) -> Self {
        Self { inner: Arc::new(inner) }
    }
}

/// One image to classify: a file, or pixels already in memory.
enum Source {
    File(PathBuf),
    Pixels(GreyImage),
}

/// ITU-R BT.601 luma, `(0.299 R + 0.587 G + 0.114 B) / max`, as the library converts RGB files.
fn luma(rgb: &[f64], max: f64) -> Vec<f64> {
    rgb.chunks_exact(3).map(|p| (0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]) / max).collect()
}

/// An array as a grey image: (height, width) grey or (height, width, 3) RGB (converted to grey
/// by ITU-R BT.601 luma, as image files are); uint8 divided by 255, uint16 by 65535, floats as
/// given (0-1). Its size is checked against the limits of image files before any copy.
fn grey(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<GreyImage> {
    let arr = asarray(obj, name)?;
    let dtype = arr.dtype();
    let scale = match (dtype.kind(), dtype.itemsize()) {
        (b'u', 1) => 255.0,
        (b'u', 2) => 65535.0,
        (b'f', _) => 1.0,
        _ => {
            return Err(error(format!(
                "{name}: expected an array of uint8 (0-255), uint16 or floats (0-1), got dtype \
                 {dtype}"
            )))
        }
    };
    let shape = arr.shape().to_vec();
    let rgb = match shape.as_slice() {
        [_, _] => false,
        [_, _, 3] => true,
        _ => {
            return Err(error(format!(
                "{name}: expected a 2-D grey image (height x width) or an RGB image (height x \
                 width x 3), got an array of shape {}",
                shape_text(&shape)
            )))
        }
    };
    let (h, w) = (shape[0], shape[1]);
    let too_large = h > MAX_IMAGE_SIDE as usize
        || w > MAX_IMAGE_SIDE as usize
        || (h as u128) * (w as u128) > MAX_IMAGE_PIXELS as u128;
    if too_large {
        return Err(error(format!(
            "{name}: {w} x {h} pixels is larger than an image may be (at most {MAX_IMAGE_SIDE} \
             pixels a side and {MAX_IMAGE_PIXELS} in all, as for image files)"
        )));
    }
    let data: Vec<f64> = contiguous(&arr, name, "float64")?;
    let data = if rgb { luma(&data, scale) } else { data.into_iter().map(|v| v / scale).collect() };
    GreyImage::new(w, h, data).map_err(|e| error(format!("{name}: {e}")))
}

/// One entry of `images`: a path (a regular file: a FIFO, device or folder is refused before it
/// is opened, so that nothing blocks) or an array.
fn source(x: &Bound<'_, PyAny>, name: &str) -> PyResult<Source> {
    if !is_path(x) {
        return Ok(Source::Pixels(grey(x, name)?));
    }
    let path = path_arg(x, name)?;
    if let Ok(meta) = std::fs::metadata(&path) {
        if !meta.is_file() {
            let kind =
                if meta.is_dir() { "a folder" } else { "not a regular file (a FIFO or device)" };
            return Err(error(format!("{}: {kind}, not an image file", path.display())));
        }
    }
    Ok(Source::File(path))
}

/// The images argument as an iterator of entries: one path, one 2-D grey or (h, w, 3) RGB
/// array, a stack of images (an array of 3 or 4 dimensions, one image per first index), or any
/// iterable of paths and arrays (a list, a generator).
fn stream<'py>(images: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyIterator>> {
    let py = images.py();
    let one = || PyList::new(py, [images]).and_then(|l| l.as_any().try_iter());
    if is_path(images) {
        return one();
    }
    if let Ok(arr) = images.cast::<PyUntypedArray>() {
        let shape = arr.shape();
        match shape {
            [_, _] | [_, _, 3] => return one(),
            [_, _, c] if *c <= 4 => {
                return Err(error(format!(
                    "images: an array of shape {} is neither one RGB image (height, width, 3) \
                     nor a stack of grey images (n, height, width); convert it to grey first",
                    shape_text(shape)
                )))
            }
            _ => {}
        }
    }
    images.try_iter().map_err(|_| {
        error(
            "images: expected image paths and/or arrays (2-D grey, or height x width x 3 RGB; \
             uint8 0-255, uint16 or float 0-1): one, a list, or any iterable",
        )
    })
}

/// The next batch of at most `n` entries of `it` (numbered from `offset` in messages).
fn next_batch(it: &Bound<'_, PyIterator>, n: usize, offset: usize) -> PyResult<Vec<Source>> {
    let mut out = Vec::new();
    while out.len() < n {
        let Some(x) = it.clone().next() else { break };
        out.push(source(&x?, &format!("images[{}]", offset + out.len()))?);
    }
    Ok(out)
}

/// The class index and probabilities of a batch, read and classified in a worker thread
/// (crate::interrupt: Ctrl-C stops the call); an error names the image by its place in the
/// whole input.
fn classify_batch(
    py: Python<'_>,
    clf: &Arc<pipeline::TextureClassifier>,
    batch: Vec<Source>,
    offset: usize,
) -> PyResult<Vec<(usize, Vec<f64>)>> {
    let files: Vec<Option<PathBuf>> = batch
        .iter()
        .map(|s| match s {
            Source::File(p) => Some(p.clone()),
            Source::Pixels(_) => None,
        })
        .collect();
    let clf = Arc::clone(clf);
    interruptible(py, move || {
        let mut grey = Vec::with_capacity(batch.len());
        for s in batch {
            grey.push(match s {
                Source::File(p) => GreyImage::load(&p).map_err(|e| e.to_string())?,
                Source::Pixels(g) => g,
            });
        }
        predict_grey_images(&clf, &Mr8::rfs(), &grey).map_err(|e| match e {
            PipelineError::Image { path, message } => {
                let i = path.to_str().and_then(|s| s.strip_prefix("image ")?.parse::<usize>().ok());
                match i {
                    Some(i) => match files.get(i).cloned().flatten() {
                        Some(f) => format!("{}: {message}", f.display()),
                        None => format!("images[{}]: {message}", offset + i),
                    },
                    None => format!("{}: {message}", path.display()),
                }
            }
            e => e.to_string(),
        })
    })?
    .map_err(error)
}

/// A batch size argument (at least 1).
fn batch_arg(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    let n = crate::convert::usize_arg(obj, "batch_size")?;
    if n == 0 {
        return Err(error("batch_size: at least 1 image per batch"));
    }
    Ok(n)
}

#[pymethods]
impl TextureClassifier {
    /// The classifier that ships with downlink (trained on AI4Mars Curiosity Navcam terrain:
    /// bedrock, sand, soil), the one `downlink run` uses.
    #[staticmethod]
    fn default() -> PyResult<Self> {
        downlink::defaults::classifier().map(Self::wrap).map_err(error)
    }

    /// Reads a classifier file (classifier.json, as written by `downlink texture train`).
    #[staticmethod]
    fn load(path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let path = path_arg(path, "path")?;
        pipeline::TextureClassifier::load(&path).map(Self::wrap).map_err(error)
    }

    /// A classifier from classifier.json text (as TextureClassifier.to_json gives); messages
    /// name it "classifier".
    #[staticmethod]
    fn from_json(text: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = str_arg(text, "text")?;
        pipeline::TextureClassifier::from_json(&text, "classifier").map(Self::wrap).map_err(error)
    }

    /// The classifier as classifier.json text (read back exactly by from_json, and by the
    /// command line once saved to a file).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&*self.inner).map_err(|e| error(format!("classifier: {e}")))
    }

    /// Class names, in the order of the probability columns.
    #[getter]
    fn classes(&self) -> Vec<String> {
        self.inner.classes().to_vec()
    }

    /// The cross-validated confusion matrix P(predicted | true), (c, c) float64: the emission
    /// matrix of a traverse model whose states are the classes.
    #[getter]
    fn emission<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let e = self.inner.emission();
        let c = e.len();
        let a = Array2::from_shape_vec((c, c), e.concat())
            .map_err(|e| error(format!("internal: {e}")))?;
        Ok(PyArray2::from_owned_array(py, a))
    }

    /// The classes' frequencies among the classifier's training images, (c,) float64 in the
    /// order of `classes`: the `frequencies` of soft_evidence.
    #[getter]
    fn class_frequencies<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.cv().confusion().class_frequencies())
    }

    /// Cross-validated accuracy of the classifier (0-1).
    #[getter]
    fn accuracy(&self) -> f64 {
        self.inner.cv().accuracy()
    }

    /// Every configuration the model search tried, in order: dicts with `descriptors`,
    /// `textons` (0 without), `normalisation`, `kernel`, `c`, `gamma`, `cv_accuracy`.
    #[getter]
    fn search<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, pyo3::types::PyDict>>> {
        self.inner
            .search()
            .iter()
            .map(|r| {
                let d = pyo3::types::PyDict::new(py);
                d.set_item("descriptors", r.descriptors.to_string())?;
                d.set_item("textons", r.textons)?;
                d.set_item("normalisation", r.normalisation.name())?;
                d.set_item("kernel", r.kernel.name())?;
                d.set_item("c", r.c)?;
                d.set_item("gamma", r.gamma)?;
                d.set_item("cv_accuracy", r.cv_accuracy)?;
                Ok(d)
            })
            .collect()
    }

    /// The names of the feature vector's entries, in order (what the novelty explanations
    /// name, and the `feature_<j>` columns of downlink.dask.classify_archive).
    #[getter]
    fn feature_names(&self) -> Vec<String> {
        self.inner.feature_names()
    }

    /// The descriptor families of the feature vector, e.g. "textons+lbp+grey+glcm (64 textons,
    /// hellinger)" or "textons (16, l1)".
    #[getter]
    fn descriptors(&self) -> String {
        self.inner.descriptors_summary()
    }

    /// Classifies images: `images` is one image or any iterable of them (a list, a generator):
    /// image paths (PNG or JPEG), 2-D grey arrays (height x width) or RGB arrays (height x
    /// width x 3, converted to grey by ITU-R BT.601 luma, 0.299 R + 0.587 G + 0.114 B, as image
    /// files are); uint8 0-255, uint16 0-65535 or float 0-1. A 3-D array of another shape is a
    /// stack of grey images (n, height, width). Images are read and classified `batch_size` at
    /// a time, so memory holds one batch. Returns (labels, probabilities): the predicted class
    /// name of each image and an (n, c) float64 array of class probabilities (columns in the
    /// order of `classes`), in input order. The interpreter is released while the images are
    /// read and filtered.
    #[pyo3(signature = (images, batch_size=args::int(64)),
           text_signature = "($self, images, batch_size=64)")]
    fn classify<'py>(
        &self,
        py: Python<'py>,
        images: &Bound<'py, PyAny>,
        batch_size: Py<PyAny>,
    ) -> PyResult<(Vec<String>, Bound<'py, PyArray2<f64>>)> {
        let n = batch_arg(batch_size.bind(py))?;
        let it = stream(images)?;
        let clf = &self.inner;
        let classes = clf.classes();
        let (mut labels, mut flat) = (Vec::new(), Vec::new());
        loop {
            let batch = next_batch(&it, n, labels.len())?;
            if batch.is_empty() {
                break;
            }
            for (k, p) in classify_batch(py, clf, batch, labels.len())? {
                labels.push(classes[k].clone());
                flat.extend(p);
            }
        }
        let a = Array2::from_shape_vec((labels.len(), classes.len()), flat)
            .map_err(|e| error(format!("internal: {e}")))?;
        Ok((labels, PyArray2::from_owned_array(py, a)))
    }

    /// The command line's `texture classify` of image files: (class indices, probabilities
    /// (n, c), novelty per image as (percentile, score, explanation), None without a novelty
    /// model, and with `features` the feature vectors (n, f), else None), by the same library
    /// call (`analyse_images`).
    #[pyo3(signature = (paths, features=false), text_signature = "($self, paths, features=False)")]
    #[allow(clippy::type_complexity)]
    fn _analyse<'py>(
        &self,
        py: Python<'py>,
        paths: Vec<Bound<'py, PyAny>>,
        features: bool,
    ) -> PyResult<(
        Vec<usize>,
        Bound<'py, PyArray2<f64>>,
        Vec<Option<(f64, f64, String)>>,
        Option<Bound<'py, PyArray2<f64>>>,
    )> {
        let files = paths
            .iter()
            .enumerate()
            .map(|(i, p)| path_arg(p, &format!("paths[{i}]")))
            .collect::<PyResult<Vec<PathBuf>>>()?;
        let clf = Arc::clone(&self.inner);
        let c = clf.classes().len();
        let (predicted, flat, novelty, feats) = interruptible(py, move || {
            let analysed =
                clf.analyse_images(&Mr8::rfs(), &files, &|_| {}).map_err(|e| e.to_string())?;
            let predicted: Vec<usize> = analysed.iter().map(|a| a.predicted).collect();
            let flat: Vec<f64> = analysed.iter().flat_map(|a| a.proba.iter().copied()).collect();
            let novelty = analysed
                .iter()
                .map(|a| clf.novelty_of(&a.features, 3).map(|n| (n.percentile, n.score, n.why())))
                .collect::<Vec<_>>();
            let feats = features.then(|| {
                let f = analysed.first().map_or(0, |a| a.features.len());
                let flat: Vec<f64> =
                    analysed.iter().flat_map(|a| a.features.iter().copied()).collect();
                (f, flat)
            });
            Ok::<_, String>((predicted, flat, novelty, feats))
        })?
        .map_err(error)?;
        let n = predicted.len();
        let a =
            Array2::from_shape_vec((n, c), flat).map_err(|e| error(format!("internal: {e}")))?;
        let feats = match feats {
            Some((f, flat)) => Some(PyArray2::from_owned_array(
                py,
                Array2::from_shape_vec((n, f), flat)
                    .map_err(|e| error(format!("internal: {e}")))?,
            )),
            None => None,
        };
        Ok((predicted, PyArray2::from_owned_array(py, a), novelty, feats))
    }

    /// Classifies images lazily: the same images as classify, read `batch_size` at a time as
    /// the iterator is consumed; yields (label, probabilities) per image, in input order
    /// (probabilities a (c,) float64 array). For streams too long to hold.
    #[pyo3(signature = (images, batch_size=args::int(64)),
           text_signature = "($self, images, batch_size=64)")]
    fn classify_iter(
        slf: &Bound<'_, Self>,
        images: &Bound<'_, PyAny>,
        batch_size: Py<PyAny>,
    ) -> PyResult<ClassifyIter> {
        let py = slf.py();
        let batch_size = batch_arg(batch_size.bind(py))?;
        Ok(ClassifyIter {
            clf: slf.clone().unbind(),
            it: stream(images)?.unbind(),
            batch_size,
            done: 0,
            ready: VecDeque::new(),
        })
    }

    /// Pickles as classifier.json text.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = py.get_type::<TextureClassifier>().getattr("from_json")?;
        Ok((from_json, (self.to_json()?,)))
    }

    fn __repr__(&self) -> String {
        format!(
            "TextureClassifier(classes={:?}, descriptors={:?})",
            self.inner.classes(),
            self.inner.descriptors_summary()
        )
    }
}

/// The iterator TextureClassifier.classify_iter returns: (label, probabilities) per image.
#[pyclass(module = "downlink")]
pub struct ClassifyIter {
    clf: Py<TextureClassifier>,
    it: Py<PyIterator>,
    batch_size: usize,
    /// Images taken from the input so far.
    done: usize,
    ready: VecDeque<(String, Vec<f64>)>,
}

#[pymethods]
impl ClassifyIter {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(
        &mut self,
        py: Python<'py>,
    ) -> PyResult<Option<(String, Bound<'py, PyArray1<f64>>)>> {
        if self.ready.is_empty() {
            let batch = next_batch(self.it.bind(py), self.batch_size, self.done)?;
            self.done += batch.len();
            let clf = &self.clf.get().inner;
            let offset = self.done - batch.len();
            for (k, p) in classify_batch(py, clf, batch, offset)? {
                self.ready.push_back((clf.classes()[k].clone(), p));
            }
        }
        Ok(self.ready.pop_front().map(|(label, p)| (label, PyArray1::from_vec(py, p))))
    }
}
