//! Figures: SVG and PNG output, input checking, the traverse geometry shared with the report,
//! and sample figures in `target/tmp/plot-samples/` (written by `sample_figures`).
#![cfg(feature = "plot")]

use downlink_core::hmm::{posterior_chain, sample, Evidence, Hmm};
use downlink_core::select::{self, Budget, Constraints, SegmentCosts};
use downlink_core::Matrix;
use downlink_report::chart::ChartError;
use downlink_report::plot::{
    heatmap_png, heatmap_svg, traverse_png, traverse_svg, Heatmap, PlotError, TraverseFigure,
};
use downlink_report::report::{render_html, MethodScore, ReportData, ReportImage};
use rand::SeedableRng;

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// A simulated traverse from the seed paper's symmetric model (`d` states, stay 0.9, classifier
/// right 90%), with the optimal and periodic selections of `k` images.
fn simulated(d: usize, t: usize, k: usize, seed: u64) -> TraverseFigure {
    let hmm = Hmm::symmetric(d, 0.9, 0.9).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let s = sample(&hmm, t, &mut rng).unwrap();
    let ev = Evidence::from_symbols(&hmm, &s.symbols).unwrap();
    let chain = posterior_chain(&hmm, &ev).unwrap();
    let costs = SegmentCosts::compute(&chain);
    let budget = Budget::Count(k);
    let opt = select::optimal(&costs, &budget, &Constraints::default()).unwrap();
    let per = select::periodic(&chain, &budget, &Constraints::default()).unwrap();
    let names = ["bedrock", "sediment", "basalt", "dust", "evaporite", "regolith", "ice", "clay"];
    TraverseFigure {
        title: format!("Simulated traverse: {t} images, {k} returned"),
        state_names: names[..d].iter().map(|s| s.to_string()).collect(),
        truth: Some(s.states),
        classification: s.symbols.into_iter().map(Some).collect(),
        posterior: chain.marginals().clone(),
        selected: opt.selected,
        selected_label: "optimal".into(),
        comparison: Some(("periodic".into(), per.selected)),
    }
}

/// A smooth synthetic figure of merit over a (transition, error) probability grid.
fn sweep_map() -> Heatmap {
    let xs: Vec<f64> = (1..=10).map(|i| i as f64 * 0.05).collect();
    let ys: Vec<f64> = (0..8).map(|i| i as f64 * 0.05).collect();
    let values = ys
        .iter()
        .map(|&e| xs.iter().map(|&p| 20.0 * (1.0 + 4.0 * e) / (0.2 + 10.0 * p)).collect())
        .collect();
    Heatmap {
        title: "Spread of returned samples over the parameter grid".into(),
        x_label: "transition probability P(X_t != X_{t-1})".into(),
        y_label: "classifier error probability P(Y_t != X_t)".into(),
        colour_label: "variance of inter-sample distance (images^2)".into(),
        xs,
        ys,
        values,
        diverging_at: None,
    }
}

/// Width and height from a PNG, decoded in full.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], PNG_SIGNATURE);
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png).unwrap();
    (img.width(), img.height())
}

/// The input error of drawing as SVG and as PNG, which must be the same.
fn input_error<A, B>(svg: Result<A, PlotError>, png: Result<B, PlotError>) -> ChartError {
    let (Err(svg), Err(png)) = (svg, png) else { panic!("bad input was drawn") };
    // As text: a NaN value in the error is not equal to itself.
    assert_eq!(svg.to_string(), png.to_string());
    match svg {
        PlotError::Chart(e) => e,
        other => panic!("not an input error: {other}"),
    }
}

/// The `height` attribute of an SVG document.
fn svg_height(svg: &str) -> u32 {
    let rest = &svg[svg.find(r#"height=""#).unwrap() + 8..];
    rest[..rest.find('"').unwrap()].parse::<f64>().unwrap() as u32
}

#[test]
fn traverse_svg_has_title_tracks_and_rows() {
    let fig = simulated(2, 30, 5, 1);
    let svg = traverse_svg(&fig).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains(r#"xmlns="http://www.w3.org/2000/svg""#), "a stand-alone document");
    assert!(svg.contains(r#"width="1140.0""#));
    for text in [
        "Simulated traverse: 30 images, 5 returned",
        "image index along the traverse",
        "P(state |",
        ">bedrock<",
        ">sediment<",
        ">classification<",
        ">truth<",
        "returned by optimal (5)",
        "periodic would return (5)",
    ] {
        assert!(svg.contains(text), "missing {text:?}");
    }
    // The figure has no Viterbi labels or entropies to show.
    assert!(!svg.contains("Viterbi") && !svg.contains("entropy"));
    // One track per state, in the state's Okabe-Ito colour (chart::palette).
    assert_eq!(svg.matches(r##"fill="#f6f8fa""##).count(), 2);
    assert!(svg.contains(r##"fill="#0072b2" fill-opacity="0.85""##));
    assert!(svg.contains(r##"fill="#e69f00" fill-opacity="0.85""##));
    // A triangle per returned image, a diamond per periodic pick, each with a tool tip.
    assert_eq!(svg.matches("<title>returned: image ").count(), 5);
}

#[test]
fn traverse_png_has_the_size_of_the_svg_and_renders_text() {
    let fig = simulated(2, 30, 5, 1);
    let a = traverse_png(&fig).unwrap();
    let height = svg_height(&traverse_svg(&fig).unwrap());
    assert!(height >= 300, "{height}");
    assert_eq!(png_size(&a), (1140, height));
    let b = traverse_png(&TraverseFigure { title: "Another title".into(), ..fig.clone() }).unwrap();
    assert_ne!(a, b, "the title must reach the pixels");
    // The title band (48 px) has many more dark pixels with a title than without one.
    let dark = |bytes: &[u8]| {
        let img = image::load_from_memory(bytes).unwrap().to_rgb8();
        (0..1140)
            .flat_map(|x| (0..48).map(move |y| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 100))
            .count()
    };
    let untitled = traverse_png(&TraverseFigure { title: String::new(), ..fig.clone() }).unwrap();
    assert!(dark(&a) > dark(&untitled) + 300, "{} vs {}", dark(&a), dark(&untitled));
    // Inside the track of state 1 (sediment, orange #e69f00) where its posterior is near 1,
    // the pixels are the state's colour at 85% on the track's #f6f8fa.
    let img = image::load_from_memory(&a).unwrap().to_rgb8();
    let t = (0..30).find(|&t| fig.posterior.get(t, 1) > 0.99).expect("a sure sediment image");
    let chart = fig.chart();
    let layout = chart.layout(downlink_report::chart::WIDTH);
    let (x, y) = (layout.x(t), 48.0 + layout.tracks[1].bottom() - 4.0);
    let px = img.get_pixel(x.round() as u32, y.round() as u32).0;
    // 0.85 * (230, 159, 0) + 0.15 * (246, 248, 250), rounded.
    let expected = [232.0, 172.0, 38.0];
    for (got, want) in px.iter().zip(expected) {
        approx::assert_abs_diff_eq!(f64::from(*got), want, epsilon = 2.0);
    }
}

#[test]
fn traverse_draws_many_images_and_states() {
    let fig = simulated(6, 3000, 40, 3);
    let svg = traverse_svg(&fig).unwrap();
    for name in &fig.state_names {
        assert!(svg.contains(&format!(">{name}<")));
    }
    let height = svg_height(&svg);
    assert!(height > svg_height(&traverse_svg(&simulated(2, 3000, 40, 3)).unwrap()));
    assert_eq!(png_size(&traverse_png(&fig).unwrap()), (1140, height));
    // Soft evidence, no truth, no comparison, a single image.
    let one = TraverseFigure {
        title: "one image".into(),
        state_names: vec!["a".into(), "b".into()],
        truth: None,
        classification: vec![None],
        posterior: Matrix::from_rows(&[[0.5, 0.5]]).unwrap(),
        selected: vec![0, 0],
        selected_label: "optimal".into(),
        comparison: None,
    };
    let svg = traverse_svg(&one).unwrap();
    assert!(svg.contains("returned by optimal (1)") && !svg.contains(">truth<"));
    // The soft classification is drawn grey (chart::palette::UNKNOWN).
    assert!(svg.contains(r##"fill="#d9d9d9""##));
    assert_eq!(png_size(&traverse_png(&one).unwrap()).0, 1140);
}

#[test]
fn long_traverses_stay_small() {
    // Worst case for run merging: the true unit and the classification change at every image.
    let t = 200_000;
    let p: Vec<[f64; 2]> =
        (0..t).map(|i| [0.5 + 0.5 * (i as f64).sin(), 0.5 - 0.5 * (i as f64).sin()]).collect();
    let fig = TraverseFigure {
        title: "long".into(),
        state_names: vec!["a".into(), "b".into()],
        truth: Some((0..t).map(|i| i % 2).collect()),
        classification: (0..t).map(|i| if i % 7 == 0 { None } else { Some((i / 3) % 2) }).collect(),
        posterior: Matrix::from_rows(&p).unwrap(),
        selected: (0..t).step_by(3).collect(),
        selected_label: "optimal".into(),
        comparison: Some(("all".into(), (0..t).collect())),
    };
    let svg = traverse_svg(&fig).unwrap();
    // About one mark per pixel column and state: a few thousand elements, not 200 000.
    assert!(svg.len() < 2_000_000, "{} bytes", svg.len());
    // At most one marker per pixel column (956 of them), not 66 667.
    let markers = svg.matches("<title>returned: image ").count();
    assert!(markers > 900 && markers <= 956, "{markers} markers");
    assert_eq!(png_size(&traverse_png(&fig).unwrap()).0, 1140);
}

#[test]
fn traverse_rejects_bad_input() {
    let good = simulated(2, 10, 2, 5);
    let check = |fig: TraverseFigure| input_error(traverse_svg(&fig), traverse_png(&fig));
    let e = check(TraverseFigure { posterior: Matrix::zeros(0, 2), ..good.clone() });
    assert!(matches!(e, ChartError::Empty { ref field } if field == "posterior"), "{e}");
    let e = check(TraverseFigure { state_names: vec![], ..good.clone() });
    assert!(matches!(e, ChartError::Empty { ref field } if field == "state_names"), "{e}");
    let e = check(TraverseFigure { classification: vec![Some(0); 9], ..good.clone() });
    assert_eq!(
        e,
        ChartError::LengthMismatch {
            field: "classification".into(),
            expected: 10,
            got: 9,
            per: "image"
        }
    );
    assert_eq!(e.to_string(), "classification: expected 10 entries (one per image), got 9");
    let e = check(TraverseFigure { truth: Some(vec![0; 11]), ..good.clone() });
    assert!(matches!(e, ChartError::LengthMismatch { expected: 10, got: 11, .. }), "{e}");
    let e = check(TraverseFigure { truth: Some(vec![2; 10]), ..good.clone() });
    assert!(matches!(e, ChartError::IndexOutOfRange { value: 2, limit: 2, .. }), "{e}");
    let e = check(TraverseFigure { selected: vec![3, 10], ..good.clone() });
    assert_eq!(e, ChartError::UnknownImage { field: "selected".into(), position: 1, index: 10 });
    let e = check(TraverseFigure { comparison: Some(("p".into(), vec![99])), ..good.clone() });
    assert!(matches!(e, ChartError::UnknownImage { ref field, .. } if field == "comparison"));
    let mut classification = good.classification.clone();
    classification[4] = Some(7);
    let e = check(TraverseFigure { classification, ..good.clone() });
    assert_eq!(
        e,
        ChartError::IndexOutOfRange {
            field: "classification[4]".into(),
            position: 4,
            value: 7,
            limit: 2
        }
    );
    let mut posterior = good.posterior.clone();
    posterior.set(3, 1, f64::NAN);
    let e = check(TraverseFigure { posterior, ..good.clone() });
    assert!(matches!(e, ChartError::InvalidValue { ref field, .. } if field == "posterior[3][1]"));
    let mut posterior = good.posterior.clone();
    posterior.set(0, 0, 1.5);
    assert!(matches!(
        check(TraverseFigure { posterior, ..good.clone() }),
        ChartError::InvalidValue { .. }
    ));
    let mut posterior = good.posterior.clone();
    posterior.set(5, 0, 0.0);
    posterior.set(5, 1, 0.5);
    let e = check(TraverseFigure { posterior, ..good.clone() });
    assert!(matches!(e, ChartError::NotNormalised { ref field, .. } if field == "posterior[5]"));
    let e = check(TraverseFigure { posterior: Matrix::zeros(10, 3), ..good.clone() });
    assert!(matches!(e, ChartError::LengthMismatch { expected: 2, got: 3, .. }), "{e}");
    let many: Vec<String> = (0..9).map(|i| i.to_string()).collect();
    let e = check(TraverseFigure { state_names: many, ..good });
    assert_eq!(e, ChartError::TooManyStates { states: 9, max: 8 });
}

#[test]
fn heatmap_svg_and_png() {
    let map = sweep_map();
    let svg = heatmap_svg(&map).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for text in [
        map.title.as_str(),
        "transition probability P(X_t != X_{t-1})",
        "classifier error probability P(Y_t != X_t)",
        "variance of inter-sample distance (images^2)",
        "0.05",
        "0.50",
    ] {
        assert!(svg.contains(text), "missing {text:?}");
    }
    assert!(!svg.contains("no data"), "no NaN, no note");
    let png = heatmap_png(&map).unwrap();
    assert_eq!(png_size(&png), (800, 600));
    let other = heatmap_png(&Heatmap { title: "Other".into(), ..map }).unwrap();
    assert_ne!(png, other);
}

#[test]
fn heatmap_handles_missing_and_degenerate_data() {
    let mut map = sweep_map();
    map.values[2][3] = f64::NAN;
    map.values[0][0] = f64::NAN;
    let svg = heatmap_svg(&map).unwrap();
    assert!(svg.contains("no data (2 of 80 cells)"), "note about NaN cells");
    // One cell; constant values; a diverging scale whose data sit on one side of the centre.
    let one = Heatmap { xs: vec![0.1], ys: vec![0.2], values: vec![vec![3.0]], ..sweep_map() };
    assert_eq!(png_size(&heatmap_png(&one).unwrap()), (800, 600));
    let flat = Heatmap { values: vec![vec![2.0; 10]; 8], ..sweep_map() };
    heatmap_svg(&flat).unwrap();
    let ratio = Heatmap { diverging_at: Some(1.0), values: vec![vec![1.0; 10]; 8], ..sweep_map() };
    assert!(heatmap_svg(&ratio).unwrap().contains("white = 1"));
    let nan = Heatmap { values: vec![vec![f64::NAN; 10]; 8], ..sweep_map() };
    assert_eq!(
        heatmap_png(&nan).unwrap_err(),
        PlotError::Chart(ChartError::NoData { field: "values".into(), cells: 80 })
    );
}

#[test]
fn heatmap_rejects_bad_input() {
    let check = |map: Heatmap| input_error(heatmap_svg(&map), heatmap_png(&map));
    let e = check(Heatmap { xs: vec![], values: vec![vec![]; 8], ..sweep_map() });
    assert!(matches!(e, ChartError::Empty { ref field } if field == "xs"), "{e}");
    let e = check(Heatmap { ys: vec![], values: vec![], ..sweep_map() });
    assert!(matches!(e, ChartError::Empty { ref field } if field == "ys"), "{e}");
    let mut map = sweep_map();
    map.values.pop();
    assert_eq!(
        check(map),
        ChartError::LengthMismatch {
            field: "values".into(),
            expected: 8,
            got: 7,
            per: "row of ys"
        }
    );
    let mut map = sweep_map();
    map.values[5].push(1.0);
    let e = check(map);
    assert_eq!(
        e,
        ChartError::LengthMismatch {
            field: "values[5]".into(),
            expected: 10,
            got: 11,
            per: "column of xs"
        }
    );
    assert_eq!(e.to_string(), "values[5]: expected 10 entries (one per column of xs), got 11");
    let mut map = sweep_map();
    map.xs[4] = map.xs[3];
    assert!(matches!(check(map), ChartError::NotAscending { index: 4, .. }));
    let mut map = sweep_map();
    map.ys[1] = f64::NAN;
    assert!(matches!(check(map), ChartError::InvalidValue { .. }));
    let mut map = sweep_map();
    map.values[1][1] = f64::INFINITY;
    let e = check(map);
    assert!(matches!(e, ChartError::InvalidValue { ref field, .. } if field == "values[1][1]"));
    let e = check(Heatmap { diverging_at: Some(f64::NAN), ..sweep_map() });
    assert!(matches!(e, ChartError::InvalidValue { ref field, .. } if field == "diverging_at"));
}

#[test]
fn hostile_text_is_escaped_and_kept_on_one_line() {
    let mut fig = simulated(2, 12, 2, 9);
    fig.title = "a <b> & \"c\"\nnext line".into();
    fig.state_names = vec!["<x>".into(), "&y".into()];
    let svg = traverse_svg(&fig).unwrap();
    assert!(svg.contains("a &lt;b&gt; &amp;"));
    assert!(!svg.contains("<b>") && !svg.contains("<x>"));
    let long = "very long title ".repeat(30);
    let svg = traverse_svg(&TraverseFigure { title: long, ..fig }).unwrap();
    assert!(svg.contains('…'), "an over-long title is shortened");
}

/// The sample figures of the README and the docs, written to `target/tmp/plot-samples/` for a
/// person to look at; checked here to decode at their sizes and to differ from each other.
#[test]
fn sample_figures() {
    // Cargo's scratch folder of this build, so that no other checkout writes there meanwhile.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("plot-samples");
    std::fs::create_dir_all(&dir).unwrap();
    let mut written: Vec<(String, Vec<u8>)> = Vec::new();
    let mut write = |name: &str, bytes: Vec<u8>| {
        std::fs::write(dir.join(name), &bytes).unwrap();
        written.push((name.to_string(), bytes));
    };
    let fig3 = simulated(2, 30, 5, 1);
    write("traverse.png", traverse_png(&fig3).unwrap());
    write("traverse.svg", traverse_svg(&fig3).unwrap().into_bytes());
    write("traverse-6-states-3000.png", traverse_png(&simulated(6, 3000, 40, 3)).unwrap());
    write("traverse-2-states-3000.png", traverse_png(&simulated(2, 3000, 40, 3)).unwrap());
    write("traverse-6-states-150.png", traverse_png(&simulated(6, 150, 10, 3)).unwrap());
    // Too long for the O(T^2) segment costs in a test: evenly spaced picks stand in.
    let hmm = Hmm::symmetric(2, 0.99, 0.8).unwrap();
    let s = sample(&hmm, 30_000, &mut rand_chacha::ChaCha8Rng::seed_from_u64(8)).unwrap();
    let ev = Evidence::from_symbols(&hmm, &s.symbols).unwrap();
    let long = TraverseFigure {
        title: "30000 images (stay 0.99, classifier right 80%)".into(),
        state_names: vec!["bedrock".into(), "sediment".into()],
        classification: s.symbols.iter().copied().map(Some).collect(),
        truth: Some(s.states),
        posterior: posterior_chain(&hmm, &ev).unwrap().marginals().clone(),
        selected: (0..60).map(|i| i * 500 + 250).collect(),
        selected_label: "optimal".into(),
        comparison: None,
    };
    write("traverse-30000.png", traverse_png(&long).unwrap());
    let mut soft = simulated(3, 200, 8, 4);
    soft.truth = None;
    soft.comparison = None;
    for c in soft.classification.iter_mut().skip(50).take(30) {
        *c = None;
    }
    write("traverse-soft-3-states.png", traverse_png(&soft).unwrap());
    let map = sweep_map();
    write("heatmap.png", heatmap_png(&map).unwrap());
    write("heatmap.svg", heatmap_svg(&map).unwrap().into_bytes());
    let mut ratio = sweep_map();
    ratio.title = "Optimal / periodic variance ratio".into();
    ratio.colour_label = "variance ratio, optimal / periodic (1)".into();
    ratio.diverging_at = Some(1.0);
    ratio.values = ratio
        .ys
        .iter()
        .map(|&e| ratio.xs.iter().map(|&p| 0.4 + 2.0 * p + 1.5 * e).collect())
        .collect();
    ratio.values[7][9] = f64::NAN;
    ratio.values[6][9] = f64::NAN;
    write("heatmap-ratio.png", heatmap_png(&ratio).unwrap());
    let fine = Heatmap {
        xs: (0..60).map(|i| 0.005 + i as f64 * 0.005).collect(),
        ys: (0..45).map(|i| 0.01 * 1.08f64.powi(i)).collect(),
        values: (0..45)
            .map(|iy| {
                (0..60).map(|ix| ((ix as f64 / 9.0).sin() + iy as f64 / 30.0).abs()).collect()
            })
            .collect(),
        ..sweep_map()
    };
    write("heatmap-fine.png", heatmap_png(&fine).unwrap());
    let tiny = Heatmap { xs: vec![0.1], ys: vec![0.2], values: vec![vec![3.0]], ..sweep_map() };
    write("heatmap-one-cell.png", heatmap_png(&tiny).unwrap());
    let one = TraverseFigure {
        title: String::new(),
        state_names: vec!["a".into(), "b".into()],
        truth: Some(vec![1]),
        classification: vec![None],
        posterior: Matrix::from_rows(&[[0.3, 0.7]]).unwrap(),
        selected: vec![0],
        selected_label: "optimal".into(),
        comparison: Some(("periodic".into(), vec![0])),
    };
    write("traverse-one-image.png", traverse_png(&one).unwrap());

    assert_eq!(written.len(), 13);
    for (name, bytes) in &written {
        assert_eq!(&std::fs::read(dir.join(name)).unwrap(), bytes, "{name} on disk");
        if name.ends_with(".svg") {
            let svg = std::str::from_utf8(bytes).unwrap();
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{name}");
        } else if name.starts_with("heatmap") {
            assert_eq!(png_size(bytes), (800, 600), "{name}");
        } else {
            let (w, h) = png_size(bytes);
            assert!(w == 1140 && h >= 250, "{name}: {w} x {h}");
        }
    }
    // No two samples are the same picture.
    for (i, a) in written.iter().enumerate() {
        for b in &written[i + 1..] {
            assert_ne!(a.1, b.1, "{} and {} are identical", a.0, b.0);
        }
    }
}

/// Every `<rect>` or `<path>` element of `svg` with the given fill attribute, as written.
fn elements_with_fill<'a>(svg: &'a str, fill: &str) -> Vec<&'a str> {
    let mut out = Vec::new();
    for tag in ["<rect ", "<path "] {
        for (start, _) in svg.match_indices(tag) {
            let end = start + svg[start..].find('>').unwrap() + 1;
            let element = &svg[start..end];
            if element.contains(&format!(r#"fill="{fill}""#)) {
                out.push(element);
            }
        }
    }
    out
}

/// The x of every returned-image line (`stroke="#111111"`) of `svg`.
fn returned_lines(svg: &str) -> Vec<&str> {
    svg.match_indices("<line ")
        .map(|(start, _)| &svg[start..start + svg[start..].find("/>").unwrap()])
        .filter(|l| l.contains(r##"stroke="#111111""##))
        .map(|l| {
            let x = &l[l.find(r#"x1=""#).unwrap() + 4..];
            &x[..x.find('"').unwrap()]
        })
        .collect()
}

#[test]
fn report_chart_and_figure_share_the_traverse_geometry() {
    let fig = simulated(2, 40, 6, 12);
    // The same traverse as a report: posterior, classification, truth and picks of the figure.
    let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
    let ev = Evidence::from_symbols(
        &hmm,
        &fig.classification.iter().map(|c| c.unwrap()).collect::<Vec<_>>(),
    )
    .unwrap();
    let chain = posterior_chain(&hmm, &ev).unwrap();
    let before = chain.marginal_entropies();
    let after = select::residual_entropies(&chain, &fig.selected).unwrap();
    let truth = fig.truth.clone().unwrap();
    let (periodic_name, periodic) = fig.comparison.clone().unwrap();
    let data = ReportData {
        title: fig.title.clone(),
        states: fig.state_names.clone(),
        images: (0..40)
            .map(|t| ReportImage {
                index: t,
                file: format!("{t}.jpg"),
                thumbnail: None,
                classification: fig.state_names[fig.classification[t].unwrap()].clone(),
                class_probabilities: vec![],
                posterior: fig.posterior.row(t).to_vec(),
                viterbi: truth[t],
                truth: Some(truth[t]),
                selected: fig.selected.contains(&t),
                entropy_before_bits: before[t],
                entropy_after_bits: after[t],
                priority: None,
                reason: None,
                novelty: None,
            })
            .collect(),
        method: "optimal".into(),
        budget: "6 images".into(),
        prior_residual_entropy_bits: before.iter().sum(),
        scores: vec![MethodScore {
            method: periodic_name,
            selected: periodic,
            expected_residual_entropy_bits: 1.0,
            realised_residual_entropy_bits: None,
            label_error: None,
        }],
        classification_accuracy: None,
        viterbi_accuracy: None,
        inputs: vec![],
        priority_curve: vec![],
        cost_unit: None,
        map: None,
        highlights: vec![],
    };
    let html = render_html(&data).unwrap();
    let report = &html[html.find(r#"<svg class="chart""#).unwrap()..];
    let report = &report[..report.find("</svg>").unwrap()];
    let figure = traverse_svg(&fig).unwrap();
    // The figure draws the chart under its title, moved down by the title band.
    let figure = &figure[figure.find(r#"<g transform="translate(0 48.0)">"#).unwrap()..];

    // The same track rectangles (the report adds an entropy track below them) ...
    let tracks = elements_with_fill(figure, "#f6f8fa");
    assert_eq!(tracks.len(), 2);
    assert_eq!(elements_with_fill(report, "#f6f8fa")[..2], tracks[..]);
    // chart::geometry: 172 px left margin, first track 46 px from the top and 46 px tall,
    // 956 = 1140 - 172 - 12 px wide.
    assert!(tracks[0].starts_with(r#"<rect x="172.0" y="46.0" width="956.0" height="46.0""#));
    // ... the same posterior areas in them, column for column ...
    for colour in ["#0072b2", "#e69f00"] {
        let report_areas = elements_with_fill(report, colour);
        let figure_areas = elements_with_fill(figure, colour);
        let area = |v: &[&str]| v.iter().find(|e| e.contains("0.85")).map(|e| e.to_string());
        assert!(area(&figure_areas).is_some());
        assert_eq!(area(&report_areas), area(&figure_areas), "{colour}");
    }
    // ... and the returned images at the same x: image t at 172 + (t + 0.5) * 956 / 40.
    let lines = returned_lines(figure);
    assert_eq!(returned_lines(report), lines);
    let mut selected = fig.selected.clone();
    selected.sort_unstable();
    let expected: Vec<String> =
        selected.iter().map(|&t| format!("{:.1}", 172.0 + (t as f64 + 0.5) * 23.9)).collect();
    assert_eq!(lines, expected);
}
