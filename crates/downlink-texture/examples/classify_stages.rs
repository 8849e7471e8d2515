//! Where one image's time goes in `texture classify` with the built-in classifier, on one
//! thread: `cargo run --release -p downlink-texture --example classify_stages -- DIR [N]`
//! classifies the first `N` (default 200) `.jpg`/`.png` files of `DIR` (in name order) stage by
//! stage (decode, crop, MR8 responses, texton histogram, LBP, co-occurrence, and the SVM with
//! its probabilities) and prints each stage's median and share of the total, with the images per
//! second of one thread. The stages are the library calls the classifier makes, in its order;
//! their lengths are checked against the classifier's own feature vector on every image.
use downlink_texture::texture::descriptors::{glcm, lbp};
use downlink_texture::texture::histogram::histogram;
use downlink_texture::texture::{GreyImage, Mr8, Responses};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(dir) = args.get(1) else {
        eprintln!("usage: classify_stages DIR [N]");
        std::process::exit(2);
    };
    let n: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(200);
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("a folder of images")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "jpg" || x == "png"))
        .collect();
    files.sort();
    files.truncate(n);
    let clf = downlink_texture::defaults::classifier().expect("the built-in classifier");
    let (mr8, crop) = (Mr8::rfs(), clf.crop().expect("a crop"));
    let textons = clf.textons().expect("textons");
    let params = &clf.descriptors().expect("descriptors").params;
    let names = ["decode", "crop", "MR8", "textons", "LBP", "GLCM", "SVM"];
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    // The response buffer reused from image to image, as the classifier reuses it per thread.
    let mut r = Responses { width: 0, height: 0, data: Vec::new() };
    pool.install(|| {
        for f in &files {
            let mut t = vec![Instant::now()];
            let img = GreyImage::load(f).expect("an image");
            t.push(Instant::now());
            let fg = img.crop(crop).expect("a foreground");
            drop(img);
            t.push(Instant::now());
            mr8.responses_into(&fg, &mut r).expect("responses");
            t.push(Instant::now());
            let h = histogram(&r.data, textons);
            t.push(Instant::now());
            let l = lbp::multiscale_histogram(&fg, &params.lbp_scales);
            t.push(Instant::now());
            let g = glcm::properties(&fg, &params.glcm);
            t.push(Instant::now());
            // The standardised vector the SVM sees (its stages are timed above), then the SVM.
            let v = clf.feature_vector(&mr8, &fg).expect("a feature vector");
            let s = Instant::now();
            let p = clf.svm().predict_with_proba(&v).expect("a prediction");
            t.push(t[6] + s.elapsed());
            assert_eq!(h.len() + l.len() + g.len(), v.len());
            assert!(p.1.iter().all(|x| x.is_finite()));
            for (k, w) in t.windows(2).enumerate() {
                times[k].push((w[1] - w[0]).as_secs_f64() * 1e3);
            }
        }
    });
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let med: Vec<f64> = times.iter_mut().map(median).collect();
    let stages: Vec<(&str, f64)> = names.iter().copied().zip(med.iter().copied()).collect();
    let total: f64 = stages.iter().map(|s| s.1).sum();
    println!("{} images of {dir}, one thread, median per image:", files.len());
    for (name, ms) in &stages {
        println!("  {name:<10} {ms:7.3} ms  {:5.1}%", 100.0 * ms / total);
    }
    println!("  total      {total:7.3} ms  ({:.1} images/s on one thread)", 1e3 / total);
}
