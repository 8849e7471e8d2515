use super::{write_atomic, IoError};
use crate::eval::Envelope;
use crate::field::{number, sum_text};
use crate::hmm::{Hmm, HmmError, STOCHASTIC_TOLERANCE};
use crate::Matrix;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

/// The top-level keys of a model file, in the order [`model_to_toml`] writes them.
const KEYS: [&str; 5] = ["states", "symbols", "initial", "transition", "emission"];

type Names = Spanned<Vec<Spanned<String>>>;
type Table = Spanned<Vec<Spanned<Vec<Spanned<f64>>>>>;

/// The file as written, every value with its byte span.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModel {
    states: Option<Names>,
    symbols: Option<Names>,
    initial: Option<Spanned<Vec<Spanned<f64>>>>,
    transition: Option<Table>,
    emission: Option<Table>,
    envelope: Option<Spanned<RawEnvelope>>,
}

/// The `[envelope]` table: the out-of-fold classifications of the training traverses.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEnvelope {
    traverses: Vec<Vec<usize>>,
}

/// A model file's contents: the model and, when the file has one, the envelope of its training
/// data ([`Envelope`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFile {
    /// The model.
    pub hmm: Hmm,
    /// The `[envelope]` table, if any.
    pub envelope: Option<Envelope>,
}

/// Reads a model file with its envelope (format: see [`parse_model_file`]).
///
/// # Errors
/// As [`read_model`].
pub fn read_model_file(path: &Path) -> Result<ModelFile, IoError> {
    let file = path.display().to_string();
    let text = super::read_text_file(path)?;
    parse_model_file(&text, &file)
}

/// [`parse_model`], with the optional table of the training envelope after the model's keys:
///
/// ```toml
/// [envelope]
/// traverses = [[0, 0, 1, 1], [1, 1, 0]]   # symbol indices, one list per training traverse
/// ```
///
/// ```
/// use downlink_core::io::parse_model_file;
/// let text = "states = [\"a\", \"b\"]\nsymbols = [\"a\", \"b\"]\ninitial = [0.5, 0.5]\n\
///             transition = [[0.9, 0.1], [0.1, 0.9]]\nemission = [[0.8, 0.2], [0.2, 0.8]]\n\
///             [envelope]\ntraverses = [[0, 0, 1], [1, 2]]\n";
/// let e = parse_model_file(text, "m.toml").unwrap_err();
/// assert_eq!(
///     e.to_string(),
///     "m.toml:6: field 'envelope': expected symbol indices below 2, got 2 in traverse 1"
/// );
/// let ok = parse_model_file(&text.replace("[1, 2]", "[1, 0]"), "m.toml").unwrap();
/// assert_eq!(ok.envelope.unwrap().traverses(), &[vec![0, 0, 1], vec![1, 0]]);
/// ```
///
/// # Errors
/// As [`parse_model`]; also an envelope without an emission matrix, with an empty traverse or a
/// symbol index the model does not have.
pub fn parse_model_file(text: &str, file: &str) -> Result<ModelFile, IoError> {
    let ctx = Ctx { text, file };
    let raw: RawModel = toml::from_str(text).map_err(|e| toml_error(&ctx, &e))?;
    let hmm = parse_raw(&ctx, &raw)?;
    let envelope = match &raw.envelope {
        None => None,
        Some(e) => {
            let m = hmm.emission().map_or(0, |b| b.cols());
            let env = Envelope::new(e.get_ref().traverses.clone(), m).map_err(|err| {
                let message = match err {
                    crate::eval::EvalError::Shape { expected, got, .. } => {
                        format!("expected {expected}, got {got}")
                    }
                    other => other.to_string(),
                };
                ctx.spanned(e, "envelope", message)
            })?;
            Some(env)
        }
    };
    Ok(ModelFile { hmm, envelope })
}

/// The `[envelope]` table of [`parse_model_file`], to append to [`model_to_toml`]'s text.
pub fn envelope_to_toml(envelope: &Envelope) -> String {
    let mut s = String::from(
        "\n# The out-of-fold classifications of the training traverses (symbol indices): the\n\
         # null of the model-fit check (--fit-check envelope).\n[envelope]\ntraverses = [\n",
    );
    for t in envelope.traverses() {
        let v: Vec<String> = t.iter().map(usize::to_string).collect();
        let _ = writeln!(s, "  [{}],", v.join(", "));
    }
    s.push_str("]\n");
    s
}

/// Turns byte spans into located errors.
#[derive(Clone, Copy)]
struct Ctx<'a> {
    text: &'a str,
    file: &'a str,
}

impl Ctx<'_> {
    /// 1-based line of a byte offset.
    fn line_of(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        1 + self.text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count()
    }

    fn at(&self, span: Option<Range<usize>>, field: Option<&str>, message: String) -> IoError {
        IoError::parse(self.file, span.map(|s| self.line_of(s.start)), field, message)
    }

    fn spanned<T>(&self, value: &Spanned<T>, field: &str, message: String) -> IoError {
        self.at(Some(value.span()), Some(field), message)
    }
}

/// Reads a model file (format: see [`parse_model`]).
///
/// # Errors
/// [`IoError::Io`] when the file cannot be read (or is not UTF-8), otherwise as
/// [`parse_model`], with the path as the file name.
pub fn read_model(path: &Path) -> Result<Hmm, IoError> {
    let file = path.display().to_string();
    let text = super::read_text_file(path)?;
    parse_model(&text, &file)
}

/// Parses and validates a model written in TOML:
///
/// ```toml
/// states = ["rock", "sand"]           # d state names, unique
/// symbols = ["R", "S"]                # m symbol names; optional, together with `emission`
/// initial = [0.5, 0.5]                # pi, d probabilities summing to 1
/// transition = [[0.9, 0.1],           # A, d rows (from) of d probabilities, each summing to 1
///               [0.2, 0.8]]
/// emission = [[0.8, 0.2],             # B, d rows (state) of m probabilities (symbol)
///             [0.3, 0.7]]
/// ```
///
/// `file` is only used in error messages.
///
/// # Errors
/// [`IoError::Parse`] with the 1-based line and the key at fault for TOML syntax errors, unknown
/// keys, missing keys, wrong types, wrong shapes, and everything [`Hmm::validate`] rejects (the
/// line is that of the offending row or entry).
///
/// ```
/// use downlink_core::io::parse_model;
/// let text = "states = [\"a\", \"b\"]\ninitial = [0.5, 0.5]\n\
///             transition = [\n  [0.9, 0.1],\n  [0.9, 0.05],\n]\n";
/// let err = parse_model(text, "model.toml").unwrap_err();
/// assert_eq!(
///     err.to_string(),
///     "model.toml:5: field 'transition': row 2 sums to 0.9500000000000001, expected 1 (within 1e-6)"
/// );
/// let text = text.replace("0.05", "0.1");
/// let hmm = parse_model(&text, "model.toml").unwrap();
/// approx::assert_abs_diff_eq!(hmm.transition().get(1, 0), 0.9, epsilon = 0.0);
/// assert!(hmm.emission().is_none());
/// ```
pub fn parse_model(text: &str, file: &str) -> Result<Hmm, IoError> {
    Ok(parse_model_file(text, file)?.hmm)
}

/// The model of a parsed file, checked.
fn parse_raw(ctx: &Ctx<'_>, raw: &RawModel) -> Result<Hmm, IoError> {
    let ctx = *ctx;
    let missing =
        |key: &str, what: &str| ctx.at(None, Some(key), format!("missing key, expected {what}"));
    let states = raw.states.as_ref().ok_or_else(|| missing("states", "a list of state names"))?;
    let initial = raw
        .initial
        .as_ref()
        .ok_or_else(|| missing("initial", "a list of probabilities, one per state"))?;
    let transition = raw.transition.as_ref().ok_or_else(|| {
        missing("transition", "a list of rows (from state) of probabilities (to state)")
    })?;
    let emission =
        match (&raw.symbols, &raw.emission) {
            (None, None) => None,
            (Some(s), Some(e)) => Some((s, e)),
            (Some(s), None) => return Err(ctx.spanned(
                s,
                "emission",
                "missing key: 'symbols' is given, so an emission matrix (one row per state, one \
                 column per symbol) is expected"
                    .into(),
            )),
            (None, Some(e)) => return Err(ctx.spanned(
                e,
                "symbols",
                "missing key: 'emission' is given, so a list of symbol names (one per emission \
                 column) is expected"
                    .into(),
            )),
        };

    let d = states.get_ref().len();
    if d < 2 {
        return Err(ctx.spanned(states, "states", format!("expected at least 2 states, got {d}")));
    }
    if initial.get_ref().len() != d {
        return Err(ctx.spanned(
            initial,
            "initial",
            format!("expected {d} entries (one per state), got {}", initial.get_ref().len()),
        ));
    }
    let a = table(&ctx, transition, "transition", d, d, "state")?;
    let b = match emission {
        None => None,
        Some((symbols, e)) => {
            let m = symbols.get_ref().len();
            if m == 0 {
                return Err(ctx.spanned(symbols, "symbols", "expected at least 1 symbol".into()));
            }
            Some((names(symbols), table(&ctx, e, "emission", d, m, "symbol")?))
        }
    };
    let pi: Vec<f64> = initial.get_ref().iter().map(|v| *v.get_ref()).collect();
    Hmm::new(names(states), pi, a, b).map_err(|e| locate(&ctx, raw, &e))
}

fn names(list: &Names) -> Vec<String> {
    list.get_ref().iter().map(|s| s.get_ref().clone()).collect()
}

/// Checks the shape of a `rows x cols` table and converts it.
fn table(
    ctx: &Ctx<'_>,
    t: &Table,
    key: &str,
    rows: usize,
    cols: usize,
    col_name: &str,
) -> Result<Matrix, IoError> {
    let got = t.get_ref().len();
    if got != rows {
        return Err(ctx.spanned(
            t,
            key,
            format!("expected {rows} rows (one per state), got {got}"),
        ));
    }
    let mut data = Vec::with_capacity(rows * cols);
    for (i, row) in t.get_ref().iter().enumerate() {
        let n = row.get_ref().len();
        if n != cols {
            return Err(ctx.spanned(
                row,
                key,
                format!("row {} has {n} entries, expected {cols} (one per {col_name})", i + 1),
            ));
        }
        data.extend(row.get_ref().iter().map(|v| *v.get_ref()));
    }
    Matrix::from_vec(rows, cols, data)
        .ok_or_else(|| ctx.spanned(t, key, format!("expected {rows} x {cols} entries")))
}

/// Places a validation error of [`Hmm::new`] at the offending key, row or entry.
fn locate(ctx: &Ctx<'_>, raw: &RawModel, e: &HmmError) -> IoError {
    let entry = |key: &str, row: usize, col: usize| -> Option<Range<usize>> {
        match key {
            "initial" => Some(raw.initial.as_ref()?.get_ref().get(col)?.span()),
            "transition" | "emission" => {
                let t = if key == "transition" { &raw.transition } else { &raw.emission };
                Some(t.as_ref()?.get_ref().get(row)?.get_ref().get(col)?.span())
            }
            _ => None,
        }
    };
    let row_span = |key: &str, row: usize| -> Option<Range<usize>> {
        match key {
            "initial" => Some(raw.initial.as_ref()?.span()),
            "transition" => Some(raw.transition.as_ref()?.get_ref().get(row)?.span()),
            "emission" => Some(raw.emission.as_ref()?.get_ref().get(row)?.span()),
            _ => None,
        }
    };
    let key_span = |key: &str| -> Option<Range<usize>> {
        match key {
            "states" => raw.states.as_ref().map(Spanned::span),
            "symbols" => raw.symbols.as_ref().map(Spanned::span),
            "initial" => raw.initial.as_ref().map(Spanned::span),
            "transition" => raw.transition.as_ref().map(Spanned::span),
            "emission" => raw.emission.as_ref().map(Spanned::span),
            _ => None,
        }
    };
    let expected = "expected a probability (a finite number >= 0)";
    match e {
        HmmError::BadProbability { matrix, row, col, value } => {
            let value = number(*value);
            let message = if *matrix == "initial" {
                format!("entry {}: {expected}, got {value}", col + 1)
            } else {
                format!("row {}, column {}: {expected}, got {value}", row + 1, col + 1)
            };
            ctx.at(entry(matrix, *row, *col), Some(matrix), message)
        }
        HmmError::RowNotStochastic { matrix, row, sum } => {
            let tail = format!("expected 1 (within {STOCHASTIC_TOLERANCE:e})");
            let sum = sum_text(*sum);
            let message = if *matrix == "initial" {
                format!("entries sum to {sum}, {tail}")
            } else {
                format!("row {} sums to {sum}, {tail}", row + 1)
            };
            ctx.at(row_span(matrix, *row), Some(matrix), message)
        }
        HmmError::DuplicateName { what, name } => {
            let (key, list) =
                if *what == "state" { ("states", &raw.states) } else { ("symbols", &raw.symbols) };
            let items = list.as_ref().map(|l| l.get_ref().as_slice()).unwrap_or_default();
            let first = items.iter().position(|s| s.get_ref() == name);
            let second = first.and_then(|f| {
                items.iter().skip(f + 1).position(|s| s.get_ref() == name).map(|p| (f, f + 1 + p))
            });
            match second {
                Some((f, s)) => ctx.at(
                    Some(items[s].span()),
                    Some(key),
                    format!(
                        "entry {}: duplicate {what} name {name:?} (also entry {}); names must be \
                         unique",
                        s + 1,
                        f + 1
                    ),
                ),
                None => ctx.at(key_span(key), Some(key), e.to_string()),
            }
        }
        HmmError::TooFewStates(n) => ctx.at(
            key_span("states"),
            Some("states"),
            format!("expected at least 2 states, got {n}"),
        ),
        HmmError::Shape { what, .. } => ctx.at(key_span(what), Some(what), e.to_string()),
        _ => ctx.at(None, None, e.to_string()),
    }
}

/// A TOML syntax or type error, at its line, naming the key when it can be found.
fn toml_error(ctx: &Ctx<'_>, e: &toml::de::Error) -> IoError {
    let message: String = e.message().trim().lines().map(str::trim).collect::<Vec<_>>().join("; ");
    let span = e.span();
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let name = rest.split('`').next().unwrap_or_default();
        return ctx.at(
            span,
            Some(name),
            format!("unknown key, expected one of: {}", KEYS.join(", ")),
        );
    }
    let field = span.as_ref().and_then(|s| field_at(ctx.text, s.start));
    ctx.at(span, field.as_deref(), message)
}

/// The top-level key whose value covers byte `offset`: exactly when the document parses as a
/// table, else the nearest `key =` line at or above `offset` whose key is a model key.
fn field_at(text: &str, offset: usize) -> Option<String> {
    if let Ok(map) = toml::from_str::<BTreeMap<Spanned<String>, Spanned<toml::Value>>>(text) {
        return map.iter().find_map(|(k, v)| {
            let covers = |s: Range<usize>| s.start <= offset && offset < s.end.max(s.start + 1);
            (covers(k.span()) || covers(v.span())).then(|| k.get_ref().clone())
        });
    }
    // Up to the end of the line holding `offset`.
    let from = offset.min(text.len());
    let end =
        text.as_bytes()[from..].iter().position(|&b| b == b'\n').map_or(text.len(), |i| from + i);
    let head = text.get(..end)?;
    head.lines().rev().find_map(|line| {
        let key = line.split('=').next()?.trim();
        (line.contains('=') && KEYS.contains(&key)).then(|| key.to_owned())
    })
}

/// Writes `hmm` as TOML in the format of [`parse_model`]: one row of a matrix per line, floats
/// in Rust's shortest round-trip notation, so that `parse_model(&model_to_toml(&m), ..) == m`
/// exactly.
///
/// ```
/// use downlink_core::hmm::Hmm;
/// use downlink_core::io::{model_to_toml, parse_model};
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let text = model_to_toml(&hmm);
/// assert!(text.contains("transition = [\n  [0.9, 0.09999999999999998],\n"));
/// assert_eq!(parse_model(&text, "model.toml").unwrap(), hmm);
/// ```
pub fn model_to_toml(hmm: &Hmm) -> String {
    model_to_toml_with_comment(hmm, "")
}

/// [`model_to_toml`] preceded by `comment` as `# ` lines (none when `comment` is empty).
///
/// ```
/// use downlink_core::hmm::Hmm;
/// use downlink_core::io::{model_to_toml_with_comment, parse_model};
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let text = model_to_toml_with_comment(&hmm, "fitted by Baum-Welch\nseed 7");
/// assert!(text.starts_with("# fitted by Baum-Welch\n# seed 7\nstates = [\"0\", \"1\"]\n"));
/// assert_eq!(parse_model(&text, "model.toml").unwrap(), hmm);
/// ```
pub fn model_to_toml_with_comment(hmm: &Hmm, comment: &str) -> String {
    let mut s = String::new();
    for line in comment.lines() {
        // Comments may not hold control characters other than tab; escape them.
        let mut escaped = String::with_capacity(line.len());
        for c in line.chars() {
            if c.is_control() && c != '\t' {
                escaped.extend(c.escape_debug());
            } else {
                escaped.push(c);
            }
        }
        let _ = writeln!(s, "# {escaped}");
    }
    let strings = |v: &[String]| v.iter().map(|n| toml_string(n)).collect::<Vec<_>>().join(", ");
    let floats = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
    let matrix = |s: &mut String, key: &str, m: &Matrix| {
        let _ = writeln!(s, "{key} = [");
        for i in 0..m.rows() {
            let _ = writeln!(s, "  [{}],", floats(m.row(i)));
        }
        s.push_str("]\n");
    };
    let _ = writeln!(s, "states = [{}]", strings(hmm.states()));
    if hmm.emission().is_some() {
        let _ = writeln!(s, "symbols = [{}]", strings(hmm.symbols()));
    }
    let _ = writeln!(s, "initial = [{}]", floats(hmm.initial()));
    matrix(&mut s, "transition", hmm.transition());
    if let Some(b) = hmm.emission() {
        matrix(&mut s, "emission", b);
    }
    s
}

/// A TOML basic string.
fn toml_string(v: &str) -> String {
    let mut s = String::with_capacity(v.len() + 2);
    s.push('"');
    for c in v.chars() {
        match c {
            '"' => s.push_str("\\\""),
            '\\' => s.push_str("\\\\"),
            '\n' => s.push_str("\\n"),
            '\t' => s.push_str("\\t"),
            '\r' => s.push_str("\\r"),
            c if c.is_control() => {
                let _ = write!(s, "\\u{:04X}", c as u32);
            }
            c => s.push(c),
        }
    }
    s.push('"');
    s
}

/// Writes `hmm` to `path` atomically (see [`write_atomic`]) in the format of [`model_to_toml`].
///
/// # Errors
/// [`IoError::Io`] when the file cannot be written.
pub fn write_model(path: &Path, hmm: &Hmm) -> Result<(), IoError> {
    write_atomic(path, model_to_toml(hmm).as_bytes())
}

/// [`write_model`] with a `# comment` header (see [`model_to_toml_with_comment`]).
///
/// # Errors
/// [`IoError::Io`] when the file cannot be written.
pub fn write_model_with_comment(path: &Path, hmm: &Hmm, comment: &str) -> Result<(), IoError> {
    write_atomic(path, model_to_toml_with_comment(hmm, comment).as_bytes())
}
