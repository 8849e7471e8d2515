//! `downlink.TextureClassifier`.

use crate::convert::{asarray, contiguous, error, is_path, path_arg};
use downlink::texture::array::predict_grey_images;
use downlink::texture::pipeline;
use downlink::texture::{GreyImage, Mr8};
use numpy::ndarray::Array2;
use numpy::{PyArray2, PyArrayDescrMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::path::PathBuf;

/// The onboard texture classifier (MR8 filter responses, texton histogram, SVM) that turns a
/// navigation image into a terrain class and class probabilities.
#[pyclass(module = "downlink", frozen)]
pub struct TextureClassifier {
    inner: pipeline::TextureClassifier,
}

/// One image to classify: a file, or pixels already in memory.
enum Source {
    File(PathBuf),
    Pixels(GreyImage),
}

/// A 2-D array as a grey image: uint8 divided by 255, uint16 by 65535, floats as given (0-1).
fn grey(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<GreyImage> {
    let arr = asarray(obj, name)?;
    let dtype = arr.dtype();
    let scale = match (dtype.kind(), dtype.itemsize()) {
        (b'u', 1) => 255.0,
        (b'u', 2) => 65535.0,
        (b'f', _) => 1.0,
        _ => {
            return Err(error(format!(
                "{name}: expected a 2-D array of uint8 (0-255), uint16 or floats (0-1), got \
                 dtype {dtype}"
            )))
        }
    };
    if arr.ndim() != 2 {
        return Err(error(format!(
            "{name}: expected a 2-D grey image (height x width), got {} dimensions",
            arr.ndim()
        )));
    }
    let (h, w) = (arr.shape()[0], arr.shape()[1]);
    let mut data: Vec<f64> = contiguous(&arr, name, "float64")?;
    data.iter_mut().for_each(|v| *v /= scale);
    GreyImage::new(w, h, data).map_err(|e| error(format!("{name}: {e}")))
}

/// The images argument: a list of paths and 2-D arrays, one path, one 2-D array, or a 3-D
/// array (a stack of images).
fn sources(images: &Bound<'_, PyAny>) -> PyResult<Vec<Source>> {
    if is_path(images) {
        return Ok(vec![Source::File(path_arg(images, "images")?)]);
    }
    if let Ok(arr) = images.cast::<PyUntypedArray>() {
        if arr.ndim() == 2 {
            return Ok(vec![Source::Pixels(grey(images, "images")?)]);
        }
    }
    let iter = images.try_iter().map_err(|_| {
        error("images: expected a list of image paths or 2-D arrays (uint8 0-255 or float 0-1)")
    })?;
    iter.enumerate()
        .map(|(i, x)| {
            let x = x?;
            let name = format!("images[{i}]");
            if is_path(&x) {
                Ok(Source::File(path_arg(&x, &name)?))
            } else {
                Ok(Source::Pixels(grey(&x, &name)?))
            }
        })
        .collect()
}

#[pymethods]
impl TextureClassifier {
    /// The classifier that ships with downlink (trained on AI4Mars Curiosity Navcam terrain:
    /// bedrock, sand, soil).
    #[staticmethod]
    fn default() -> PyResult<Self> {
        downlink::defaults::classifier().map(|inner| Self { inner }).map_err(error)
    }

    /// Reads a classifier file (classifier.json, as written by `downlink texture train`).
    #[staticmethod]
    fn load(path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let path = path_arg(path, "path")?;
        pipeline::TextureClassifier::load(&path).map(|inner| Self { inner }).map_err(error)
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

    /// Cross-validated accuracy of the classifier (0-1).
    #[getter]
    fn accuracy(&self) -> f64 {
        self.inner.cv().accuracy()
    }

    /// Classifies images: `images` is a list of image paths (PNG or JPEG) and/or 2-D grey arrays
    /// (uint8 0-255 or float 0-1, height x width). Returns (labels, probabilities): the
    /// predicted class name of each image and an (n, c) float64 array of class probabilities
    /// (columns in the order of `classes`). The interpreter is released while the images are
    /// read and filtered.
    fn classify<'py>(
        &self,
        py: Python<'py>,
        images: &Bound<'py, PyAny>,
    ) -> PyResult<(Vec<String>, Bound<'py, PyArray2<f64>>)> {
        let src = sources(images)?;
        let clf = &self.inner;
        let out = py
            .detach(|| {
                let mut grey = Vec::with_capacity(src.len());
                for s in src {
                    grey.push(match s {
                        Source::File(p) => GreyImage::load(&p).map_err(|e| e.to_string())?,
                        Source::Pixels(g) => g,
                    });
                }
                predict_grey_images(clf, &Mr8::rfs(), &grey).map_err(|e| e.to_string())
            })
            .map_err(error)?;
        let classes = clf.classes();
        let c = classes.len();
        let labels = out.iter().map(|(k, _)| classes[*k].clone()).collect();
        let flat: Vec<f64> = out.iter().flat_map(|(_, p)| p.iter().copied()).collect();
        let a = Array2::from_shape_vec((out.len(), c), flat)
            .map_err(|e| error(format!("internal: {e}")))?;
        Ok((labels, PyArray2::from_owned_array(py, a)))
    }

    fn __repr__(&self) -> String {
        format!("TextureClassifier(classes={:?})", self.inner.classes())
    }
}
