//! The RFS filter bank against the MATLAB reference file, its invariants, FFT convolution against
//! direct summation, the MR8 responses' invariants, and image loading and cropping.
//!
//! The tests named `data_*` compare with the reference file `$DOWNLINK_DATA/mr8/...`; they are
//! ignored by default and run with `cargo test --release -- --ignored data_`, and fail with a
//! message naming what is missing when `DOWNLINK_DATA` is not the shared data folder.

use approx::assert_abs_diff_eq;
use downlink_texture::texture::{
    contrast_normalise, convolve_direct, Crop, FilterBank, FilterKind, GreyImage, Mr8,
    TextureError, MR8_CHANNELS,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

const REFERENCE: &str = "mr8/rfs_49x49x38.f64le";

/// `$DOWNLINK_DATA/<rel>`; panics with what is missing when the variable is unset or the file
/// is absent (the `data_*` tests are ignored unless asked for, so this only runs on request).
fn shared_file(rel: &str) -> PathBuf {
    let Some(dir) = std::env::var_os("DOWNLINK_DATA") else {
        panic!("needs DOWNLINK_DATA (the shared data folder, see docs/data.md): it is not set");
    };
    let path = PathBuf::from(dir).join(rel);
    assert!(path.is_file(), "needs {} (DOWNLINK_DATA/{rel}): not found", path.display());
    path
}

fn reference_bank() -> FilterBank {
    let bytes = std::fs::read(shared_file(REFERENCE)).unwrap();
    FilterBank::from_f64le(&bytes).unwrap()
}

fn random_image(w: usize, h: usize, seed: u64) -> GreyImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    GreyImage::new(w, h, (0..w * h).map(|_| rng.gen::<f64>()).collect()).unwrap()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

// ---------------------------------------------------------------------------------------------
// The bank against the MATLAB reference.

#[test]
#[ignore = "needs DOWNLINK_DATA (the shared data folder)"]
fn data_rfs_matches_matlab_reference_file() {
    let reference = reference_bank();
    let ours = FilterBank::rfs();
    assert_eq!((reference.len(), reference.support()), (38, 49));
    let mut worst = (0.0f64, 0usize, 0usize);
    for i in 0..38 {
        for (j, (a, b)) in ours.filter(i).iter().zip(reference.filter(i)).enumerate() {
            let d = (a - b).abs();
            if d > worst.0 {
                worst = (d, i, j);
            }
        }
    }
    eprintln!(
        "reference bank: max |ours - MATLAB| = {:.3e} (filter {}, coefficient {})",
        worst.0, worst.1, worst.2
    );
    assert!(worst.0 <= 1e-12, "max abs difference {worst:?}");
    // The figure quoted with the file: the absolute values sum to 38.
    let l1: f64 = reference.coefficients().iter().map(|v| v.abs()).sum();
    assert_abs_diff_eq!(l1, 38.0, epsilon = 1e-10);
}

#[test]
#[ignore = "needs DOWNLINK_DATA (the shared data folder)"]
fn data_mr8_with_reference_bank_equals_mr8_with_ours() {
    let reference = reference_bank();
    let img = random_image(33, 29, 11);
    let a = Mr8::new(reference).responses(&img).unwrap();
    let b = Mr8::rfs().responses(&img).unwrap();
    for (x, y) in a.data.iter().zip(&b.data) {
        assert_abs_diff_eq!(x, y, epsilon = 1e-10);
    }
}

/// The FFT route (`f32` inverse transforms) against direct `f64` summation with the MATLAB bank,
/// on the foreground of a real Navcam frame (the first AI4Mars image, as the classifier crops
/// and normalises it): every one of the 38 responses within [`tolerance`].
#[test]
#[ignore = "needs DOWNLINK_DATA (the shared data folder)"]
fn data_fft_matches_direct_on_a_navcam_foreground() {
    let dir = shared_file("ai4mars/manifest.csv").with_file_name("images");
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let fg = GreyImage::load(&files[0]).unwrap().crop(Crop::default()).unwrap();
    let img = fg.normalise_zero_mean_unit_variance();
    let mr8 = Mr8::new(reference_bank());
    let fft = mr8.filter_responses(&img).unwrap();
    let mut worst = (0.0f64, 0);
    for (i, got) in fft.iter().enumerate() {
        let want = convolve_direct(&img, mr8.bank().filter(i), 49).unwrap();
        let err = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        assert!(err <= tolerance(&want, &img), "filter {i}: max error {err:e}");
        if err / max_abs(&want) > worst.0 {
            worst = (err / max_abs(&want), i);
        }
    }
    eprintln!(
        "Navcam foreground, FFT vs direct: worst error {:.3e} of the largest response (filter {})",
        worst.0, worst.1
    );
}

// ---------------------------------------------------------------------------------------------
// Invariants of the bank (no file needed).

/// Storage (row, col) of the point (x, y): row 0 is y = +24, column 0 is x = -24.
fn at(f: &[f64], x: i32, y: i32) -> f64 {
    f[((24 - y) * 49 + (x + 24)) as usize]
}

#[test]
fn every_filter_has_zero_mean_and_unit_l1_norm() {
    let bank = FilterBank::rfs();
    assert_eq!((bank.len(), bank.support(), bank.coefficients().len()), (38, 49, 38 * 49 * 49));
    for i in 0..38 {
        let f = bank.filter(i);
        assert_abs_diff_eq!(f.iter().sum::<f64>(), 0.0, epsilon = 1e-14);
        // 2401 rounded terms: allow 1e-13.
        assert_abs_diff_eq!(f.iter().map(|v| v.abs()).sum::<f64>(), 1.0, epsilon = 1e-13);
    }
}

#[test]
fn bar_filters_are_even_and_edge_filters_odd_under_half_turn() {
    let bank = FilterBank::rfs();
    for i in 0..36 {
        let f = bank.filter(i);
        let sign = match FilterBank::kind(i).unwrap() {
            FilterKind::Edge { .. } => -1.0,
            FilterKind::Bar { .. } => 1.0,
            k => panic!("{k:?}"),
        };
        for y in -24..=24 {
            for x in -24..=24 {
                assert_abs_diff_eq!(at(f, -x, -y), sign * at(f, x, y), epsilon = 1e-15);
            }
        }
    }
}

#[test]
fn orientation_zero_is_horizontal() {
    // theta = 0: u = x (sigma_x = 3 s), v = y (sigma_y = s); derivatives across y.
    let bank = FilterBank::rfs();
    for scale in 0..3 {
        let (edge, bar) = (bank.filter(6 * scale), bank.filter(18 + 6 * scale));
        for y in -24..=24 {
            for x in -24..=24 {
                // Mirror in x keeps both; mirror in y negates the edge, keeps the bar.
                assert_abs_diff_eq!(at(edge, -x, y), at(edge, x, y), epsilon = 1e-15);
                assert_abs_diff_eq!(at(edge, x, -y), -at(edge, x, y), epsilon = 1e-15);
                assert_abs_diff_eq!(at(bar, x, -y), at(bar, x, y), epsilon = 1e-15);
            }
        }
        // d/dy of a Gaussian is -y G / s^2: negative above the centre line (y > 0).
        assert!(at(edge, 0, 1) < 0.0 && at(edge, 0, -1) > 0.0);
        // The bar (second derivative) is negative on its centre line and positive off it.
        assert!(at(bar, 0, 0) < 0.0 && at(bar, 0, 3 * (scale as i32 + 1)) > 0.0);
        // Elongated along x (sigma_x = 3 sigma_y): one sigma_x out along x keeps about
        // exp(-1/2) = 0.61 of the centre value; three sigma_y out along y only (9 - 1) exp(-9/2)
        // = 0.09 of it (0.32 at the largest scale, where truncation to 49x49 and the mean
        // subtraction matter).
        let t = 3 * (scale as i32 + 1);
        assert!(at(bar, t, 0).abs() > at(bar, 0, 0).abs() * 0.5);
        assert!(at(bar, 0, t).abs() < at(bar, 0, 0).abs() * 0.5);
    }
}

#[test]
fn orientation_k_plus_3_is_orientation_k_turned_by_90_degrees() {
    // f_{theta + 90}(p) = f_theta(R_90 p), R_90 (x, y) = (-y, x).
    let bank = FilterBank::rfs();
    for base in [0, 18] {
        for scale in 0..3 {
            for k in 0..3 {
                let f = bank.filter(base + 6 * scale + k);
                let g = bank.filter(base + 6 * scale + k + 3);
                for y in -24..=24 {
                    for x in -24..=24 {
                        assert_abs_diff_eq!(at(g, x, y), at(f, -y, x), epsilon = 1e-14);
                    }
                }
            }
        }
    }
}

#[test]
fn orientation_k_is_orientation_0_rotated_by_k_times_30_degrees() {
    // Off the grid symmetry, check that the response to an oriented line peaks at its angle:
    // the bar filter at orientation k responds most strongly to a line at angle k * 30 degrees.
    let bank = FilterBank::rfs();
    for scale in 0..3 {
        for k in 0..6 {
            let theta = std::f64::consts::PI * k as f64 / 6.0;
            // A thin bright line through the centre where v = s x + c y = 0 (direction
            // (c, -s)): the long axis of the bar filter at orientation k.
            let (s, c) = theta.sin_cos();
            let line: Vec<f64> = (0..49 * 49)
                .map(|i| {
                    let (x, y) = ((i % 49) as f64 - 24.0, 24.0 - (i / 49) as f64);
                    let dist = (s * x + c * y).abs();
                    (-dist * dist / 2.0).exp()
                })
                .collect();
            let resp: Vec<f64> = (0..6)
                .map(|j| {
                    let f = bank.filter(18 + 6 * scale + j);
                    f.iter().zip(&line).map(|(a, b)| a * b).sum::<f64>().abs()
                })
                .collect();
            let best = (0..6).max_by(|&a, &b| resp[a].total_cmp(&resp[b])).unwrap();
            assert_eq!(best, k, "scale {scale}: responses {resp:?}");
        }
    }
}

#[test]
fn isotropic_filters_are_rotation_and_mirror_symmetric() {
    let bank = FilterBank::rfs();
    for i in [36, 37] {
        let f = bank.filter(i);
        for y in -24..=24 {
            for x in -24..=24 {
                let v = at(f, x, y);
                for (a, b) in [(-y, x), (-x, y), (y, x)] {
                    assert_abs_diff_eq!(at(f, a, b), v, epsilon = 1e-15);
                }
            }
        }
    }
    // Gaussian: maximal at the centre; LoG: negative at the centre (a bright-blob detector with
    // the minus sign of the Laplacian), positive in the tails.
    let (g, log) = (bank.filter(36), bank.filter(37));
    assert!(at(g, 0, 0) > at(g, 1, 0) && at(g, 0, 0) > 0.0);
    assert!(at(log, 0, 0) < 0.0 && at(log, 24, 0) > 0.0);
}

#[test]
fn from_f64le_rejects_bad_lengths_and_values() {
    let bank = FilterBank::rfs();
    let mut bytes: Vec<u8> = bank.coefficients().iter().flat_map(|v| v.to_le_bytes()).collect();
    assert_eq!(FilterBank::from_f64le(&bytes).unwrap(), bank);
    for len in [0, 7, 8, 38 * 8 * 4, bytes.len() - 8] {
        let e = FilterBank::from_f64le(&bytes[..len]).unwrap_err();
        assert!(matches!(e, TextureError::FilterBankLength { got, .. } if got == len), "{e}");
    }
    // Support 21 (the SUP of the older makeRFSfilters.m) is a valid layout.
    let small = vec![0u8; 38 * 21 * 21 * 8];
    assert_eq!(FilterBank::from_f64le(&small).unwrap().support(), 21);
    bytes[8 * (2 * 2401 + 5)..8 * (2 * 2401 + 6)].copy_from_slice(&f64::NAN.to_le_bytes());
    let e = FilterBank::from_f64le(&bytes).unwrap_err();
    assert!(matches!(e, TextureError::NonFiniteCoefficient { filter: 2, index: 5, .. }), "{e}");
}

// ---------------------------------------------------------------------------------------------
// FFT convolution against direct summation.

/// The tolerance of FFT against direct convolution: `1e-6` relative to the largest response of
/// the filter, with a floor of `1e-7 max |I|` for responses that are zero up to rounding (e.g. a
/// 1x1 image, whose extension is constant: every zero-mean filter gives 0). Every response is
/// bounded by `||f||_1 max |I| = max |I|`, so the floor is relative too. The inverse transforms
/// are `f32` (unit roundoff `6e-8`): the floor is about two roundings of the input's scale, and
/// the relative part leaves room over the few `1e-7` measured (see the next test and
/// `data_fft_matches_direct_on_a_navcam_foreground`).
fn tolerance(want: &[f64], img: &GreyImage) -> f64 {
    1e-6 * max_abs(want) + 1e-7 * max_abs(img.data())
}

fn assert_fft_matches_direct(img: &GreyImage, mr8: &Mr8) {
    let fft = mr8.filter_responses(img).unwrap();
    assert_eq!(fft.len(), 38);
    for (i, got) in fft.iter().enumerate() {
        let want = convolve_direct(img, mr8.bank().filter(i), 49).unwrap();
        assert_eq!(got.len(), img.width() * img.height());
        let scale = max_abs(&want);
        let err = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        assert!(
            err <= tolerance(&want, img),
            "{}x{} filter {i}: max error {err:e} vs max |response| {scale:e}",
            img.width(),
            img.height()
        );
    }
}

#[test]
fn fft_matches_direct_convolution_on_a_random_40x56_image() {
    assert_fft_matches_direct(&random_image(40, 56, 1), &Mr8::rfs());
}

#[test]
fn fft_matches_direct_convolution_on_odd_non_square_images() {
    let mr8 = Mr8::rfs();
    // 23 rows < 24: the border reflection wraps more than once.
    assert_fft_matches_direct(&random_image(37, 23, 2), &mr8);
    assert_fft_matches_direct(&random_image(1, 1, 3), &mr8);
    assert_fft_matches_direct(&random_image(61, 5, 4), &mr8);
}

#[test]
fn fft_matches_direct_convolution_with_filters_of_no_parity() {
    // A bank of random 49x49 filters: no pair is even or odd under the half turn, so every pair
    // spectrum is stored as a full plane with its mirror strips (the route the RFS bank never
    // takes); a few filters made even or odd give pairs of mixed parity too.
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut coefficients: Vec<f64> = (0..38 * 49 * 49).map(|_| rng.gen_range(-1.0..1.0)).collect();
    for (f, sign) in [(0usize, 1.0), (3, -1.0), (36, 1.0)] {
        let filter = &mut coefficients[f * 2401..(f + 1) * 2401];
        for i in 0..2401 / 2 {
            filter[2400 - i] = sign * filter[i];
        }
        if sign < 0.0 {
            filter[1200] = 0.0;
        }
    }
    let bytes: Vec<u8> = coefficients.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mr8 = Mr8::new(FilterBank::from_f64le(&bytes).unwrap());
    assert_fft_matches_direct(&random_image(30, 21, 12), &mr8);
    assert_fft_matches_direct(&random_image(7, 40, 13), &mr8);
}

#[test]
fn fft_error_is_below_the_tolerance_on_normalised_images() {
    // On a zero-mean image (as `Mr8::responses` filters it) the f32 inverse transforms are
    // accurate to a few 1e-7 of the largest response, within the relative part alone.
    let img = random_image(40, 56, 5).normalise_zero_mean_unit_variance();
    let mr8 = Mr8::rfs();
    let fft = mr8.filter_responses(&img).unwrap();
    let mut worst = 0.0f64;
    for (i, got) in fft.iter().enumerate() {
        let want = convolve_direct(&img, mr8.bank().filter(i), 49).unwrap();
        let err = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        worst = worst.max(err / max_abs(&want));
    }
    eprintln!("FFT vs direct, worst relative error over 38 filters: {worst:.3e}");
    assert!(worst < 1e-6, "{worst}");
}

#[test]
fn convolution_flips_the_filter() {
    // A filter with a single 1 at storage (row 24, col 25), i.e. x = +1: conv2 flips it, so the
    // output at a pixel is the input one pixel to the LEFT.
    let mut f = vec![0.0; 49 * 49];
    f[24 * 49 + 25] = 1.0;
    let img = random_image(9, 4, 6);
    let out = convolve_direct(&img, &f, 49).unwrap();
    for r in 0..4 {
        for c in 1..9 {
            assert_eq!(out[r * 9 + c], img.get(r, c - 1));
        }
        assert_eq!(out[r * 9], img.get(r, 0)); // symmetric reflection repeats the edge
    }
    assert!(matches!(
        convolve_direct(&img, &f[1..], 49),
        Err(TextureError::FilterShape { support: 49, len: 2400 })
    ));
    assert!(matches!(convolve_direct(&img, &[0.0; 4], 2), Err(TextureError::FilterShape { .. })));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn fft_matches_direct_on_small_random_images(
        w in 1usize..14, h in 1usize..14, seed in 0u64..1000, i in 0usize..38,
    ) {
        let img = random_image(w, h, seed);
        let mr8 = Mr8::rfs();
        let got = &mr8.filter_responses(&img).unwrap()[i];
        let want = convolve_direct(&img, mr8.bank().filter(i), 49).unwrap();
        let tol = tolerance(&want, &img);
        for (a, b) in got.iter().zip(&want) {
            prop_assert!((a - b).abs() <= tol, "{} vs {}", a, b);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// MR8 responses.

/// MR8 recomputed from the raw responses of the normalised image, without the FFT bookkeeping.
fn mr8_oracle(img: &GreyImage, mr8: &Mr8) -> Vec<[f64; 8]> {
    let n = img.width() * img.height();
    let raw = mr8.filter_responses(&img.normalise_zero_mean_unit_variance()).unwrap();
    (0..n)
        .map(|p| {
            let mut f = [0.0; 8];
            for s in 0..3 {
                f[s] = (0..6).map(|k| raw[6 * s + k][p].abs()).fold(0.0, f64::max);
                f[3 + s] = (0..6).map(|k| raw[18 + 6 * s + k][p].abs()).fold(0.0, f64::max);
            }
            f[6] = raw[36][p];
            f[7] = raw[37][p];
            f
        })
        .collect()
}

#[test]
fn mr8_is_max_abs_over_orientations_then_weber_normalised() {
    let img = random_image(31, 27, 7);
    let mr8 = Mr8::rfs();
    let r = mr8.responses(&img).unwrap();
    assert_eq!((r.width, r.height, r.data.len()), (31, 27, 31 * 27 * MR8_CHANNELS));
    for (p, raw) in mr8_oracle(&img, &mr8).into_iter().enumerate() {
        let got = &r.data[p * 8..p * 8 + 8];
        // Non-negative maxima.
        assert!(got[..6].iter().all(|&v| v >= 0.0));
        // Weber: ||F'|| = log(1 + L / 0.03) with L = ||F|| before normalisation, same direction.
        let l = raw.iter().map(|v| v * v).sum::<f64>().sqrt();
        let norm = got.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert_abs_diff_eq!(norm, (1.0 + l / 0.03).ln(), epsilon = 1e-10);
        let k = (1.0 + l / 0.03).ln() / l;
        for (g, f) in got.iter().zip(&raw) {
            assert_abs_diff_eq!(*g, f * k, epsilon = 1e-10);
        }
    }
    assert_eq!(r.pixel(3, 4), &r.data[(3 * 31 + 4) * 8..(3 * 31 + 4) * 8 + 8]);
    assert_eq!(r.channel(6).len(), 31 * 27);
    assert_eq!(r.channel(6)[5], r.data[5 * 8 + 6]);
}

#[test]
fn mr8_ignores_brightness_and_contrast() {
    let img = random_image(20, 18, 8);
    let scaled = GreyImage::new(20, 18, img.data().iter().map(|v| 3.0 * v + 5.0).collect());
    let (a, b) = (Mr8::rfs().responses(&img).unwrap(), Mr8::rfs().responses(&scaled.unwrap()));
    for (x, y) in a.data.iter().zip(&b.unwrap().data) {
        assert_abs_diff_eq!(x, y, epsilon = 1e-10);
    }
}

#[test]
fn mr8_is_invariant_to_quarter_turns() {
    let (w, h) = (26, 17);
    let img = random_image(w, h, 9);
    // Rotated 90 degrees anticlockwise: rot(r, c) = img(c, w - 1 - r), size h x w.
    let rot: Vec<f64> = (0..w * h).map(|i| img.get(i % h, w - 1 - i / h)).collect();
    let rot = GreyImage::new(h, w, rot).unwrap();
    let mr8 = Mr8::rfs();
    let (a, b) = (mr8.responses(&img).unwrap(), mr8.responses(&rot).unwrap());
    for r in 0..w {
        for c in 0..h {
            for (x, y) in b.pixel(r, c).iter().zip(a.pixel(c, w - 1 - r)) {
                // f32 transforms of the two layouts round differently: about 1e-7 of values up to 6.
                assert_abs_diff_eq!(x, y, epsilon = 1e-5);
            }
        }
    }
}

#[test]
fn contrast_normalise_zero_stays_zero() {
    let mut f = [0.0; 8];
    contrast_normalise(&mut f);
    assert_eq!(f, [0.0; 8]);
}

#[test]
fn batch_is_in_input_order_and_cache_evicts() {
    // Four sizes through a one-entry cache: every call may rebuild the plan. (30, 20) and
    // (29, 19) share the padded size 72x80, so their calls also reuse each other's buffers.
    let sizes = [(30, 20), (12, 40), (29, 19), (30, 20), (7, 7), (12, 40), (29, 19)];
    let imgs: Vec<GreyImage> =
        sizes.iter().enumerate().map(|(s, &(w, h))| random_image(w, h, 100 + s as u64)).collect();
    let small = Mr8::with_cache_capacity(FilterBank::rfs(), 1);
    assert_eq!(small.fft_size(30, 20), small.fft_size(29, 19));
    let shared = Mr8::rfs();
    let batch = small.responses_batch(&imgs).unwrap();
    assert_eq!(batch.len(), imgs.len());
    for (img, r) in imgs.iter().zip(&batch) {
        assert_eq!((r.width, r.height), (img.width(), img.height()));
        // Against a fresh Mr8 (fresh plan and buffers) and one reused across all the sizes.
        assert_eq!(r, &Mr8::rfs().responses(img).unwrap());
        assert_eq!(r, &shared.responses(img).unwrap());
    }
    assert!(format!("{small:?}").contains("support: 49"));
}

#[test]
fn mr8_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Mr8>();
    check::<GreyImage>();
    check::<TextureError>();
}

#[test]
fn fft_sizes_have_small_prime_factors() {
    let mr8 = Mr8::rfs();
    for (w, h) in [(256, 128), (200, 200), (1, 1), (1000, 3)] {
        let (ph, pw) = mr8.fft_size(w, h).unwrap();
        assert!(ph >= h + 48 && pw >= w + 48);
        for mut m in [ph, pw] {
            for p in [2, 3, 5, 7] {
                while m % p == 0 {
                    m /= p;
                }
            }
            assert_eq!(m, 1);
        }
    }
    assert_eq!(mr8.fft_size(usize::MAX - 10, 4), None);
}

// ---------------------------------------------------------------------------------------------
// Images: construction, loading, cropping.

#[test]
fn grey_image_validates_its_input() {
    assert!(matches!(GreyImage::new(0, 3, vec![]), Err(TextureError::EmptyImage { .. })));
    assert!(matches!(
        GreyImage::new(2, 2, vec![0.0; 5]),
        Err(TextureError::DataLength { expected: 4, got: 5, .. })
    ));
    assert!(matches!(
        GreyImage::new(usize::MAX, 2, vec![]),
        Err(TextureError::DataLength { expected: usize::MAX, .. })
    ));
    let e = GreyImage::new(3, 2, vec![0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0]).unwrap_err();
    assert!(matches!(e, TextureError::NonFinitePixel { row: 1, col: 1, .. }), "{e}");
}

#[test]
fn crop_selects_and_validates_rows() {
    let img = GreyImage::new(2, 5, (0..10).map(f64::from).collect()).unwrap();
    assert_eq!(img.crop(Crop::Full).unwrap(), img);
    assert_eq!(Crop::default(), Crop::BottomFraction(0.5));
    // round(0.5 * 5) = 3 rows (2.5 rounds away from zero).
    assert_eq!(img.crop(Crop::default()).unwrap().height(), 3);
    assert_eq!(img.crop(Crop::default()).unwrap().data()[0], 4.0);
    assert_eq!(img.crop(Crop::BottomFraction(0.01)).unwrap().height(), 1);
    assert_eq!(img.crop(Crop::BottomFraction(1.0)).unwrap(), img);
    for f in [0.0, -0.5, 1.5, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            img.crop(Crop::BottomFraction(f)),
            Err(TextureError::CropFraction { .. })
        ));
    }
    assert_eq!(img.crop(Crop::Rows { top: 4, bottom: 5 }).unwrap().data(), &[8.0, 9.0]);
    for (top, bottom) in [(2, 2), (3, 1), (0, 6)] {
        assert!(matches!(
            img.crop(Crop::Rows { top, bottom }),
            Err(TextureError::CropRows { height: 5, .. })
        ));
    }
}

#[test]
fn normalisation_gives_zero_mean_unit_variance() {
    let img = random_image(13, 11, 12);
    let n = img.normalise_zero_mean_unit_variance();
    let len = n.data().len() as f64;
    let mean = n.data().iter().sum::<f64>() / len;
    let var = n.data().iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / len;
    assert_abs_diff_eq!(mean, 0.0, epsilon = 1e-14);
    assert_abs_diff_eq!(var, 1.0, epsilon = 1e-12);
    let flat = GreyImage::new(3, 3, vec![7.25; 9]).unwrap().normalise_zero_mean_unit_variance();
    assert_eq!(flat.data(), &[0.0; 9]);
}

struct TempDir(PathBuf);
impl TempDir {
    fn new(tag: &str) -> TempDir {
        let d = std::env::temp_dir().join(format!("downlink-texture-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        TempDir(d)
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn load_reads_png_and_jpeg_grey_and_colour() {
    let dir = TempDir::new("load");
    let grey = image::GrayImage::from_fn(8, 6, |x, y| image::Luma([(x * 30 + y) as u8]));
    let p = dir.0.join("grey.png");
    grey.save(&p).unwrap();
    let img = GreyImage::load(&p).unwrap();
    assert_eq!((img.width(), img.height()), (8, 6));
    assert_eq!(img.get(2, 3), 92.0 / 255.0);
    // Colour with three equal channels (how the Navcam JPEGs are stored) = its grey value.
    let rgb = image::RgbImage::from_fn(8, 6, |x, y| {
        let v = (x * 30 + y) as u8;
        image::Rgb([v, v, v])
    });
    let p = dir.0.join("rgb.png");
    rgb.save(&p).unwrap();
    let c = GreyImage::load(&p).unwrap();
    for (a, b) in c.data().iter().zip(img.data()) {
        assert_abs_diff_eq!(a, b, epsilon = 1e-12);
    }
    // JPEG (lossy): close to the original.
    let p = dir.0.join("grey.jpg");
    grey.save(&p).unwrap();
    let j = GreyImage::load(&p).unwrap();
    assert_eq!((j.width(), j.height()), (8, 6));
    assert!(j.data().iter().zip(img.data()).all(|(a, b)| (a - b).abs() < 0.1));
    // 16-bit grey.
    let g16 = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(2, 1, vec![0u16, 65535]).unwrap();
    let p = dir.0.join("g16.png");
    g16.save(&p).unwrap();
    assert_eq!(GreyImage::load(&p).unwrap().data(), &[0.0, 1.0]);
}

#[test]
fn load_reports_missing_and_corrupt_files_by_name() {
    let dir = TempDir::new("corrupt");
    let missing = dir.0.join("missing.png");
    let e = GreyImage::load(&missing).unwrap_err();
    assert!(matches!(e, TextureError::Io { .. }), "{e}");
    assert!(e.to_string().contains("missing.png"), "{e}");

    let grey = image::GrayImage::from_fn(40, 30, |x, y| image::Luma([(x * 7 + y * 3) as u8]));
    let png = dir.0.join("ok.png");
    let jpg = dir.0.join("ok.jpg");
    grey.save(&png).unwrap();
    grey.save(&jpg).unwrap();
    for (name, src) in [("trunc.png", &png), ("trunc.jpg", &jpg)] {
        let bytes = std::fs::read(src).unwrap();
        for cut in [8, bytes.len() / 3, bytes.len() / 2, bytes.len() - 10] {
            let p = dir.0.join(name);
            std::fs::write(&p, &bytes[..cut]).unwrap();
            match GreyImage::load(&p) {
                Err(e) => assert!(e.to_string().contains(name), "{e}"),
                // A JPEG decoder may fill in a truncated scan; it must still be the right shape.
                Ok(img) => assert_eq!((img.width(), img.height()), (40, 30), "{name} cut {cut}"),
            }
        }
    }
    let garbage = dir.0.join("garbage.png");
    std::fs::write(&garbage, [0x89, b'P', b'N', b'G', 1, 2, 3, 4, 5, 6, 7, 8, 9]).unwrap();
    let e = GreyImage::load(&garbage).unwrap_err();
    assert!(e.to_string().starts_with(&format!("{}: ", garbage.display())), "{e}");
    let dir_as_file = GreyImage::load(&dir.0).unwrap_err();
    assert!(matches!(dir_as_file, TextureError::Io { .. } | TextureError::Decode { .. }));
}

#[test]
fn from_dynamic_uses_bt601_weights_and_rejects_nan() {
    let rgb = image::RgbImage::from_raw(3, 1, vec![255, 0, 0, 0, 255, 0, 0, 0, 255]).unwrap();
    let img = GreyImage::from_dynamic(&image::DynamicImage::ImageRgb8(rgb)).unwrap();
    for (got, want) in img.data().iter().zip([0.299, 0.587, 0.114]) {
        assert_abs_diff_eq!(*got, want, epsilon = 1e-7);
    }
    let f = image::Rgb32FImage::from_raw(1, 1, vec![f32::NAN, 0.0, 0.0]).unwrap();
    let e = GreyImage::from_dynamic(&image::DynamicImage::ImageRgb32F(f)).unwrap_err();
    assert!(matches!(e, TextureError::NonFinitePixel { row: 0, col: 0, .. }));
    let empty = image::DynamicImage::new_luma8(0, 0);
    assert!(matches!(GreyImage::from_dynamic(&empty), Err(TextureError::EmptyImage { .. })));
}
