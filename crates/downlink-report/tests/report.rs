//! The HTML report: content, escaping, input checking, thumbnails, determinism, and the page
//! as a browser draws it.
//!
//! Two tests need resources and are ignored by default; run with `--ignored` they fail when
//! the resource is missing:
//! * `browser_*` need headless Chromium at `/usr/bin/chromium`
//!   (`cargo test --release -p downlink-report --test report -- --ignored browser_`);
//! * `data_*` need `DOWNLINK_DATA`, the shared data folder holding `ai4mars/`
//!   (`DOWNLINK_DATA=/work/shared/data cargo test ... -- --ignored data_`).
//!   `data_ai4mars_sample_report` writes `target/tmp/report-sample.html` from real AI4Mars Navcam
//!   images for a person to look at.

use downlink_core::eval::metrics::realised_outcome;
use downlink_core::eval::reasons;
use downlink_core::hmm::{posterior_chain, sample, viterbi, Evidence, Hmm};
use downlink_core::select::{self, Budget, Constraints, Method};
use downlink_core::Matrix;
use downlink_report::chart::ChartError;
use downlink_report::report::{
    render_html, thumbnail, MethodScore, ReportData, ReportError, ReportImage, Thumbnail,
};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
const STATES: [&str; 3] = ["bedrock", "sand", "soil"];
const CHROMIUM: &str = "/usr/bin/chromium";

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("downlink-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The three-state model the samples assume: stay 0.9, classifier right 80%.
fn model() -> Hmm {
    let stay = 0.9;
    let acc = 0.8;
    let off = |p: f64| (1.0 - p) / 2.0;
    let m = |p: f64| {
        Matrix::from_rows(&[[p, off(p), off(p)], [off(p), p, off(p)], [off(p), off(p), p]]).unwrap()
    };
    let names: Vec<String> = STATES.iter().map(|s| s.to_string()).collect();
    Hmm::new(names.clone(), vec![1.0 / 3.0; 3], m(stay), Some((names, m(acc)))).unwrap()
}

/// A report built by the library itself from true labels and classifications: posterior,
/// Viterbi path, the optimal, periodic and random selections of `k` images, expected and
/// realised residual entropies.
fn build(
    truth: &[usize],
    symbols: &[usize],
    files: Vec<String>,
    thumbs: Vec<Option<Thumbnail>>,
    k: usize,
    seed: u64,
) -> ReportData {
    let hmm = model();
    let t_len = truth.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // Plausible classifier probabilities: the predicted class gets 0.5..0.95.
    let class_probabilities: Vec<Vec<f64>> = symbols
        .iter()
        .map(|&y| {
            let p = rng.gen_range(0.5..0.95);
            let u = rng.gen_range(0.2..0.8);
            let rest = [(1.0 - p) * u, (1.0 - p) * (1.0 - u)];
            let mut v = vec![0.0; 3];
            v[y] = p;
            let others: Vec<usize> = (0..3).filter(|&s| s != y).collect();
            v[others[0]] = rest[0];
            v[others[1]] = rest[1];
            v
        })
        .collect();
    let ev = Evidence::from_symbols(&hmm, symbols).unwrap();
    let chain = posterior_chain(&hmm, &ev).unwrap();
    let path = viterbi(&hmm, &ev).unwrap().states;
    let budget = Budget::Count(k);
    let none = Constraints::default();
    let mut scores = Vec::new();
    for m in [Method::Optimal, Method::Periodic, Method::Random] {
        let sel = select::run(m, &chain, &budget, &none, seed).unwrap();
        let (h, err) = realised_outcome(&hmm, &ev, truth, &sel.selected).unwrap();
        scores.push(MethodScore {
            method: m.name().into(),
            selected: sel.selected,
            expected_residual_entropy_bits: sel.expected_residual_entropy_bits,
            realised_residual_entropy_bits: Some(h),
            label_error: Some(err),
        });
    }
    let chosen = scores[0].selected.clone();
    let before = chain.marginal_entropies();
    let after = select::residual_entropies(&chain, &chosen).unwrap();
    let order = select::priority_order_chain(&chain, &chosen, &budget, &none).unwrap();
    let ranks = order.ranks(t_len);
    let mut why = vec![None; t_len];
    let names: Vec<String> = STATES.iter().map(|s| s.to_string()).collect();
    for r in reasons(&chain, &[], symbols, &chosen).unwrap() {
        why[r.image] = Some(r.describe(&names));
    }
    let images = (0..t_len)
        .zip(files.into_iter().zip(thumbs))
        .map(|(t, (file, thumbnail))| ReportImage {
            index: t,
            file,
            thumbnail,
            classification: STATES[symbols[t]].into(),
            class_probabilities: class_probabilities[t].clone(),
            posterior: chain.marginals().row(t).to_vec(),
            viterbi: path[t],
            truth: Some(truth[t]),
            selected: chosen.contains(&t),
            entropy_before_bits: before[t],
            entropy_after_bits: after[t],
            priority: ranks[t],
            reason: why[t].clone(),
            novelty: None,
        })
        .collect();
    let frac =
        |a: &[usize]| a.iter().zip(truth).filter(|(x, y)| x == y).count() as f64 / t_len as f64;
    ReportData {
        title: "Simulated traverse".into(),
        states: STATES.iter().map(|s| s.to_string()).collect(),
        images,
        method: "optimal".into(),
        budget: format!("{k} images"),
        prior_residual_entropy_bits: before.iter().sum(),
        scores,
        classification_accuracy: Some(frac(symbols)),
        viterbi_accuracy: Some(frac(&path)),
        inputs: vec![
            ("model".into(), "symmetric, stay 0.9, accuracy 0.8".into()),
            ("downlink".into(), env!("CARGO_PKG_VERSION").into()),
        ],
        priority_curve: order.prefix,
        cost_unit: None,
        map: None,
        highlights: vec![],
    }
}

/// A simulated report of `t_len` images without thumbnails.
fn simulated(t_len: usize, k: usize, seed: u64) -> ReportData {
    let hmm = model();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let s = sample(&hmm, t_len, &mut rng).unwrap();
    let files = (0..t_len).map(|t| format!("NLB_{t:05}_navcam.jpg")).collect();
    build(&s.states, &s.symbols, files, vec![None; t_len], k, seed)
}

/// Decodes standard base64 (for checking data URLs).
fn unbase64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    let mut out = Vec::new();
    for chunk in bytes.chunks(4) {
        let mut n = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            n |= u32::from(val(c)) << (18 - 6 * i);
        }
        for i in 0..chunk.len() - 1 {
            out.push((n >> (16 - 8 * i)) as u8);
        }
    }
    out
}

/// Every `data:` URL in `html`, as (mime, decoded bytes).
fn data_urls(html: &str) -> Vec<(String, Vec<u8>)> {
    html.split("src=\"data:")
        .skip(1)
        .map(|rest| {
            let end = rest.find('"').unwrap();
            let (mime, b64) = rest[..end].split_once(";base64,").unwrap();
            (mime.to_string(), unbase64(b64))
        })
        .collect()
}

#[test]
fn page_is_self_contained_and_shows_the_numbers() {
    let data = simulated(80, 8, 3);
    let html = render_html(&data).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    assert!(!html.contains("http://") && !html.contains("https://"), "external reference");
    assert!(!html.contains("<script") && !html.contains("<link"), "needs no scripts or sheets");
    assert!(!html.contains("url("), "no CSS resources");
    for img in data.images.iter().filter(|i| i.selected) {
        assert!(html.contains(&img.file), "returned file {} missing", img.file);
        assert!(html.contains(&format!(r#"id="row-{}""#, img.index)));
    }
    assert_eq!(html.matches(r#"class="tile sel""#).count(), 8);
    for s in &data.scores {
        assert!(html.contains(&format!("<td>{}</td>", s.method)), "method {}", s.method);
        assert!(html.contains(&format!("{:.3}", s.expected_residual_entropy_bits)));
        assert!(html.contains(&format!("{:.3}", s.realised_residual_entropy_bits.unwrap())));
    }
    assert!(html.contains(&format!("{:.3}", data.prior_residual_entropy_bits)));
    assert!(html.contains("image index along the traverse"));
    assert!(html.contains("P(state |"));
    for s in STATES {
        assert!(html.contains(s));
    }
    // Okabe-Ito colours, as in the figures (chart::palette::STATES).
    for hex in ["#0072b2", "#e69f00", "#009e73"] {
        assert!(html.contains(hex), "{hex}");
    }
    // One hover column (tool tip) per image.
    assert_eq!(html.matches(r#"class="hov""#).count(), 80);
}

#[test]
fn report_without_truth_or_scores_still_renders() {
    let mut data = simulated(20, 3, 5);
    for img in &mut data.images {
        img.truth = None;
        img.class_probabilities.clear();
        img.classification = format!("~{}", img.classification);
    }
    data.scores.clear();
    data.classification_accuracy = None;
    data.viterbi_accuracy = None;
    let html = render_html(&data).unwrap();
    assert!(!html.contains("Viterbi ≠ truth"));
    assert!(!html.contains(">truth<"));
    assert!(html.contains("Returned images (3)"));
}

#[test]
fn edge_cases_render() {
    // One image, one state, nothing returned, no scores.
    let one = ReportData {
        title: String::new(),
        states: vec!["regolith".into()],
        images: vec![ReportImage {
            index: 7,
            file: "only.jpg".into(),
            thumbnail: None,
            classification: "regolith".into(),
            class_probabilities: vec![],
            posterior: vec![1.0],
            viterbi: 0,
            truth: None,
            selected: false,
            entropy_before_bits: 0.0,
            entropy_after_bits: 0.0,
            priority: None,
            reason: None,
            novelty: None,
        }],
        method: "optimal".into(),
        budget: "0 images".into(),
        prior_residual_entropy_bits: 0.0,
        scores: vec![],
        classification_accuracy: None,
        viterbi_accuracy: None,
        inputs: vec![],
        priority_curve: vec![],
        cost_unit: None,
        map: None,
        highlights: vec![],
    };
    let html = render_html(&one).unwrap();
    assert!(html.contains("only.jpg") && html.contains("No images are returned."));
    // Gaps in the indices (a subset of a traverse) are drawn at their places.
    let mut gappy = simulated(30, 3, 8);
    for (k, img) in gappy.images.iter_mut().enumerate() {
        img.index = 100 + 3 * k;
    }
    for s in &mut gappy.scores {
        s.selected = s.selected.iter().map(|&t| 100 + 3 * t).collect();
    }
    let html = render_html(&gappy).unwrap();
    assert!(html.contains("index 100–187"));
}

#[test]
fn same_data_gives_the_same_bytes() {
    // Two reports built independently from the same seed, rendered twice each: the page holds
    // no time stamps and no hash-map order, so a saved plan redraws to identical bytes.
    let a = simulated(300, 12, 21);
    let b = simulated(300, 12, 21);
    assert_eq!(a, b);
    let first = render_html(&a).unwrap();
    assert_eq!(render_html(&a).unwrap(), first);
    assert_eq!(render_html(&b).unwrap(), first);
    assert_eq!(render_html(&a.clone()).unwrap().into_bytes(), first.clone().into_bytes());
    // And a change in the data changes the page.
    let mut c = a.clone();
    c.title.push('!');
    assert_ne!(render_html(&c).unwrap(), first);
}

#[test]
fn text_is_escaped() {
    let mut data = simulated(12, 2, 9);
    let pos = data.images.iter().position(|i| i.selected).unwrap();
    data.images[pos].file = r#"<script>alert("x")</script> & 'co'.jpg"#.into();
    data.title = "Sol <9> & drive".into();
    data.states[1] = "sand & <dust>".into();
    data.method = "optimal<b>".into();
    data.scores[0].method = "optimal<b>".into();
    data.inputs.push(("note".into(), "</footer><script>".into()));
    let html = render_html(&data).unwrap();
    assert!(!html.contains("<script"), "raw markup leaked");
    assert!(!html.contains("<dust>") && !html.contains("optimal<b>") && !html.contains("<9>"));
    assert!(
        html.contains("&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; &#39;co&#39;.jpg")
    );
    assert!(html.contains("Sol &lt;9&gt; &amp; drive"));
    assert!(html.contains("sand &amp; &lt;dust&gt;"));
}

#[test]
fn inconsistent_data_is_an_error() {
    let good = simulated(10, 2, 1);
    let check = |f: &dyn Fn(&mut ReportData), what: &str| {
        let mut d = good.clone();
        f(&mut d);
        let e = render_html(&d).expect_err(what);
        // Every error explains itself in one line.
        assert!(!e.to_string().is_empty() && !e.to_string().contains('\n'), "{what}: {e}");
        e
    };
    // The checks of the chart core, wrapped.
    let chart = |f: &dyn Fn(&mut ReportData), what: &str| match check(f, what) {
        ReportError::Chart(e) => e,
        other => panic!("{what}: not a chart error: {other}"),
    };
    let e = chart(&|d| d.images[4].posterior = vec![0.5, 0.5], "short posterior");
    assert_eq!(
        e,
        ChartError::LengthMismatch {
            field: "images[4].posterior".into(),
            expected: 3,
            got: 2,
            per: "state"
        }
    );
    assert_eq!(e.to_string(), "images[4].posterior: expected 3 entries (one per state), got 2");
    let e = chart(&|d| d.images[2].class_probabilities = vec![1.0], "short class probabilities");
    assert!(
        matches!(&e, ChartError::LengthMismatch { field, .. } if field == "images[2].class_probabilities"),
        "{e}"
    );
    let e = chart(&|d| d.images[0].posterior = vec![f64::NAN, 0.5, 0.5], "NaN");
    assert!(
        matches!(&e, ChartError::InvalidValue { field, .. } if field == "images[0].posterior[0]"),
        "{e}"
    );
    let e = chart(&|d| d.images[0].posterior = vec![0.5, 0.5, 0.5], "sum 1.5");
    assert!(matches!(e, ChartError::NotNormalised { .. }), "{e}");
    let e = chart(&|d| d.images[3].viterbi = 3, "viterbi out of range");
    assert_eq!(
        e,
        ChartError::IndexOutOfRange {
            field: "images[3].viterbi".into(),
            position: 3,
            value: 3,
            limit: 3
        }
    );
    let e = chart(&|d| d.images[3].truth = Some(7), "truth out of range");
    assert!(matches!(e, ChartError::IndexOutOfRange { value: 7, .. }), "{e}");
    let e = chart(&|d| d.images[5].index = 2, "out of order");
    assert_eq!(e, ChartError::NotInTraverseOrder { position: 5, index: 2, previous: 4 });
    let e = chart(&|d| d.images[1].entropy_before_bits = 2.0, "entropy above log2 3");
    assert!(
        matches!(&e, ChartError::InvalidValue { field, .. } if field == "images[1].entropy_before_bits"),
        "{e}"
    );
    let e = chart(&|d| d.scores[1].selected.push(99), "unknown image");
    assert!(
        matches!(&e, ChartError::UnknownImage { field, index: 99, .. } if field == "scores[1].selected"),
        "{e}"
    );
    let e = check(
        &|d| {
            let i = d.images.iter().position(|i| !i.selected).unwrap();
            d.images[i].selected = true;
        },
        "flags differ from the score",
    );
    assert!(matches!(e, ReportError::SelectionMismatch { in_scores: 2, in_images: 3, .. }));
    let e = chart(&|d| d.images.clear(), "no images");
    assert_eq!(e, ChartError::Empty { field: "images".into() });
    let e = chart(&|d| d.states = (0..9).map(|s| s.to_string()).collect(), "nine states");
    assert_eq!(e, ChartError::TooManyStates { states: 9, max: 8 });
    let e = check(
        &|d| {
            d.images[0].thumbnail =
                Some(Thumbnail { mime: "text/html", bytes: vec![1], width: 1, height: 1 })
        },
        "bad mime",
    );
    assert!(matches!(e, ReportError::InvalidThumbnail { image: 0, .. }), "{e}");
    let e = chart(&|d| d.scores[2].label_error = Some(1.5), "label error above 1");
    assert!(matches!(e, ChartError::InvalidValue { .. }), "{e}");
}

/// The send order: a section with the prefix curve (`<svg id="priority">`, one point per
/// prefix, each sent point a link to its row) and a table in send order, a send and a why
/// column in the table of returned images; broken send orders are errors.
#[test]
fn send_order_is_drawn_and_checked() {
    let data = simulated(40, 5, 3);
    let html = render_html(&data).unwrap();
    let start = html.find(r#"<svg id="priority" class="curve""#).expect("the curve");
    let svg = &html[start..start + html[start..].find("</svg>").unwrap()];
    // Six points (0 to 5 images), five of them links to the rows of the images sent.
    assert_eq!(svg.matches("<title>first ").count(), 6);
    assert_eq!(svg.matches(r##"<a href="#row-"##).count(), 5);
    let mut rows = Vec::new();
    for img in data.images.iter().filter(|i| i.selected) {
        let p = img.priority.unwrap();
        rows.push((p, img.index));
        assert!(svg.contains(&format!(r##"<a href="#row-{}">"##, img.index)));
        let why = img.reason.as_deref().unwrap().replace('>', "&gt;");
        assert!(html.contains(&format!(r#"<td class="n">{p}</td>"#)));
        assert!(html.contains(&format!("<td>{why}</td>")), "{why}");
    }
    // The table of the section lists the images in send order.
    rows.sort_unstable();
    let section = &html[html.find(r#"<section id="send-order">"#).unwrap()..];
    let section = &section[..section.find("</section>").unwrap()];
    let mut at = 0;
    for (p, t) in rows {
        let row = format!(r##"<tr><td class="n">{p}</td><td class="n"><a href="#row-{t}">"##);
        let found = section[at..].find(&row).unwrap_or_else(|| panic!("{row}"));
        at += found + row.len();
    }
    // Without a send order there is no section and no column.
    let mut plain = data.clone();
    plain.priority_curve.clear();
    for img in &mut plain.images {
        img.priority = None;
        img.reason = None;
    }
    let html = render_html(&plain).unwrap();
    assert!(!html.contains("send-order") && !html.contains("<th>why</th>"));
    // Broken send orders.
    let returned: Vec<usize> =
        (0..data.images.len()).filter(|&i| data.images[i].selected).collect();
    let other = (0..data.images.len()).find(|&i| !data.images[i].selected).unwrap();
    type Breakage<'a> = Box<dyn Fn(&mut ReportData) + 'a>;
    let broken: Vec<(Breakage, &str)> = vec![
        (Box::new(move |d| d.images[other].priority = Some(2)), "priority"),
        (Box::new(move |d| d.images[other].reason = Some("x".into())), "reason"),
        (Box::new(|d| d.images[returned[0]].priority = Some(9)), "priority"),
        (Box::new(|d| d.images[returned[1]].priority = d.images[returned[0]].priority), "two"),
        (Box::new(|d| d.images[returned[1]].priority = None), "some returned images only"),
        (Box::new(|d| d.images[returned[1]].reason = Some("a\nb".into())), "one line"),
        (Box::new(|d| d.priority_curve.truncate(5)), "priority_curve"),
        (Box::new(|d| d.priority_curve[2].er_bits = f64::NAN), "priority_curve[2]"),
        (Box::new(|d| d.priority_curve[3].images = 4), "priority_curve[3].images"),
    ];
    for (i, (f, what)) in broken.iter().enumerate() {
        let mut d = data.clone();
        f(&mut d);
        let e = render_html(&d).expect_err(what);
        assert!(matches!(e, ReportError::SendOrder { .. }), "case {i}: {e}");
        assert!(e.to_string().contains(what), "case {i}: {e}");
    }
}

#[test]
fn novelty_track_is_drawn_when_every_image_has_a_percentile() {
    let mut data = simulated(40, 5, 3);
    assert!(!render_html(&data).unwrap().contains(">novelty<"));
    // Image 7 is novel (above the 95th percentile), the rest are not.
    for img in &mut data.images {
        img.novelty = Some(if img.index == 7 { 99.5 } else { 10.0 + img.index as f64 });
    }
    let html = render_html(&data).unwrap();
    assert!(html.contains(">novelty<"));
    assert!(html.contains("novelty: percentile 99.5"));
    assert!(html.contains("novelty: percentile 12.0"));
    // One novel column in the accent colour.
    assert_eq!(html.matches(r##"fill="#3b3b3b""##).count(), 1);
    // One image without a percentile: no track.
    let mut partial = data.clone();
    partial.images[3].novelty = None;
    assert!(!render_html(&partial).unwrap().contains(">novelty<"));
    // A percentile out of range names the image.
    let mut bad = data.clone();
    bad.images[4].novelty = Some(f64::NAN);
    let e = render_html(&bad).unwrap_err().to_string();
    assert!(e.contains("images[4].novelty") && e.contains("[0, 100]"), "{e}");
}

#[test]
fn thumbnails_are_valid_data_urls_of_the_requested_size() {
    let dir = scratch("thumbs");
    let wide = dir.join("wide.png");
    image::RgbImage::from_fn(300, 200, |x, y| image::Rgb([x as u8, y as u8, 90]))
        .save(&wide)
        .unwrap();
    let tall = dir.join("tall.jpg");
    image::GrayImage::from_fn(120, 400, |x, y| image::Luma([((x + y) % 256) as u8]))
        .save(&tall)
        .unwrap();
    let alpha = dir.join("alpha.png");
    image::RgbaImage::from_pixel(64, 64, image::Rgba([10, 20, 30, 128])).save(&alpha).unwrap();
    let small = dir.join("small.png");
    image::RgbImage::from_pixel(40, 30, image::Rgb([1, 2, 3])).save(&small).unwrap();

    let t_wide = thumbnail(&wide, 96).unwrap();
    assert_eq!((t_wide.mime, t_wide.width, t_wide.height), ("image/jpeg", 96, 64));
    let t_tall = thumbnail(&tall, 96).unwrap();
    assert_eq!((t_tall.mime, t_tall.width, t_tall.height), ("image/jpeg", 29, 96));
    let t_alpha = thumbnail(&alpha, 32).unwrap();
    assert_eq!((t_alpha.mime, t_alpha.width, t_alpha.height), ("image/png", 32, 32));
    assert_eq!(&t_alpha.bytes[..8], PNG_SIGNATURE);
    let t_small = thumbnail(&small, 96).unwrap();
    assert_eq!((t_small.width, t_small.height), (40, 30), "never enlarged");

    let mut data = simulated(4, 1, 2);
    let thumbs = [t_wide, t_tall, t_alpha, t_small];
    for (img, t) in data.images.iter_mut().zip(thumbs.iter()) {
        img.thumbnail = Some(t.clone());
    }
    let html = render_html(&data).unwrap();
    let urls = data_urls(&html);
    // Each thumbnail once in the strip, the returned one again in the table.
    assert_eq!(urls.len(), 5);
    for (mime, bytes) in &urls {
        let format = image::guess_format(bytes).unwrap();
        match mime.as_str() {
            "image/jpeg" => assert_eq!(format, image::ImageFormat::Jpeg),
            "image/png" => assert_eq!(format, image::ImageFormat::Png),
            other => panic!("unexpected mime {other}"),
        }
        let decoded = image::load_from_memory(bytes).unwrap();
        assert!(decoded.width().max(decoded.height()) <= 96);
        assert!(thumbs.iter().any(|t| t.bytes == *bytes && t.width == decoded.width()));
    }

    // Errors name the file.
    let missing = dir.join("missing.jpg");
    let e = thumbnail(&missing, 96).unwrap_err();
    assert!(matches!(e, ReportError::Io { .. }) && e.to_string().contains("missing.jpg"), "{e}");
    let junk = dir.join("junk.jpg");
    std::fs::write(&junk, b"\xFF\xD8 truncated").unwrap();
    let e = thumbnail(&junk, 96).unwrap_err();
    assert!(matches!(e, ReportError::Decode { .. }) && e.to_string().contains("junk.jpg"), "{e}");
    assert!(matches!(thumbnail(&wide, 0), Err(ReportError::ThumbnailSize { max_side: 0 })));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn long_traverses_are_binned_to_the_chart_width() {
    let data = simulated(5000, 40, 11);
    let html = render_html(&data).unwrap();
    // Columns are at most one per pixel of the 956-pixel plot area.
    let columns = html.matches(r#"class="hov""#).count();
    assert!(columns > 900 && columns <= 960, "{columns} columns");
    assert!(html.contains("neighbouring images share a column"));
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report-long-sample.html");
    std::fs::write(&path, &html).unwrap();
    println!("wrote {}", path.display());
    assert_eq!(html.matches(r#"class="tile sel""#).count(), 40);
    // Without thumbnails the page stays small enough to open instantly.
    assert!(html.len() < 8_000_000, "{} bytes", html.len());
}

/// Renders `html_path` with headless Chromium to `png_path`; panics when Chromium is absent.
fn screenshot(html_path: &Path, png_path: &Path, height: u32) {
    assert!(Path::new(CHROMIUM).exists(), "{CHROMIUM} is not installed");
    let profile = html_path.with_extension("chromium-profile");
    let _ = std::fs::remove_file(png_path);
    let mut child = Command::new(CHROMIUM)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", png_path.display()))
        .arg(format!("--window-size=1280,{height}"))
        .arg(format!("file://{}", html_path.display()))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("chromium starts");
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "chromium failed: {status}");
            break;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = std::fs::remove_dir_all(&profile);
}

#[test]
#[ignore = "needs chromium (/usr/bin/chromium)"]
fn browser_headless_chromium_draws_the_page() {
    let dir = scratch("browser");
    // Synthetic thumbnails, so that the test needs no data set.
    let mut data = simulated(60, 10, 4);
    for img in &mut data.images {
        let path = dir.join(format!("{}.png", img.index));
        let shade = (40 + 3 * img.index) as u8;
        image::RgbImage::from_fn(128, 128, |x, y| image::Rgb([shade, (x ^ y) as u8, 120]))
            .save(&path)
            .unwrap();
        img.thumbnail = Some(thumbnail(&path, 80).unwrap());
    }
    let html_path = dir.join("report.html");
    std::fs::write(&html_path, render_html(&data).unwrap()).unwrap();
    let png_path = dir.join("shot.png");
    screenshot(&html_path, &png_path, 2000);
    let png = std::fs::read(&png_path).expect("chromium wrote the screenshot");
    assert_eq!(&png[..8], PNG_SIGNATURE);
    assert!(png.len() > 10_000, "screenshot of {} bytes looks empty", png.len());
    let shot = image::load_from_memory(&png).unwrap();
    assert_eq!((shot.width(), shot.height()), (1280, 2000));
    // Not a blank page: many distinct colours (thumbnails, state colours, text).
    let rgb = shot.to_rgb8();
    let mut colours: Vec<[u8; 3]> = rgb.pixels().step_by(37).map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 200, "{} distinct colours", colours.len());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Sixty consecutive AI4Mars Navcam images (the window of the manifest, in spacecraft-clock
/// order, where all three states are most common) with simulated classifications; writes
/// `target/tmp/report-sample.html`.
#[test]
#[ignore = "needs DOWNLINK_DATA (the shared data folder)"]
fn data_ai4mars_sample_report() {
    let data_dir = std::env::var_os("DOWNLINK_DATA")
        .expect("DOWNLINK_DATA must name the shared data folder (the one holding ai4mars/)");
    let root = PathBuf::from(data_dir).join("ai4mars");
    let manifest = std::fs::read_to_string(root.join("manifest.csv"))
        .unwrap_or_else(|e| panic!("{}: {e}", root.join("manifest.csv").display()));
    // (file, state, 1-based data row of the manifest); rows of other labels are left out.
    let rows: Vec<(String, usize, usize)> = manifest
        .lines()
        .skip(1)
        .enumerate()
        .filter_map(|(row, l)| {
            let f: Vec<&str> = l.split(',').collect();
            let s = STATES.iter().position(|s| *s == f[5])?;
            Some((f[0].to_string(), s, row + 1))
        })
        .collect();
    const T: usize = 60;
    let changes = |w: &[(String, usize, usize)]| w.windows(2).filter(|p| p[0].1 != p[1].1).count();
    // The window where the rarest of the three states is most common (ties: most changes).
    let start = (0..=rows.len() - T)
        .max_by_key(|&s| {
            let w = &rows[s..s + T];
            let rarest = (0..3).map(|k| w.iter().filter(|r| r.1 == k).count()).min();
            (rarest, changes(w), std::cmp::Reverse(s))
        })
        .unwrap();
    let window = &rows[start..start + T];
    let (first_row, last_row) = (window[0].2, window[T - 1].2);
    let truth: Vec<usize> = window.iter().map(|r| r.1).collect();
    // Classifications: right 80% of the time, otherwise one of the other two states.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2008);
    let symbols: Vec<usize> = truth
        .iter()
        .map(|&x| if rng.gen_bool(0.8) { x } else { (x + rng.gen_range(1..3)) % 3 })
        .collect();
    let files: Vec<String> = window.iter().map(|r| r.0.clone()).collect();
    let thumbs =
        files.iter().map(|f| Some(thumbnail(&root.join("images").join(f), 96).unwrap())).collect();
    let mut data = build(&truth, &symbols, files, thumbs, 10, 2008);
    data.title = format!("AI4Mars sample: Curiosity Navcam, manifest rows {first_row}–{last_row}");
    data.inputs = vec![
        ("images".into(), root.join("images").display().to_string()),
        (
            "manifest".into(),
            format!("{} (rows {first_row}–{last_row})", root.join("manifest.csv").display()),
        ),
        ("classifier".into(), "simulated: right 80% (seed 2008)".into()),
        ("model".into(), "3 states, stay 0.9, classifier accuracy 0.8".into()),
        ("downlink".into(), env!("CARGO_PKG_VERSION").into()),
    ];
    let html = render_html(&data).unwrap();
    assert!(!html.contains("http://") && !html.contains("https://"));
    // Every thumbnail is embedded (once in the strip, the 10 returned ones again in the table).
    assert_eq!(data_urls(&html).len(), T + 10);
    for file in &data.images.iter().map(|i| i.file.clone()).collect::<Vec<_>>() {
        assert!(html.contains(file.as_str()), "{file}");
    }
    let html_path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report-sample.html");
    std::fs::write(&html_path, &html).unwrap();
    println!("wrote {} ({} bytes)", html_path.display(), html.len());
}
