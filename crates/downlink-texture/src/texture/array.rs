//! Classifying images that are already in memory (for bindings and callers that decode images
//! themselves): the same stages as [`TextureClassifier::predict_images`] (foreground crop,
//! descriptors, SVM) applied to [`GreyImage`]s instead of files.

use super::pipeline::{PipelineError, TextureClassifier};
use super::{GreyImage, Mr8};
use rayon::prelude::*;

/// The predicted class (the SVM's one-vs-one vote, as [`TextureClassifier::predict_images`]
/// gives) and the class probabilities of each in-memory image, in parallel, in input order.
///
/// An image decoded from a file by [`GreyImage::load`] gets exactly the answer that
/// [`TextureClassifier::predict_images`] gives for that file. Errors name the image by its
/// position (`image 3: ...`).
///
/// # Errors
/// [`PipelineError::Image`] when an image is too small for the classifier's crop or cannot be
/// filtered; [`PipelineError::Classify`] if the SVM fails.
///
/// # Complexity
/// Per image as [`TextureClassifier::predict_images`]: `O(N log N)` for the MR8 responses of
/// `N` padded pixels and `O(N k)` for the texton histogram (when the descriptors include the
/// textons), `O(N sum P)` for the LBP scales, `O(N)` for the grey-level statistics.
///
/// ```
/// use downlink_texture::texture::array::predict_grey_images;
/// use downlink_texture::texture::{GreyImage, Mr8};
/// let clf = downlink_texture::defaults::classifier().unwrap();
/// let img = GreyImage::new(32, 32, (0..1024).map(|i| ((i * 37) % 255) as f64 / 255.0).collect())
///     .unwrap();
/// let out = predict_grey_images(&clf, &Mr8::rfs(), &[img]).unwrap();
/// let (label, p) = &out[0];
/// assert!(*label < clf.classes().len());
/// approx::assert_abs_diff_eq!(p.iter().sum::<f64>(), 1.0, epsilon = 1e-9);
/// ```
pub fn predict_grey_images(
    clf: &TextureClassifier,
    mr8: &Mr8,
    images: &[GreyImage],
) -> Result<Vec<(usize, Vec<f64>)>, PipelineError> {
    let crop = clf.crop()?;
    let results = images
        .par_iter()
        .enumerate()
        .map(|(i, img)| {
            let at = |message: String| PipelineError::Image {
                path: format!("image {i}").into(),
                message,
            };
            let fg = img.crop(crop).map_err(|e| at(e.to_string()))?;
            let v = clf.feature_vector(mr8, &fg).map_err(|e| at(e.to_string()))?;
            Ok(clf.svm().predict_with_proba(&v)?)
        })
        .collect::<Vec<_>>();
    super::first_error_in_order(results)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An image file and the same image decoded into memory get the same answer.
    #[test]
    fn file_and_memory_agree() {
        let dir = std::env::temp_dir().join(format!("downlink-array-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("grey.png");
        let pixels: Vec<u8> = (0..40 * 30).map(|i| ((i * 53 + i / 40 * 17) % 256) as u8).collect();
        image::GrayImage::from_raw(40, 30, pixels).unwrap().save(&path).unwrap();
        let clf = crate::defaults::classifier().unwrap();
        let mr8 = Mr8::rfs();
        let from_file = clf.predict_images(&mr8, std::slice::from_ref(&path), &|_| {}).unwrap();
        let img = GreyImage::load(&path).unwrap();
        let from_memory = predict_grey_images(&clf, &mr8, &[img]).unwrap();
        assert_eq!(from_file, from_memory);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
