use super::error::quoted_list;
use super::table::{parse_table, Table};
use super::IoError;
use crate::hmm::{Evidence, Hmm, HmmError};
use crate::Matrix;
use std::io::Read;
use std::path::Path;

/// A traverse read from CSV: one row per image, in traverse order, turned into [`Evidence`].
///
/// The file has a header row and one data row per image. Columns (surrounding whitespace of
/// every field is trimmed; blank lines are skipped):
///
/// * `obs`: the onboard classification, a symbol name of the model; **or**
/// * `lik_<state>`: one column per model state holding the likelihood `e_t(state)`, a finite
///   number `>= 0`, not all zero in a row;
/// * `id` (optional): the image's name; by default the 0-based row index;
/// * `cost` (optional): a positive integer (e.g. bytes or transmission slots);
/// * `known` (optional): the true state name when it is already known, else empty;
/// * any other column is kept in [`Traverse::records`] and otherwise ignored.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Traverse {
    /// The file name used in error messages.
    pub file: String,
    /// Image names: the `id` column, or the 0-based row index as a string.
    pub ids: Vec<String>,
    /// Per-image evidence, with the `known` labels set.
    pub evidence: Evidence,
    /// Symbol indices of the `obs` column, when the evidence is discrete (a missing observation
    /// holds 0 and is listed in [`Traverse::missing`]).
    pub obs: Option<Vec<usize>>,
    /// Images whose `obs` is the missing-observation token (default [`MISSING_TOKEN`]): their
    /// evidence is uniform, so they say nothing about the state.
    pub missing: Vec<usize>,
    /// The `cost` column, when present.
    pub costs: Option<Vec<u64>>,
    /// Column names (trimmed), as in the file.
    pub header: Vec<String>,
    /// All fields of every data row (trimmed), to carry the other columns through.
    pub records: Vec<Vec<String>>,
    /// 1-based file line of each data row (`t + 2` unless the file has blank lines or quoted
    /// line breaks).
    pub lines: Vec<usize>,
}

impl Traverse {
    /// Number of images `T`.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Always false for a parsed traverse: an empty one is an error.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Index of a column by name.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The column `name` as positive integer costs (image sizes for a cost budget): the `cost`
    /// column or any other.
    ///
    /// # Errors
    /// [`IoError::Parse`] at the header for a missing column, or at the first row whose value is
    /// not a positive integer.
    pub fn costs_in(&self, name: &str) -> Result<Vec<u64>, IoError> {
        let j = self.column(name).ok_or_else(|| {
            IoError::parse(
                &self.file,
                Some(self.lines.first().map_or(1, |l| l.saturating_sub(1).max(1))),
                Some(name),
                format!(
                    "missing column; the header has {}",
                    super::error::quoted_list(&self.header)
                ),
            )
        })?;
        (0..self.len())
            .map(|t| {
                let v = &self.records[t][j];
                super::table::positive_integer(v).ok_or_else(|| {
                    IoError::parse(
                        &self.file,
                        Some(self.line(t)),
                        Some(name),
                        format!("expected a positive integer, got {v:?}"),
                    )
                })
            })
            .collect()
    }

    /// 1-based file line of image `t` (`t + 2` past the end).
    pub fn line(&self, t: usize) -> usize {
        self.lines.get(t).copied().unwrap_or(t + 2)
    }
}

/// Reads a traverse file (format: see [`Traverse`] and [`parse_traverse`]).
///
/// # Errors
/// [`IoError::Io`] when the file cannot be opened or read, otherwise as [`parse_traverse`],
/// with the path as the file name.
pub fn read_traverse(path: &Path, hmm: &Hmm) -> Result<Traverse, IoError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| IoError::io(file.clone(), "cannot open", e))?;
    parse_traverse(f, &file, hmm)
}

/// The `obs` value of a missing observation (an image that was taken but whose classification is
/// not evidence: a frame of rover hardware, a failed classification). An empty cell stays an
/// error: it is more often a mistake.
pub const MISSING_TOKEN: &str = "NA";

/// [`read_traverse`] with `missing_token` as the `obs` value of a missing observation.
///
/// # Errors
/// As [`read_traverse`].
pub fn read_traverse_with(
    path: &Path,
    hmm: &Hmm,
    missing_token: &str,
) -> Result<Traverse, IoError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| IoError::io(file.clone(), "cannot open", e))?;
    parse_traverse_with(f, &file, hmm, missing_token)
}

/// Parses a traverse CSV (see [`Traverse`]) against the states and symbols of `hmm`, with
/// [`MISSING_TOKEN`] as the `obs` value of a missing observation ([`parse_traverse_with`]).
///
/// # Errors
/// As [`parse_traverse_with`].
pub fn parse_traverse<R: Read>(reader: R, file: &str, hmm: &Hmm) -> Result<Traverse, IoError> {
    parse_traverse_with(reader, file, hmm, MISSING_TOKEN)
}

/// Parses a traverse CSV (see [`Traverse`]) against the states and symbols of `hmm`; an `obs`
/// equal to `missing_token` (not empty) is a missing observation (uniform evidence).
///
/// `file` is only used in error messages. The whole input is read into memory first (about
/// 20 bytes per image for a typical file), so that every line number is exact.
///
/// # Errors
/// [`IoError::Parse`] with the 1-based line and the column at fault for: an empty file or no
/// data rows; duplicate column names; neither `obs` nor `lik_<state>` columns, both, some
/// `lik_` column missing or naming no state, `obs` with a model without emission matrix; a row
/// with a different number of fields from the header; an `obs` that is no symbol of the model;
/// a likelihood that is not a finite number `>= 0`, or a row of zero likelihoods; a `cost`
/// that is not a positive integer; a `known` that is no state name; and a `known` label whose
/// likelihood is zero at its row (impossible evidence). Invalid UTF-8 is reported at its line.
/// [`IoError::Io`] when reading fails.
///
/// ```
/// use downlink_core::hmm::Hmm;
/// use downlink_core::io::parse_traverse;
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let csv = "id,obs,cost,known\nimg_a,0,3,\nimg_b,1,1,1\n";
/// let tr = parse_traverse(csv.as_bytes(), "traverse.csv", &hmm).unwrap();
/// assert_eq!(tr.ids, ["img_a", "img_b"]);
/// assert_eq!(tr.obs, Some(vec![0, 1]));
/// assert_eq!(tr.costs, Some(vec![3, 1]));
/// assert_eq!(tr.evidence.known(), &[None, Some(1)]);
/// // e_0 = B(., "0") = (0.8, 0.2).
/// approx::assert_abs_diff_eq!(tr.evidence.at(0, 1), 0.2, epsilon = 1e-15);
///
/// let bad = "id,obs,cost\nimg_a,0,3\nimg_b,1,2.5\n";
/// let err = parse_traverse(bad.as_bytes(), "traverse.csv", &hmm).unwrap_err();
/// assert_eq!(
///     err.to_string(),
///     "traverse.csv:3: field 'cost': expected a positive integer, got \"2.5\""
/// );
/// // A missing observation: uniform evidence.
/// let tr = parse_traverse("obs\n0\nNA\n".as_bytes(), "traverse.csv", &hmm).unwrap();
/// assert_eq!(tr.missing, [1]);
/// approx::assert_abs_diff_eq!(tr.evidence.at(1, 0), tr.evidence.at(1, 1), epsilon = 0.0);
/// assert!(parse_traverse("obs,id\n0,a\n,b\n".as_bytes(), "traverse.csv", &hmm).is_err());
/// ```
pub fn parse_traverse_with<R: Read>(
    reader: R,
    file: &str,
    hmm: &Hmm,
    missing_token: &str,
) -> Result<Traverse, IoError> {
    let err = |line: Option<usize>, field: Option<&str>, message: String| {
        IoError::parse(file, line, field, message)
    };
    let table = parse_table(reader, file)?;
    let Table { header_line, header, lines, records, .. } = table;
    let hl = Some(header_line);
    let col = |name: &str| header.iter().position(|h| h == name);
    let states = hmm.states();
    let d = states.len();

    // Evidence columns.
    let obs_col = col("obs");
    let mut lik_cols = vec![None; d];
    let mut any_lik = false;
    for (j, name) in header.iter().enumerate() {
        if let Some(state) = name.strip_prefix("lik_") {
            any_lik = true;
            match hmm.state_index(state) {
                Some(x) => lik_cols[x] = Some(j),
                None => {
                    return Err(err(
                        hl,
                        Some(name),
                        format!(
                            "no state {state:?} in the model; expected one lik_<state> column \
                             per state ({})",
                            quoted_list(states)
                        ),
                    ))
                }
            }
        }
    }
    enum Source {
        Obs(usize),
        Lik(Vec<usize>),
    }
    let source =
        match (obs_col, any_lik) {
            (Some(_), true) => return Err(err(
                hl,
                Some("obs"),
                "both 'obs' and 'lik_<state>' columns are present; expected one form of evidence"
                    .into(),
            )),
            (Some(j), false) => {
                if hmm.emission().is_none() {
                    return Err(err(
                        hl,
                        Some("obs"),
                        "the model has no emission matrix, so 'obs' cannot be used; expected \
                     lik_<state> columns"
                            .into(),
                    ));
                }
                Source::Obs(j)
            }
            (None, true) => {
                let mut cols = Vec::with_capacity(d);
                for (x, c) in lik_cols.iter().enumerate() {
                    match c {
                        Some(j) => cols.push(*j),
                        None => {
                            return Err(err(
                                hl,
                                Some(&format!("lik_{}", states[x])),
                                format!(
                                "missing column: expected one lik_<state> column per state ({})",
                                quoted_list(states)
                            ),
                            ))
                        }
                    }
                }
                Source::Lik(cols)
            }
            (None, false) => {
                return Err(err(
                    hl,
                    Some("obs"),
                    format!(
                        "missing column: expected 'obs' (a symbol name per image) or one \
                     lik_<state> column per state ({})",
                        quoted_list(states)
                    ),
                ))
            }
        };
    let (id_col, cost_col, known_col) = (col("id"), col("cost"), col("known"));

    let t_len = records.len();
    let mut ids = Vec::with_capacity(t_len);
    let mut obs = Vec::new();
    let mut missing = Vec::new();
    let mut lik = Vec::new();
    let mut costs = Vec::new();
    let mut known = Vec::with_capacity(t_len);
    // Symbol names to indices once: O(T + m), not O(T m), for large alphabets.
    let symbol_of = super::table::name_index(hmm.symbols());
    for (t, (rec, &line)) in records.iter().zip(&lines).enumerate() {
        let at = Some(line);
        ids.push(id_col.map_or_else(|| t.to_string(), |j| rec[j].clone()));
        match &source {
            Source::Obs(j) if !missing_token.is_empty() && rec[*j] == missing_token => {
                missing.push(t);
                obs.push(0);
            }
            Source::Obs(j) => {
                let v = &rec[*j];
                let y = symbol_of.get(v.as_str()).copied().ok_or_else(|| {
                    err(
                        at,
                        Some("obs"),
                        format!(
                            "expected a symbol name of the model ({}), got {v:?}",
                            quoted_list(hmm.symbols())
                        ),
                    )
                })?;
                obs.push(y);
            }
            Source::Lik(cols) => {
                let start = lik.len();
                for &j in cols {
                    let v = &rec[j];
                    match v.parse::<f64>() {
                        Ok(p) if p.is_finite() && p >= 0.0 => lik.push(p),
                        _ => {
                            return Err(err(
                                at,
                                Some(&header[j]),
                                format!("expected a likelihood (a finite number >= 0), got {v:?}"),
                            ))
                        }
                    }
                }
                if lik[start..].iter().all(|p| *p == 0.0) {
                    return Err(err(
                        at,
                        Some("lik_*"),
                        "every likelihood is 0; expected at least one positive".into(),
                    ));
                }
            }
        }
        if let Some(j) = cost_col {
            let v = &rec[j];
            match v.parse::<u64>() {
                Ok(c) if c > 0 => costs.push(c),
                _ => {
                    return Err(err(
                        at,
                        Some("cost"),
                        format!("expected a positive integer, got {v:?}"),
                    ))
                }
            }
        }
        let k = match known_col.map(|j| rec[j].as_str()) {
            None | Some("") => None,
            Some(v) => Some(hmm.state_index(v).ok_or_else(|| {
                err(
                    at,
                    Some("known"),
                    format!(
                        "expected a state name of the model ({}) or empty, got {v:?}",
                        quoted_list(states)
                    ),
                )
            })?),
        };
        if let Some(x) = k {
            let (e, what) = match &source {
                Source::Obs(j) => {
                    // `Source::Obs` implies an emission matrix.
                    let e = if missing.last() == Some(&t) {
                        1.0
                    } else {
                        hmm.emission().map_or(1.0, |b| b.get(x, obs[t]))
                    };
                    (e, format!("for observation {:?}", rec[*j]))
                }
                Source::Lik(cols) => (lik[t * d + x], format!("in column '{}'", header[cols[x]])),
            };
            if e == 0.0 {
                return Err(err(
                    at,
                    Some("known"),
                    format!(
                        "impossible evidence: known label {:?} has likelihood 0 {what}",
                        states[x]
                    ),
                ));
            }
        }
        known.push(k);
    }

    let to_io = |e: HmmError| IoError::parse(file, None, None::<&str>, e.to_string());
    let mut evidence = match &source {
        Source::Obs(_) => Evidence::from_symbols(hmm, &obs),
        Source::Lik(_) => match Matrix::from_vec(t_len, d, lik) {
            Some(m) => Evidence::from_likelihoods(hmm, m),
            None => Err(HmmError::Shape {
                what: "likelihoods",
                expected: format!("{t_len} x {d}"),
                got: "a different size".into(),
            }),
        },
    }
    .map_err(to_io)?;
    for &t in &missing {
        evidence.set_missing(t).map_err(to_io)?;
    }
    for (t, k) in known.iter().enumerate() {
        if let Some(x) = k {
            evidence.set_known(t, *x).map_err(to_io)?;
        }
    }
    let obs = matches!(source, Source::Obs(_)).then_some(obs);
    let costs = cost_col.map(|_| costs);
    Ok(Traverse {
        file: file.to_owned(),
        ids,
        evidence,
        obs,
        missing,
        costs,
        header,
        records,
        lines,
    })
}

/// Places an inference error about image `t` (such as [`HmmError::ImpossibleEvidence`] from
/// [`crate::hmm::forward_backward`] on [`Traverse::evidence`]) at that image's line of the
/// traverse file. Errors without an image index keep their message, without a line.
///
/// ```
/// use downlink_core::hmm::{forward_backward, Evidence, Hmm, HmmError};
/// use downlink_core::io::parse_traverse;
/// use downlink_core::Matrix;
/// // A chain that can never leave state "a": knowing image 2 is "b" is impossible, although
/// // the classifier allows it locally.
/// let a = Matrix::from_rows(&[[1.0, 0.0], [0.5, 0.5]]).unwrap();
/// let b = Matrix::from_rows(&[[0.5, 0.5], [0.5, 0.5]]).unwrap();
/// let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
/// let hmm = Hmm::new(names(&["a", "b"]), vec![1.0, 0.0], a, Some((names(&["x", "y"]), b)))
///     .unwrap();
/// let csv = "obs,known\nx,\ny,\nx,b\n";
/// let tr = parse_traverse(csv.as_bytes(), "traverse.csv", &hmm).unwrap();
/// let e = forward_backward(&hmm, &tr.evidence).unwrap_err();
/// assert_eq!(e, HmmError::ImpossibleEvidence { t: 2 });
/// let located = downlink_core::io::locate_hmm_error(&tr, &e);
/// assert_eq!(located.line(), Some(4));
/// assert!(located.to_string().starts_with("traverse.csv:4: field 'known': impossible evidence"));
/// ```
pub fn locate_hmm_error(traverse: &Traverse, err: &HmmError) -> IoError {
    let evidence_field = if traverse.obs.is_some() { "obs" } else { "lik_*" };
    let (t, field) = match err {
        HmmError::ImpossibleEvidence { t } => {
            let known = traverse.evidence.known().get(*t).is_some_and(Option::is_some);
            (*t, if known { "known" } else { evidence_field })
        }
        HmmError::UnknownSymbol { t, .. } => (*t, "obs"),
        HmmError::UnknownState { t, .. } => (*t, "known"),
        HmmError::BadLikelihood { t } => (*t, "lik_*"),
        _ => return IoError::parse(&traverse.file, None, None::<&str>, err.to_string()),
    };
    if t >= traverse.len() {
        return IoError::parse(&traverse.file, None, Some(field), err.to_string());
    }
    let message = match err {
        HmmError::ImpossibleEvidence { .. } => format!(
            "impossible evidence: the evidence up to this row (image {t}, id {:?}) has \
             probability zero under the model",
            traverse.ids[t]
        ),
        _ => err.to_string(),
    };
    IoError::parse(&traverse.file, Some(traverse.line(t)), Some(field), message)
}
