//! One pass per image: every descriptor a classifier or a model search needs, from one decoded
//! foreground.
//!
//! The image is read and cropped once; the MR8 responses (when any texton set is needed) are
//! computed once and assigned to every texton set; the LBP codes and grey-level statistics are
//! taken from the same foreground. [`RawDescriptors::combined`] then lays out the blocks of any
//! [`DescriptorSet`] for the SVM, before the [`Standardiser`](super::descriptors::Standardiser).
//!
//! # Complexity
//! Per image of `N` foreground pixels: `O(N log N)` for the MR8 responses and `O(N D sum_s k_s)`
//! for the texton assignments (when textons are needed), `O(N sum P)` for the LBP scales, `O(N)`
//! for the grey-level statistics, `O(N)` per distance and angle for the co-occurrences.

use super::descriptors::{glcm, grey, lbp, Descriptor, DescriptorParams, DescriptorSet};
use super::histogram::histogram;
use super::pipeline::{load_foreground, PipelineError};
use super::textons::Textons;
use super::types::Normalisation;
use super::{Crop, GreyImage, Mr8, Responses, TextureError};
use rayon::prelude::*;
use std::path::PathBuf;

/// What to compute for each image.
#[derive(Debug, Clone, Copy)]
pub struct Needs<'a> {
    /// The filter bank of the texton histograms.
    pub mr8: &'a Mr8,
    /// The texton sets whose histograms are wanted (none: no MR8 pass).
    pub textons: &'a [Textons],
    /// Whether the LBP histograms are wanted.
    pub lbp: bool,
    /// Whether the grey-level statistics are wanted.
    pub grey: bool,
    /// Whether the co-occurrence statistics are wanted.
    pub glcm: bool,
    /// The parameters of the LBP, grey-level and co-occurrence descriptors.
    pub params: &'a DescriptorParams,
}

impl<'a> Needs<'a> {
    /// The histograms of the texton sets `textons` alone.
    pub fn textons(mr8: &'a Mr8, textons: &'a [Textons]) -> Self {
        static NONE: std::sync::LazyLock<DescriptorParams> =
            std::sync::LazyLock::new(DescriptorParams::default);
        Needs { mr8, textons, lbp: false, grey: false, glcm: false, params: &NONE }
    }
}

/// The descriptors of one foreground, before any normalisation or standardisation: the L1
/// texton histogram of every requested texton set, the concatenated LBP histograms, the
/// grey-level statistics and the co-occurrence statistics (each empty when not requested).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RawDescriptors {
    /// One L1 texton histogram per texton set, in the order of [`Needs::textons`].
    pub textons: Vec<Vec<f64>>,
    /// [`lbp::multiscale_histogram`] at [`DescriptorParams::lbp_scales`].
    pub lbp: Vec<f64>,
    /// [`grey::statistics`] with [`DescriptorParams::grey_bins`] bins.
    pub grey: Vec<f64>,
    /// [`glcm::properties`] with [`DescriptorParams::glcm`].
    pub glcm: Vec<f64>,
}

impl RawDescriptors {
    /// The raw combined vector of `set`: its blocks in the order of [`Descriptor::ALL`], the
    /// texton block being histogram `t` under `norm`. A block that was not computed is empty.
    pub fn combined(&self, set: &DescriptorSet, t: usize, norm: Normalisation) -> Vec<f64> {
        let mut v = Vec::new();
        for &d in set.families() {
            match d {
                Descriptor::Textons => {
                    let start = v.len();
                    v.extend_from_slice(self.textons.get(t).map_or(&[][..], Vec::as_slice));
                    norm.apply(&mut v[start..]);
                }
                Descriptor::Lbp => v.extend_from_slice(&self.lbp),
                Descriptor::Grey => v.extend_from_slice(&self.grey),
                Descriptor::Glcm => v.extend_from_slice(&self.glcm),
            }
        }
        v
    }
}

/// The descriptors of one foreground (see the [module docs](self)).
///
/// # Errors
/// The MR8 filtering's ([`TextureError`]), for a foreground too large to filter.
pub fn describe(fg: &GreyImage, needs: &Needs) -> Result<RawDescriptors, TextureError> {
    let lbp = if needs.lbp {
        lbp::multiscale_histogram(fg, &needs.params.lbp_scales)
    } else {
        Vec::new()
    };
    let grey = if needs.grey { grey::statistics(fg, needs.params.grey_bins) } else { Vec::new() };
    let glcm = if needs.glcm { glcm::properties(fg, &needs.params.glcm) } else { Vec::new() };
    // The filtering last: on the first image of a run, while one thread builds the FFT plans
    // and filter spectra (once per size), the others compute these descriptors first.
    let textons = if needs.textons.is_empty() {
        Vec::new()
    } else {
        // One response buffer per thread, reused image after image (2 MB for a 256x128
        // foreground: allocated fresh, its pages were faulted in anew for every image).
        thread_local! {
            static RESPONSES: std::cell::RefCell<Responses> =
                const { std::cell::RefCell::new(Responses { width: 0, height: 0, data: Vec::new() }) };
        }
        let histograms = |r: &mut Responses| -> Result<Vec<Vec<f64>>, TextureError> {
            needs.mr8.responses_into(fg, r)?;
            Ok(needs.textons.iter().map(|t| histogram(&r.data, t)).collect())
        };
        RESPONSES.with(|cell| match cell.try_borrow_mut() {
            Ok(mut r) => histograms(&mut r),
            // Not reached (nothing here re-enters `describe` on this thread); a fresh buffer.
            Err(_) => histograms(&mut Responses { width: 0, height: 0, data: Vec::new() }),
        })?
    };
    Ok(RawDescriptors { textons, lbp, grey, glcm })
}

/// [`describe`] of the foreground (`crop`) of every image file, in parallel, in input order;
/// `progress` once per image. An error names the file; of several, the first in input order.
pub fn describe_images(
    images: &[PathBuf],
    crop: Crop,
    needs: &Needs,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<RawDescriptors>, PipelineError> {
    let out = images
        .par_iter()
        .map(|p| {
            let fg = load_foreground(p, crop)?;
            let d = describe(&fg, needs)
                .map_err(|e| PipelineError::Image { path: p.clone(), message: e.to_string() })?;
            progress(1);
            Ok(d)
        })
        .collect::<Vec<Result<RawDescriptors, PipelineError>>>();
    super::first_error_in_order(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combined_lays_out_blocks_in_order() {
        let raw = RawDescriptors {
            textons: vec![vec![0.25, 0.75], vec![1.0, 0.0, 0.0]],
            lbp: vec![0.5, 0.5],
            grey: vec![7.0],
            glcm: vec![],
        };
        let set: DescriptorSet = "grey+textons".parse().unwrap();
        assert_eq!(raw.combined(&set, 0, Normalisation::Hellinger), vec![0.5, 0.75f64.sqrt(), 7.0]);
        let all: DescriptorSet = "textons+lbp+grey".parse().unwrap();
        assert_eq!(raw.combined(&all, 1, Normalisation::L1), vec![1.0, 0.0, 0.0, 0.5, 0.5, 7.0]);
    }

    #[test]
    fn no_textons_no_filtering() {
        let fg = GreyImage::new(8, 8, (0..64).map(|i| (i % 5) as f64 / 4.0).collect()).unwrap();
        let params = DescriptorParams::default();
        let mr8 = Mr8::rfs();
        let needs =
            Needs { mr8: &mr8, textons: &[], lbp: true, grey: true, glcm: true, params: &params };
        let d = describe(&fg, &needs).unwrap();
        assert!(d.textons.is_empty());
        assert_eq!((d.lbp.len(), d.grey.len(), d.glcm.len()), (54, 18, 15));
    }
}
