//! The send order of a plan: made by `make_plan` (priorities, reasons, prefix curve), written
//! to plan.csv and plan.json, read back and checked, drawn in the report; plans written
//! without it still read and draw.

use downlink_core::hmm::{Evidence, Hmm};
use downlink_core::select::{expected_residual_entropy, Budget, Constraints, Method};
use downlink_core::Matrix;
use downlink_report::plan::{make_plan, Plan, PlanInput};

const CLASSIFIED: &str = "000000010000000111110111111010";

fn model() -> Hmm {
    let names = vec!["bedrock".to_string(), "sand".to_string()];
    let m = Matrix::symmetric_stochastic(2, 0.9);
    Hmm::new(names.clone(), vec![0.5, 0.5], m.clone(), Some((names, m))).unwrap()
}

fn obs() -> Vec<usize> {
    CLASSIFIED.bytes().map(|b| usize::from(b - b'0')).collect()
}

/// The plan of the 30-image traverse with `budget`, `method`, constraints and pieces.
fn plan_of(
    budget: Budget,
    method: Method,
    constraints: Constraints,
    segments: Vec<String>,
) -> Plan {
    let hmm = model();
    let obs = obs();
    let cost_column = matches!(budget, Budget::Cost { .. }).then(|| "bytes".to_string());
    let input = PlanInput {
        files: (0..30).map(|t| format!("NLB_{t:03}.jpg")).collect(),
        truth: Some((0..30).map(|t| usize::from(t >= 14)).collect()),
        budget,
        cost_column,
        method,
        constraints,
        segments,
        ..PlanInput::new(&hmm, Evidence::from_symbols(&hmm, &obs).unwrap())
    };
    make_plan(&input).unwrap()
}

/// The chosen ER recomputed from the plan's own model and evidence.
fn er_of(plan: &Plan, starts: &[usize]) -> f64 {
    let hmm = model();
    let mut ev = Evidence::from_symbols(&hmm, &obs()).unwrap();
    ev.set_segment_starts(starts).unwrap();
    let chain = downlink_core::hmm::posterior_chain(&hmm, &ev).unwrap();
    expected_residual_entropy(&chain, &plan.selected).unwrap()
}

/// Checks the send order of a made plan: priorities `1..=k` on the returned images only, a
/// reason for each, the curve from `ER({})` to the plan's `ER(S)`.
fn assert_send_order(plan: &Plan) {
    let k = plan.selected.len();
    let mut ranks: Vec<usize> = plan.images.iter().filter_map(|im| im.priority).collect();
    ranks.sort_unstable();
    assert_eq!(ranks, (1..=k).collect::<Vec<_>>());
    for im in &plan.images {
        assert_eq!(im.priority.is_some(), im.selected);
        assert_eq!(im.reason.is_some(), im.selected);
    }
    let curve = &plan.priority_curve;
    assert_eq!(curve.len(), k + 1);
    assert!((curve[0].er_bits - plan.prior_residual_entropy_bits).abs() < 1e-9);
    assert!((curve[k].er_bits - plan.expected_residual_entropy_bits).abs() < 1e-9);
    assert!(curve.windows(2).all(|w| w[1].er_bits <= w[0].er_bits + 1e-12));
}

/// A count budget on the exact route: the optimum of every size is beside the curve, and the
/// order, reasons and curve survive plan.json, plan.csv and the report.
#[test]
fn plans_carry_the_send_order() {
    let plan = plan_of(Budget::Count(6), Method::Optimal, Constraints::default(), vec![]);
    assert_eq!(plan.selected, vec![7, 14, 15, 20, 27, 29]);
    assert_send_order(&plan);
    assert!((plan.priority_curve[6].er_bits - er_of(&plan, &[])).abs() < 1e-9);
    assert!(plan.priority_curve.iter().all(|p| p.optimal_er_bits.is_some() && p.cost.is_none()));
    let reason = |t: usize| plan.images[t].reason.clone().unwrap();
    assert!(reason(7).starts_with("isolated contrary classification (classified sand"));
    assert!(reason(14).starts_with("likely bedrock -> sand boundary between images 14 and 15"));
    assert_eq!(reason(29), "uncertain stretch of 3 images (images 27-29)");
    // plan.json reads back to the same plan and redraws the same page.
    let back = Plan::from_json(&plan.to_json(), "plan.json").unwrap();
    assert_eq!(back, plan);
    let html = plan.render_report().unwrap();
    assert_eq!(back.render_report().unwrap(), html);
    assert_eq!(html.matches(r#"<svg id="priority""#).count(), 1);
    for t in &plan.selected {
        let escaped = reason(*t).replace('>', "&gt;");
        assert!(html.contains(&format!("<td>{escaped}</td>")), "{escaped}");
        assert!(html.contains(&format!(r##"<a href="#row-{t}">"##)));
    }
    // plan.csv: the last two columns, by image.
    let csv = plan.to_csv();
    let mut rdr = csv::Reader::from_reader(&csv[..]);
    let header: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(&header[header.len() - 2..], ["priority", "reason"]);
    for (t, rec) in rdr.records().enumerate() {
        let rec = rec.unwrap();
        let im = &plan.images[t];
        assert_eq!(rec[header.len() - 2], im.priority.map_or(String::new(), |p| p.to_string()));
        assert_eq!(rec[header.len() - 1], im.reason.clone().unwrap_or_default());
    }
}

/// A cost budget with a required image: it is sent first, the cumulative cost is recorded,
/// and there are no optima; the report draws the curve against the cost.
#[test]
fn cost_budgets_and_required_images() {
    let sizes: Vec<u64> = (0..30).map(|t| 100 + 37 * (t % 5)).collect();
    let budget = Budget::Cost { costs: sizes.clone(), budget: 800 };
    let must = Constraints { must: vec![3], must_not: vec![14] };
    let plan = plan_of(budget, Method::Optimal, must, vec![]);
    assert_send_order(&plan);
    assert_eq!(plan.images[3].priority, Some(1));
    let mut spent = 0;
    for (j, p) in plan.priority_curve.iter().enumerate() {
        if j > 0 {
            let t = plan.images.iter().position(|im| im.priority == Some(j)).unwrap();
            spent += sizes[t];
        }
        assert_eq!(p.cost, Some(spent));
        assert_eq!(p.optimal_er_bits, None);
    }
    let html = plan.render_report().unwrap();
    assert!(
        html.contains("bytes sent, in the send order")
            && html.contains("<th class=\"n\">bytes sent</th>")
    );
    assert_eq!(Plan::from_json(&plan.to_json(), "plan.json").unwrap(), plan);
}

/// Several traverse pieces and a method that builds no segment-cost table: the order comes from
/// the chain, and no reason speaks of a boundary across the join.
#[test]
fn pieces_and_the_chain_route() {
    let sites: Vec<String> =
        (0..30).map(|t| if t < 15 { "a".into() } else { "b".into() }).collect();
    let plan = plan_of(Budget::Count(5), Method::Periodic, Constraints::default(), sites);
    assert_send_order(&plan);
    assert!(plan.priority_curve.iter().all(|p| p.optimal_er_bits.is_none()));
    assert!((plan.priority_curve[5].er_bits - er_of(&plan, &[15])).abs() < 1e-9);
    for im in plan.images.iter().filter(|im| im.selected) {
        let r = im.reason.as_deref().unwrap();
        assert!(!r.contains("between images 14 and 15"), "{r}");
    }
}

/// A plan.json written without a send order reads, checks and draws (no send-order section,
/// no priority columns in plan.csv).
#[test]
fn older_plans_without_a_send_order_still_read() {
    let plan = plan_of(Budget::Count(4), Method::Optimal, Constraints::default(), vec![]);
    let mut v: serde_json::Value = serde_json::from_str(&plan.to_json()).unwrap();
    v.as_object_mut().unwrap().remove("priority_curve");
    for im in v["images"].as_array_mut().unwrap() {
        im.as_object_mut().unwrap().remove("priority");
        im.as_object_mut().unwrap().remove("reason");
    }
    let old = Plan::from_json(&serde_json::to_string_pretty(&v).unwrap(), "old.json").unwrap();
    assert!(old.priority_curve.is_empty());
    assert!(old.images.iter().all(|im| im.priority.is_none() && im.reason.is_none()));
    let html = old.render_report().unwrap();
    assert!(!html.contains(r#"id="priority""#) && !html.contains("send-order"));
    assert!(!String::from_utf8(old.to_csv()).unwrap().lines().next().unwrap().contains("priority"));
}

/// Broken send orders in plan.json are errors that name the field.
#[test]
fn corrupt_send_orders_are_errors() {
    let plan = plan_of(Budget::Count(6), Method::Optimal, Constraints::default(), vec![]);
    let json: serde_json::Value = serde_json::from_str(&plan.to_json()).unwrap();
    let first = plan.images.iter().position(|im| im.priority == Some(1)).unwrap();
    let second = plan.images.iter().position(|im| im.priority == Some(2)).unwrap();
    type Mutation = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(Mutation, &str)> = vec![
        (Box::new(move |v| v["images"][second]["priority"] = 1.into()), "priority"),
        (Box::new(|v| v["images"][0]["priority"] = 3.into()), "images[0].priority"),
        (Box::new(move |v| v["images"][first]["priority"] = 7.into()), "priority"),
        (Box::new(move |v| v["images"][first]["reason"] = serde_json::Value::Null), "reason"),
        (Box::new(move |v| v["images"][first]["reason"] = "two\nlines".into()), "reason"),
        (Box::new(|v| v["images"][0]["reason"] = "why".into()), "images[0].reason"),
        (Box::new(|v| v["priority_curve"][3]["er_bits"] = 100.0.into()), "priority_curve[3]"),
        (Box::new(|v| v["priority_curve"][6]["er_bits"] = 0.0.into()), "priority_curve[6]"),
        (Box::new(|v| v["priority_curve"][2]["images"] = 5.into()), "priority_curve[2].images"),
        (Box::new(|v| v["priority_curve"][2]["cost"] = 5.into()), "priority_curve[2].cost"),
        (Box::new(|v| v["priority_curve"][2]["optimal_er_bits"] = 99.0.into()), "optimal_er_bits"),
        (Box::new(|v| v["priority_curve"].as_array_mut().unwrap().truncate(6)), "priority_curve"),
    ];
    for (i, (mutate, field)) in cases.iter().enumerate() {
        let mut v = json.clone();
        mutate(&mut v);
        let err = Plan::from_json(&serde_json::to_string(&v).unwrap(), "plan.json").unwrap_err();
        assert!(err.to_string().contains(field), "case {i}: {err}");
    }
}

/// `from_images` is `classify_table` then `plan_classified`: the plan of classifications made
/// apart is the same plan, field for field; classifications that do not fit the manifest are
/// one error naming it.
#[test]
fn a_plan_of_classifications_made_apart_is_from_images() {
    use downlink_core::io::Table;
    use downlink_report::plan::{
        classify_table, from_images, plan_classified, ImagePlanInput, ImagePlanParams,
    };
    let dir = tempfile::tempdir().unwrap();
    for t in 0..8u32 {
        // Smooth images, then striped ones: two textures along the traverse.
        let img = image::GrayImage::from_fn(96, 96, |x, y| {
            let v = if t < 4 { 90 + (x + y) / 8 } else { 40 + 160 * ((x / 3 + t) % 2) };
            image::Luma([(v + y % 5) as u8])
        });
        img.save(dir.path().join(format!("img{t}.png"))).unwrap();
    }
    let clf = downlink_texture::defaults::classifier().unwrap();
    let hmm = downlink_texture::defaults::model().unwrap();
    let params = ImagePlanParams {
        budget: downlink_report::plan::BudgetSpec::Count(3),
        thumbnail: 16,
        ..ImagePlanParams::default()
    };
    let input = ImagePlanInput {
        classifier: &clf,
        hmm: &hmm,
        images: dir.path().to_path_buf(),
        table: Table::image_folder(dir.path()).unwrap(),
        map: None,
        inputs: vec![],
        params,
    };
    let whole = from_images(&input, &|_| {}).unwrap().plan;
    let c = classify_table(&clf, &hmm, dir.path(), input.table.clone(), "label", false, &|_| {})
        .unwrap();
    assert_eq!(c.features.len(), 8, "the built-in classifier has a novelty model");
    let apart = plan_classified(&input, c.clone()).unwrap().plan;
    assert_eq!(apart, whole);
    assert_eq!(apart.to_json(), whole.to_json());
    let mut short = c.clone();
    short.obs.pop();
    let e = plan_classified(&input, short).unwrap_err().to_string();
    assert!(e.contains("8 rows, 8 paths, 7 classifications"), "{e}");
    let mut wrong = c;
    wrong.probs[2].push(0.0);
    let e = plan_classified(&input, wrong).unwrap_err().to_string();
    assert!(e.contains("row 2: 4 probabilities for 3 classes"), "{e}");
}
