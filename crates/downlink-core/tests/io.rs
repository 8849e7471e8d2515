//! Integration tests of `downlink_core::io`: model files, traverse files, atomic writes, and the
//! location (file, line, field) of every error.

use downlink_core::hmm::{forward_backward, Evidence, Hmm, HmmError};
use downlink_core::io::{
    locate_hmm_error, model_to_toml, model_to_toml_with_comment, parse_model, parse_traverse,
    read_model, read_traverse, write_atomic, write_model, write_model_with_comment, IoError,
};
use downlink_core::Matrix;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

// ---------------------------------------------------------------------------------------------
// Helpers

/// A fresh, empty directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("downlink-io-test-{}-{n}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    fn entries(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// Asserts that `err` is one line that starts with `file:line:` and names `field`.
#[track_caller]
fn assert_located(err: &IoError, file: &str, line: Option<usize>, field: Option<&str>) {
    let msg = err.to_string();
    assert!(!msg.contains('\n') && !msg.contains('\r'), "not one line: {msg:?}");
    let prefix = match line {
        Some(l) => format!("{file}:{l}: "),
        None => format!("{file}: "),
    };
    assert!(msg.starts_with(&prefix), "expected prefix {prefix:?} in {msg:?}");
    assert_eq!(err.file(), file, "{msg}");
    assert_eq!(err.line(), line, "{msg}");
    assert_eq!(err.field(), field, "{msg}");
    if let Some(f) = field {
        assert!(msg.contains(&format!("field '{f}': ")), "field {f:?} not named in {msg:?}");
    }
}

#[track_caller]
fn model_err(text: &str) -> IoError {
    match parse_model(text, "model.toml") {
        Ok(m) => panic!("expected an error, got {m:?}"),
        Err(e) => e,
    }
}

#[track_caller]
fn traverse_err(csv: &str, hmm: &Hmm) -> IoError {
    match parse_traverse(csv.as_bytes(), "traverse.csv", hmm) {
        Ok(t) => panic!("expected an error, got {t:?}"),
        Err(e) => e,
    }
}

fn sym() -> Hmm {
    Hmm::symmetric(2, 0.9, 0.8).unwrap()
}

/// States "rock", "sand"; symbols "R", "S", "U"; "rock" never shows "U".
fn rock_sand() -> Hmm {
    let a = Matrix::from_rows(&[[0.9, 0.1], [0.2, 0.8]]).unwrap();
    let b = Matrix::from_rows(&[[0.7, 0.3, 0.0], [0.2, 0.5, 0.3]]).unwrap();
    Hmm::new(names(&["rock", "sand"]), vec![0.6, 0.4], a, Some((names(&["R", "S", "U"]), b)))
        .unwrap()
}

const GOOD: &str = r#"# a two-state model
states = ["a", "b"]
symbols = ["x", "y"]
initial = [0.5, 0.5]
transition = [
  [0.9, 0.1],
  [0.2, 0.8],
]
emission = [
  [0.8, 0.2],
  [0.3, 0.7],
]
"#;

// ---------------------------------------------------------------------------------------------
// Model files: good input

#[test]
fn good_model_parses() {
    let hmm = parse_model(GOOD, "model.toml").unwrap();
    assert_eq!(hmm.states(), ["a", "b"]);
    assert_eq!(hmm.symbols(), ["x", "y"]);
    assert_eq!(hmm.transition().to_rows(), vec![vec![0.9, 0.1], vec![0.2, 0.8]]);
    assert_eq!(hmm.emission().unwrap().to_rows(), vec![vec![0.8, 0.2], vec![0.3, 0.7]]);
    assert_eq!(parse_model(&model_to_toml(&hmm), "m").unwrap(), hmm);
}

#[test]
fn integers_and_single_line_tables_are_accepted() {
    let text = "states = [\"a\", \"b\"]\ninitial = [1, 0]\ntransition = [[1, 0], [0.5, 0.5]]\n";
    let hmm = parse_model(text, "model.toml").unwrap();
    assert_eq!(hmm.initial(), [1.0, 0.0]);
    assert!(hmm.emission().is_none());
}

#[test]
fn models_round_trip_exactly() {
    let awkward = {
        // Names needing escapes, and floats whose shortest representation is long or tiny.
        let third = 1.0 / 3.0;
        let a = Matrix::from_rows(&[
            [third, third, 1.0 - 2.0 * third],
            [1e-300, 5e-324, 1.0 - 1e-300],
            [0.1, 0.2, 0.7],
        ])
        .unwrap();
        let b = Matrix::from_rows(&[[1.0], [1.0], [1.0]]).unwrap();
        Hmm::new(
            names(&["quote\"d", "back\\slash", "new\nline\ttab ünï"]),
            vec![0.1, 0.2, 0.7],
            a,
            Some((names(&["only"]), b)),
        )
        .unwrap()
    };
    let no_emission = Hmm::new(
        names(&["0", "1"]),
        vec![0.25, 0.75],
        Matrix::from_rows(&[[0.5, 0.5], [0.0, 1.0]]).unwrap(),
        None,
    )
    .unwrap();
    for hmm in [sym(), Hmm::symmetric(4, 0.7, 0.6).unwrap(), rock_sand(), awkward, no_emission] {
        let text = model_to_toml(&hmm);
        assert_eq!(parse_model(&text, "model.toml").unwrap(), hmm, "{text}");
        let text = model_to_toml_with_comment(&hmm, "line one\nline two\r\nbell \u{7} here");
        assert_eq!(parse_model(&text, "model.toml").unwrap(), hmm, "{text}");
    }
}

#[test]
fn write_and_read_model_file() {
    let dir = TempDir::new("model");
    let path = dir.path("model.toml");
    let hmm = rock_sand();
    write_model(&path, &hmm).unwrap();
    assert_eq!(read_model(&path).unwrap(), hmm);
    write_model_with_comment(&path, &sym(), "symmetric").unwrap();
    assert!(std::fs::read_to_string(&path).unwrap().starts_with("# symmetric\n"));
    assert_eq!(read_model(&path).unwrap(), sym());
    assert_eq!(dir.entries(), ["model.toml"]);
}

fn arb_stochastic_row(n: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0.0f64..1.0, n).prop_map(|mut v| {
        v[0] += 1e-3;
        let s: f64 = v.iter().sum();
        v.iter_mut().for_each(|x| *x /= s);
        v
    })
}

fn arb_hmm() -> impl Strategy<Value = Hmm> {
    (2usize..5, 1usize..5, any::<bool>()).prop_flat_map(|(d, m, with_b)| {
        (
            arb_stochastic_row(d),
            prop::collection::vec(arb_stochastic_row(d), d),
            prop::collection::vec(arb_stochastic_row(m), d),
        )
            .prop_map(move |(pi, a, b)| {
                let states = (0..d).map(|i| format!("s{i}")).collect();
                let emission = with_b.then(|| {
                    ((0..m).map(|i| format!("y{i}")).collect(), Matrix::from_rows(&b).unwrap())
                });
                Hmm::new(states, pi, Matrix::from_rows(&a).unwrap(), emission).unwrap()
            })
    })
}

proptest! {
    #[test]
    fn prop_model_round_trip(hmm in arb_hmm()) {
        let text = model_to_toml(&hmm);
        prop_assert_eq!(parse_model(&text, "model.toml").unwrap(), hmm);
    }
}

// ---------------------------------------------------------------------------------------------
// Model files: every error names the file, the line and the key

#[test]
fn transition_row_not_stochastic() {
    let text = GOOD.replace("[0.2, 0.8]", "[0.2, 0.75]");
    let e = model_err(&text);
    assert_located(&e, "model.toml", Some(7), Some("transition"));
    assert_eq!(
        e.to_string(),
        "model.toml:7: field 'transition': row 2 sums to 0.95, expected 1 (within 1e-6)"
    );
}

#[test]
fn emission_row_not_stochastic() {
    let e = model_err(&GOOD.replace("[0.8, 0.2]", "[0.8, 0.3]"));
    assert_located(&e, "model.toml", Some(10), Some("emission"));
    assert!(e.to_string().contains("row 1 sums to 1.1"), "{e}");
}

#[test]
fn initial_not_stochastic() {
    let e = model_err(&GOOD.replace("initial = [0.5, 0.5]", "initial = [0.5, 0.4]"));
    assert_located(&e, "model.toml", Some(4), Some("initial"));
    assert!(e.to_string().contains("sum to 0.9"), "{e}");
}

#[test]
fn negative_probability_at_its_line() {
    // The entry sits on its own line inside a multi-line row.
    let text = GOOD.replace("  [0.2, 0.8],", "  [1.2,\n   -0.2],");
    let e = model_err(&text);
    assert_located(&e, "model.toml", Some(8), Some("transition"));
    assert!(e.to_string().contains("row 2, column 2: expected a probability"), "{e}");
    assert!(e.to_string().contains("got -0.2"), "{e}");
}

#[test]
fn nan_probability() {
    let e = model_err(&GOOD.replace("[0.3, 0.7]", "[nan, 0.7]"));
    assert_located(&e, "model.toml", Some(11), Some("emission"));
    assert!(e.to_string().contains("got NaN"), "{e}");
}

#[test]
fn unknown_key() {
    let e = model_err(&format!("{GOOD}colour = \"red\"\n"));
    assert_located(&e, "model.toml", Some(13), Some("colour"));
    assert!(e.to_string().contains("unknown key, expected one of: states, symbols"), "{e}");
}

#[test]
fn unknown_table() {
    let e = model_err(&format!("{GOOD}\n[extra]\nx = 1\n"));
    assert_located(&e, "model.toml", Some(14), Some("extra"));
}

#[test]
fn toml_syntax_error() {
    let e = model_err(&GOOD.replace("[0.2, 0.8],", "[0.2 0.8],"));
    assert_located(&e, "model.toml", Some(7), Some("transition"));
}

#[test]
fn unterminated_string() {
    let e = model_err("states = [\"a\", \"b]\ninitial = [0.5, 0.5]\n");
    assert_located(&e, "model.toml", Some(1), Some("states"));
}

#[test]
fn duplicate_key() {
    let e = model_err(&format!("{GOOD}states = [\"c\", \"d\"]\n"));
    assert_located(&e, "model.toml", Some(13), Some("states"));
}

#[test]
fn wrong_type() {
    let e = model_err(&GOOD.replace("initial = [0.5, 0.5]", "initial = [\"half\", 0.5]"));
    assert_located(&e, "model.toml", Some(4), Some("initial"));
    assert!(e.to_string().contains("invalid type"), "{e}");
    let e = model_err(&GOOD.replace("states = [\"a\", \"b\"]", "states = \"a, b\""));
    assert_located(&e, "model.toml", Some(2), Some("states"));
}

#[test]
fn missing_keys() {
    let e = model_err(&GOOD.replace("initial = [0.5, 0.5]\n", ""));
    assert_located(&e, "model.toml", None, Some("initial"));
    assert!(e.to_string().contains("missing key"), "{e}");
    let e = model_err("");
    assert_located(&e, "model.toml", None, Some("states"));
    let e = model_err(&GOOD.replace("transition = [\n  [0.9, 0.1],\n  [0.2, 0.8],\n]\n", ""));
    assert_located(&e, "model.toml", None, Some("transition"));
}

#[test]
fn symbols_and_emission_go_together() {
    let without_emission = GOOD.replace("emission = [\n  [0.8, 0.2],\n  [0.3, 0.7],\n]\n", "");
    let e = model_err(&without_emission);
    assert_located(&e, "model.toml", Some(3), Some("emission"));
    let e = model_err(&GOOD.replace("symbols = [\"x\", \"y\"]\n", ""));
    assert_located(&e, "model.toml", Some(8), Some("symbols"));
    let e = model_err(&GOOD.replace("symbols = [\"x\", \"y\"]", "symbols = []"));
    assert_located(&e, "model.toml", Some(3), Some("symbols"));
}

#[test]
fn duplicate_names_at_the_second_occurrence() {
    let e =
        model_err(&GOOD.replace("states = [\"a\", \"b\"]", "states = [\n  \"a\",\n  \"a\",\n]"));
    assert_located(&e, "model.toml", Some(4), Some("states"));
    assert!(e.to_string().contains("duplicate state name \"a\""), "{e}");
    let e = model_err(&GOOD.replace("symbols = [\"x\", \"y\"]", "symbols = [\"y\", \"y\"]"));
    assert_located(&e, "model.toml", Some(3), Some("symbols"));
}

#[test]
fn wrong_shapes() {
    let e = model_err(&GOOD.replace("states = [\"a\", \"b\"]", "states = [\"a\"]"));
    assert_located(&e, "model.toml", Some(2), Some("states"));
    assert!(e.to_string().contains("expected at least 2 states, got 1"), "{e}");

    let e = model_err(&GOOD.replace("initial = [0.5, 0.5]", "initial = [0.5, 0.25, 0.25]"));
    assert_located(&e, "model.toml", Some(4), Some("initial"));
    assert!(e.to_string().contains("expected 2 entries (one per state), got 3"), "{e}");

    let e = model_err(&GOOD.replace("  [0.2, 0.8],\n]", "  [0.2, 0.8],\n  [0.5, 0.5],\n]"));
    assert_located(&e, "model.toml", Some(5), Some("transition"));
    assert!(e.to_string().contains("expected 2 rows (one per state), got 3"), "{e}");

    let e = model_err(&GOOD.replace("[0.9, 0.1]", "[0.9, 0.05, 0.05]"));
    assert_located(&e, "model.toml", Some(6), Some("transition"));
    assert!(e.to_string().contains("row 1 has 3 entries, expected 2 (one per state)"), "{e}");

    let e = model_err(&GOOD.replace("[0.3, 0.7]", "[1.0]"));
    assert_located(&e, "model.toml", Some(11), Some("emission"));
    assert!(e.to_string().contains("row 2 has 1 entries, expected 2 (one per symbol)"), "{e}");
}

#[test]
fn unreadable_model_file() {
    let dir = TempDir::new("missing-model");
    let path = dir.path("absent.toml");
    let e = read_model(&path).unwrap_err();
    assert!(matches!(e, IoError::Io { .. }));
    assert!(e.to_string().starts_with(&format!("{}: cannot read: ", path.display())), "{e}");
    assert!(!e.to_string().contains('\n'));
    // Not UTF-8.
    let path = dir.path("latin1.toml");
    std::fs::write(&path, b"states = [\"\xe9\"]\n").unwrap();
    assert!(matches!(read_model(&path).unwrap_err(), IoError::Io { .. }));
}

// ---------------------------------------------------------------------------------------------
// Traverse files: good input

#[test]
fn traverse_with_obs() {
    let hmm = sym();
    let tr = parse_traverse("obs\n0\n0\n1\n".as_bytes(), "traverse.csv", &hmm).unwrap();
    assert_eq!(tr.len(), 3);
    assert_eq!(tr.ids, ["0", "1", "2"]);
    assert_eq!(tr.obs, Some(vec![0, 0, 1]));
    assert_eq!(tr.costs, None);
    assert_eq!(tr.lines, [2, 3, 4]);
    assert_eq!(tr.evidence, Evidence::from_symbols(&hmm, &[0, 0, 1]).unwrap());
    assert_eq!(tr.evidence.known(), [None, None, None]);
}

#[test]
fn traverse_with_likelihoods() {
    let hmm = rock_sand();
    // Column order differs from the model's state order; an extra column is kept.
    let csv = "lik_sand,note,lik_rock\n0.25,first,0.75\n1,,0\n2e-3 , x , 0.5\n";
    let tr = parse_traverse(csv.as_bytes(), "traverse.csv", &hmm).unwrap();
    assert_eq!(tr.obs, None);
    let lik = Matrix::from_rows(&[[0.75, 0.25], [0.0, 1.0], [0.5, 2e-3]]).unwrap();
    assert_eq!(tr.evidence, Evidence::from_likelihoods(&hmm, lik).unwrap());
    assert_eq!(tr.records[2], ["2e-3", "x", "0.5"]);
    assert_eq!(tr.column("note"), Some(1));
}

#[test]
fn traverse_with_id_cost_known_and_extra_columns() {
    let hmm = rock_sand();
    let csv = " id , obs , cost , known , lat \n\
               img-001, R, 120, rock, 4.5\n\
               img-002, U, 80, , 4.6\n\
               img-003, S, 1, sand, 4.7\n\
               \n";
    let tr = parse_traverse(csv.as_bytes(), "traverse.csv", &hmm).unwrap();
    assert_eq!(tr.header, ["id", "obs", "cost", "known", "lat"]);
    assert_eq!(tr.ids, ["img-001", "img-002", "img-003"]);
    assert_eq!(tr.obs, Some(vec![0, 2, 1]));
    assert_eq!(tr.costs, Some(vec![120, 80, 1]));
    assert_eq!(tr.evidence.known(), [Some(0), None, Some(1)]);
    assert_eq!(tr.records[1], ["img-002", "U", "80", "", "4.6"]);
    // Known labels act as indicators on the evidence.
    approx::assert_abs_diff_eq!(tr.evidence.at(0, 1), 0.0, epsilon = 0.0);
    approx::assert_abs_diff_eq!(tr.evidence.at(0, 0), 0.7, epsilon = 0.0);
    // The posterior at a known image is certain.
    let post = downlink_core::hmm::posterior(&hmm, &tr.evidence).unwrap();
    approx::assert_abs_diff_eq!(post.marginals.get(2, 1), 1.0, epsilon = 1e-12);
}

#[test]
fn trailing_blank_lines_and_crlf() {
    let hmm = sym();
    for csv in ["obs\n1\n0\n\n", "obs\r\n1\r\n0\r\n", "obs\n1\n0\n   \n", "obs\n1\n0"] {
        let tr = parse_traverse(csv.as_bytes(), "t.csv", &hmm).unwrap();
        assert_eq!(tr.obs, Some(vec![1, 0]), "{csv:?}");
    }
}

#[test]
fn byte_order_mark_is_skipped() {
    let tr = parse_traverse("\u{feff}obs,id\n1,a\n".as_bytes(), "t.csv", &sym()).unwrap();
    assert_eq!(tr.header, ["obs", "id"]);
    assert_eq!(tr.lines, [2]);
}

#[test]
fn lines_follow_blank_lines_and_quoted_breaks() {
    let hmm = sym();
    let csv = "obs,note\n0,\"two\nlines\"\n\n1,x\nbad,y\n";
    let e = traverse_err(csv, &hmm);
    assert_located(&e, "traverse.csv", Some(6), Some("obs"));
    let tr = parse_traverse(&csv.as_bytes()[..csv.find("bad").unwrap()], "t.csv", &hmm).unwrap();
    assert_eq!(tr.lines, [2, 5]);
    assert_eq!(tr.records[0][1], "two\nlines");
}

#[test]
fn read_traverse_from_file() {
    let dir = TempDir::new("traverse");
    let path = dir.path("traverse.csv");
    std::fs::write(&path, "id,obs\na,1\nb,1\n").unwrap();
    let tr = read_traverse(&path, &sym()).unwrap();
    assert_eq!(tr.file, path.display().to_string());
    assert_eq!(tr.ids, ["a", "b"]);
    // Errors name the path.
    std::fs::write(&path, "id,obs\na,1\nb,7\n").unwrap();
    let e = read_traverse(&path, &sym()).unwrap_err();
    assert_located(&e, &path.display().to_string(), Some(3), Some("obs"));
    let e = read_traverse(&dir.path("absent.csv"), &sym()).unwrap_err();
    assert!(matches!(e, IoError::Io { .. }), "{e}");
    assert!(e.to_string().contains("absent.csv"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Traverse files: every error names the file, the line and the column

#[test]
fn ragged_rows() {
    let hmm = sym();
    let e = traverse_err("id,obs,cost\na,0,1\nb,1\nc,0,1\n", &hmm);
    assert_located(&e, "traverse.csv", Some(3), Some("cost"));
    assert!(
        e.to_string().contains(
            "expected 3 fields as in the header (line 1), got 2: no value for this column"
        ),
        "{e}"
    );
    let e = traverse_err("id,obs\na,0\nb,1\nc,0,extra\n", &hmm);
    assert_located(&e, "traverse.csv", Some(4), None);
    assert!(e.to_string().contains("got 3"), "{e}");
}

#[test]
fn empty_traverse() {
    let hmm = sym();
    let e = traverse_err("", &hmm);
    assert_located(&e, "traverse.csv", Some(1), None);
    assert!(e.to_string().contains("expected a header row"), "{e}");
    let e = traverse_err("id,obs\n", &hmm);
    assert_located(&e, "traverse.csv", Some(2), None);
    assert!(e.to_string().contains("no data rows"), "{e}");
    let e = traverse_err("id,obs\n\n  \n", &hmm);
    assert!(e.to_string().contains("no data rows"), "{e}");
}

#[test]
fn bad_costs() {
    let hmm = sym();
    for bad in ["2.5", "0", "-1", "", "abc", "99999999999999999999999"] {
        let csv = format!("obs,cost\n0,3\n1,1\n0,{bad}\n");
        let e = traverse_err(&csv, &hmm);
        assert_located(&e, "traverse.csv", Some(4), Some("cost"));
        assert_eq!(
            e.to_string(),
            format!("traverse.csv:4: field 'cost': expected a positive integer, got {bad:?}")
        );
    }
}

#[test]
fn unknown_symbol_lists_the_symbols() {
    let e = traverse_err("obs\nR\nS\nQ\n", &rock_sand());
    assert_eq!(
        e.to_string(),
        "traverse.csv:4: field 'obs': expected a symbol name of the model (\"R\", \"S\", \"U\"), \
         got \"Q\""
    );
    let e = traverse_err("obs\n\n0\n,\n", &sym());
    assert_located(&e, "traverse.csv", Some(4), None);
}

#[test]
fn bad_likelihoods() {
    let hmm = rock_sand();
    for bad in ["-0.1", "abc", "inf", "NaN", ""] {
        let csv = format!("lik_rock,lik_sand\n0.5,0.5\n0.1,{bad}\n");
        let e = traverse_err(&csv, &hmm);
        assert_located(&e, "traverse.csv", Some(3), Some("lik_sand"));
        assert!(e.to_string().contains("expected a likelihood (a finite number >= 0)"), "{e}");
    }
    let e = traverse_err("lik_rock,lik_sand\n0.5,0.5\n0,0.0\n", &hmm);
    assert_located(&e, "traverse.csv", Some(3), Some("lik_*"));
    assert!(e.to_string().contains("every likelihood is 0"), "{e}");
}

#[test]
fn evidence_columns() {
    let hmm = rock_sand();
    let e = traverse_err("lik_rock,x\n0.5,0.5\n", &hmm);
    assert_located(&e, "traverse.csv", Some(1), Some("lik_sand"));
    assert!(e.to_string().contains("missing column"), "{e}");
    let e = traverse_err("lik_rock,lik_sand,lik_mud\n0.5,0.5,1\n", &hmm);
    assert_located(&e, "traverse.csv", Some(1), Some("lik_mud"));
    assert!(e.to_string().contains("no state \"mud\" in the model"), "{e}");
    let e = traverse_err("id,cost\na,1\n", &hmm);
    assert_located(&e, "traverse.csv", Some(1), Some("obs"));
    assert!(e.to_string().contains("expected 'obs'"), "{e}");
    let e = traverse_err("obs,lik_rock,lik_sand\nR,0.5,0.5\n", &hmm);
    assert_located(&e, "traverse.csv", Some(1), Some("obs"));
    // A model without emission matrix needs likelihoods.
    let no_b = Hmm::new(
        names(&["a", "b"]),
        vec![0.5, 0.5],
        Matrix::from_rows(&[[0.5, 0.5], [0.5, 0.5]]).unwrap(),
        None,
    )
    .unwrap();
    let e = traverse_err("obs\nx\n", &no_b);
    assert_located(&e, "traverse.csv", Some(1), Some("obs"));
    assert!(e.to_string().contains("no emission matrix"), "{e}");
}

#[test]
fn duplicate_header() {
    let e = traverse_err("id,obs,id\na,0,b\n", &sym());
    assert_located(&e, "traverse.csv", Some(1), Some("id"));
    assert!(e.to_string().contains("duplicate column name (columns 1 and 3)"), "{e}");
}

#[test]
fn known_not_a_state() {
    let e = traverse_err("obs,known\nR,\nS,mud\n", &rock_sand());
    assert_eq!(
        e.to_string(),
        "traverse.csv:3: field 'known': expected a state name of the model (\"rock\", \"sand\") \
         or empty, got \"mud\""
    );
}

#[test]
fn known_label_contradicting_zero_likelihood() {
    // B(rock, U) = 0: a rock image cannot be classified "U".
    let e = traverse_err("id,obs,known\na,R,rock\nb,U,\nc,U,rock\n", &rock_sand());
    assert_eq!(
        e.to_string(),
        "traverse.csv:4: field 'known': impossible evidence: known label \"rock\" has \
         likelihood 0 for observation \"U\""
    );
    let e = traverse_err("lik_rock,lik_sand,known\n0.5,0.5,\n0,1,rock\n", &rock_sand());
    assert_located(&e, "traverse.csv", Some(3), Some("known"));
    assert!(e.to_string().contains("has likelihood 0 in column 'lik_rock'"), "{e}");
}

#[test]
fn invalid_utf8_is_located() {
    let bytes = b"id,obs\na,0\n\xff\xfe,1\n";
    let e = parse_traverse(&bytes[..], "traverse.csv", &sym()).unwrap_err();
    assert_located(&e, "traverse.csv", Some(3), None);
    assert!(e.to_string().contains("invalid UTF-8"), "{e}");
}

#[test]
fn values_with_line_breaks_stay_on_one_line() {
    let e = traverse_err("obs\n\"0\n1\"\n", &sym());
    assert_located(&e, "traverse.csv", Some(2), Some("obs"));
    assert!(e.to_string().contains("got \"0\\n1\""), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Inference errors placed at their row

/// States "a", "b"; "a" is absorbing and the chain starts in "a".
fn absorbing() -> Hmm {
    let a = Matrix::from_rows(&[[1.0, 0.0], [0.5, 0.5]]).unwrap();
    let b = Matrix::from_rows(&[[0.5, 0.5], [0.5, 0.5]]).unwrap();
    Hmm::new(names(&["a", "b"]), vec![1.0, 0.0], a, Some((names(&["x", "y"]), b))).unwrap()
}

#[test]
fn locate_impossible_evidence_from_forward_backward() {
    let hmm = absorbing();
    // Image 3 (line 5) is known to be "b", which the chain cannot reach.
    let csv = "id,obs,known\np,x,\nq,y,\nr,x,a\ns,x,b\nt,y,\n";
    let tr = parse_traverse(csv.as_bytes(), "traverse.csv", &hmm).unwrap();
    let err = forward_backward(&hmm, &tr.evidence).unwrap_err();
    assert_eq!(err, HmmError::ImpossibleEvidence { t: 3 });
    let e = locate_hmm_error(&tr, &err);
    assert_located(&e, "traverse.csv", Some(5), Some("known"));
    assert!(e.to_string().contains("impossible evidence"), "{e}");
    assert!(e.to_string().contains("id \"s\""), "{e}");

    // Soft evidence that rules out "a" at image 1 (line 3) without a known label.
    let csv = "lik_a,lik_b\n1,1\n0,1\n";
    let tr = parse_traverse(csv.as_bytes(), "soft.csv", &hmm).unwrap();
    let err = forward_backward(&hmm, &tr.evidence).unwrap_err();
    let e = locate_hmm_error(&tr, &err);
    assert_located(&e, "soft.csv", Some(3), Some("lik_*"));
}

#[test]
fn locate_uses_real_lines_and_other_errors() {
    let hmm = absorbing();
    let csv = "obs,known\nx,\n\n\ny,b\n";
    let tr = parse_traverse(csv.as_bytes(), "traverse.csv", &hmm).unwrap();
    let err = forward_backward(&hmm, &tr.evidence).unwrap_err();
    assert_located(&locate_hmm_error(&tr, &err), "traverse.csv", Some(5), Some("known"));
    let e = locate_hmm_error(&tr, &HmmError::UnknownSymbol { t: 0, symbol: 9, symbols: 2 });
    assert_located(&e, "traverse.csv", Some(2), Some("obs"));
    let e = locate_hmm_error(&tr, &HmmError::EmptySequence);
    assert_located(&e, "traverse.csv", None, None);
    let e = locate_hmm_error(&tr, &HmmError::ImpossibleEvidence { t: 99 });
    assert_located(&e, "traverse.csv", None, Some("obs"));
}

// ---------------------------------------------------------------------------------------------
// Atomic writes

#[test]
fn atomic_write_replaces_and_leaves_no_temp_files() {
    let dir = TempDir::new("atomic");
    let path = dir.path("out.csv");
    write_atomic(&path, b"old contents\n").unwrap();
    write_atomic(&path, b"new").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"new");
    write_atomic(&path, b"").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"");
    assert_eq!(dir.entries(), ["out.csv"]);
}

#[test]
fn atomic_write_errors_leave_nothing() {
    let dir = TempDir::new("atomic-err");
    // Missing directory.
    let path = dir.path("no/such/dir/out.csv");
    let e = write_atomic(&path, b"x").unwrap_err();
    assert!(matches!(e, IoError::Io { .. }));
    let prefix = format!("{}: cannot ", path.display());
    assert!(e.to_string().starts_with(&prefix), "{e}");
    // The target is a directory: the rename fails, and the temporary file is removed.
    std::fs::create_dir(dir.path("taken")).unwrap();
    std::fs::write(dir.path("taken/inner"), b"keep").unwrap();
    let e = write_atomic(&dir.path("taken"), b"x").unwrap_err();
    assert!(matches!(e, IoError::Io { .. }));
    assert_eq!(dir.entries(), ["taken"]);
    assert_eq!(std::fs::read(dir.path("taken/inner")).unwrap(), b"keep");
    // No file name.
    assert!(write_atomic(Path::new("/"), b"x").is_err());
}

#[test]
fn concurrent_atomic_writes_never_mix() {
    let dir = TempDir::new("atomic-race");
    let path = dir.path("out.bin");
    let contents: Vec<Vec<u8>> = (0..8u8).map(|i| vec![i; 64 * 1024]).collect();
    std::thread::scope(|s| {
        for c in &contents {
            let path = &path;
            s.spawn(move || {
                for _ in 0..5 {
                    write_atomic(path, c).unwrap();
                    let now = std::fs::read(path).unwrap();
                    assert!(contents_ok(&now), "mixed or partial contents");
                }
            });
        }
    });
    assert!(contents_ok(&std::fs::read(&path).unwrap()));
    assert_eq!(dir.entries(), ["out.bin"]);

    fn contents_ok(b: &[u8]) -> bool {
        b.len() == 64 * 1024 && b.iter().all(|x| *x == b[0])
    }
}

/// A set of files is replaced as a whole: other files stay, a failure leaves the old set, and
/// staging folders of dead processes are cleaned up.
#[test]
fn write_set_replaces_the_whole_set() {
    use downlink_core::io::write_set;
    let root = tempfile_dir("write-set");
    let out = root.join("out");
    write_set(&out, &[("a", b"1".as_slice()), ("b", b"1")]).unwrap();
    std::fs::write(out.join(".a.tmp-999999999-0"), "stale").unwrap();
    std::fs::write(out.join("keep"), "mine").unwrap();
    std::fs::create_dir(root.join(".out.staging-999999999-7")).unwrap(); // a killed run's
    write_set(&out, &[("a", b"2".as_slice()), ("b", b"2")]).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["a", "b", "keep"]);
    assert_eq!(std::fs::read(out.join("b")).unwrap(), b"2");
    let left: Vec<_> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, [std::ffi::OsString::from("out")], "staging folders left: {left:?}");
    // A file that cannot be written: an error, and the old set untouched.
    assert!(write_set(&out, &[("a", b"3".as_slice()), ("no/such/dir", b"3")]).is_err());
    assert_eq!(std::fs::read(out.join("a")).unwrap(), b"2");
    // A folder with a sub-folder falls back to file-by-file replacement, still correct.
    std::fs::create_dir(out.join("sub")).unwrap();
    write_set(&out, &[("a", b"4".as_slice()), ("b", b"4")]).unwrap();
    assert_eq!(std::fs::read(out.join("a")).unwrap(), b"4");
    assert!(out.join("sub").is_dir());
    std::fs::remove_dir_all(&root).unwrap();
}

/// A staged tree replaces a folder as a whole; a folder that is neither empty nor an earlier
/// output (no marker) is refused and left as it was, and so is a file.
#[test]
fn commit_folder_replaces_the_whole_tree() {
    use downlink_core::io::{commit_folder, stage_folder};
    let root = tempfile_dir("commit-folder");
    let out = root.join("plans");
    let write = |rel: &str, body: &str| {
        let st = stage_folder(&out).unwrap();
        std::fs::create_dir_all(st.join(rel).parent().unwrap()).unwrap();
        std::fs::write(st.join(rel), body).unwrap();
        std::fs::write(st.join("index.csv"), body).unwrap();
        (st.clone(), commit_folder(&st, &out, "index.csv"))
    };
    assert!(write("a/plan.json", "1").1.is_ok());
    assert_eq!(std::fs::read_to_string(out.join("a/plan.json")).unwrap(), "1");
    // The second tree has no `a`: nothing of the first is left.
    assert!(write("b/plan.json", "2").1.is_ok());
    assert!(!out.join("a").exists());
    assert_eq!(std::fs::read_to_string(out.join("b/plan.json")).unwrap(), "2");
    let left: Vec<_> = std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, [std::ffi::OsString::from("plans")], "staging folders left: {left:?}");
    // A folder of the user's (no index.csv): refused, untouched, and the staging removed.
    std::fs::remove_file(out.join("index.csv")).unwrap();
    let (st, got) = write("c/plan.json", "3");
    let e = got.unwrap_err().to_string();
    assert!(e.contains("plans") && e.contains("index.csv"), "{e}");
    assert!(out.join("b/plan.json").is_file() && !out.join("c").exists() && !st.exists());
    // A file in the place of the folder: refused.
    let file = root.join("file");
    std::fs::write(&file, "mine").unwrap();
    let st = stage_folder(&file).unwrap();
    let e = commit_folder(&st, &file, "index.csv").unwrap_err().to_string();
    assert!(e.contains("not a folder"), "{e}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    std::fs::remove_dir_all(&root).unwrap();
}

fn tempfile_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("downlink-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[cfg(unix)]
#[test]
fn write_atomic_never_replaces_a_fifo_or_folder() {
    let root = tempfile_dir("fifo");
    let fifo = root.join("pipe");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success(), "mkfifo (coreutils) failed");
    assert!(downlink_core::io::write_atomic(&fifo, b"x").is_err());
    assert!(!std::fs::symlink_metadata(&fifo).unwrap().is_file());
    std::fs::create_dir(root.join("d")).unwrap();
    let e = downlink_core::io::write_atomic(&root.join("d"), b"x").unwrap_err().to_string();
    assert!(e.contains("not a regular file"), "{e}");
    std::fs::remove_dir_all(&root).unwrap();
}

/// Writers of one output set take turns: however two writers interleave, the folder always
/// holds one writer's whole set, never a mix (checked after every write of either).
#[test]
fn concurrent_writers_of_one_set_take_turns() {
    let root = TempDir::new("concurrent-sets");
    let out = root.path("out");
    let writer = |tag: &'static str| {
        let out = out.clone();
        std::thread::spawn(move || {
            for i in 0..25 {
                let body = format!("{tag} {i}");
                downlink_core::io::write_set(
                    &out,
                    &[("a.txt", body.as_bytes()), ("b.txt", body.as_bytes())],
                )
                .unwrap();
                let _lock = downlink_core::io::lock_output(out.parent().unwrap()).unwrap();
                let a = std::fs::read_to_string(out.join("a.txt")).unwrap();
                let b = std::fs::read_to_string(out.join("b.txt")).unwrap();
                assert_eq!(a, b, "a mixed set");
            }
        })
    };
    let (x, y) = (writer("x"), writer("y"));
    x.join().unwrap();
    y.join().unwrap();
    let names: Vec<_> =
        std::fs::read_dir(root.path(".")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 1, "{names:?}"); // the set only: no staging folder, no lock file
}

/// Unquoted fields are trimmed; a quoted field keeps its spaces, so that a file name with a
/// leading space can be named in a manifest.
#[test]
fn quoted_fields_keep_their_spaces() {
    let csv = "file , label\n\" a.png\", soil\n  b.png  ,\"sand \"\n   \n\"c,\"\"d\"\" \",rock\n";
    let t = downlink_core::io::parse_table(csv.as_bytes(), "m.csv").unwrap();
    assert_eq!(t.header, ["file", "label"]);
    assert_eq!(t.records[0], [" a.png", "soil"]);
    assert_eq!(t.records[1], ["b.png", "sand "]);
    assert_eq!(t.records[2], ["c,\"d\" ", "rock"]);
    assert_eq!(t.lines, [2, 3, 5]);
}

/// A read-only output folder is refused with one line and left as it was, with no staging
/// folder beside it.
#[cfg(unix)]
#[test]
fn a_read_only_output_folder_is_left_alone() {
    use std::os::unix::fs::PermissionsExt;
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("sim");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("old.txt"), "old").unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o555)).unwrap();
    let e = downlink_core::io::write_set(&out, &[("new.txt", b"new")]).unwrap_err().to_string();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o755)).unwrap();
    assert!(e.contains("read-only") && e.contains("sim"), "{e}");
    let names: Vec<String> = std::fs::read_dir(root.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["sim"]);
    assert_eq!(std::fs::read_to_string(out.join("old.txt")).unwrap(), "old");
    assert!(!out.join("new.txt").exists());
}
