//! A CSV table with a header row, every data row at its real file line. The traverse, the
//! training manifests and every other CSV input are read through this, so they all report
//! errors the same way.

use super::IoError;
use std::io::Read;
use std::ops::Range;
use std::path::Path;

/// A CSV file: header, rows of trimmed fields, and the 1-based file line of each row. A quoted
/// field keeps its spaces (`" name.png"`).
///
/// Whitespace-only lines are skipped anywhere, a UTF-8 byte-order mark is dropped, and every
/// row must have as many fields as the header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Table {
    /// The file name used in error messages.
    pub file: String,
    /// 1-based line of the header row.
    pub header_line: usize,
    /// Column names (trimmed).
    pub header: Vec<String>,
    /// 1-based line of each data row.
    pub lines: Vec<usize>,
    /// Fields of each data row (trimmed).
    pub records: Vec<Vec<String>>,
}

impl Table {
    /// Index of a column by name.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// Index of a column that must be present, or an error at the header line naming it.
    pub fn require(&self, name: &str) -> Result<usize, IoError> {
        self.column(name).ok_or_else(|| {
            IoError::parse(
                &self.file,
                Some(self.header_line),
                Some(name),
                format!(
                    "missing column; the header has {}",
                    super::error::quoted_list(&self.header)
                ),
            )
        })
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// True when there are no data rows (never, for a parsed table).
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// An error at data row `i` (0-based) in column `field`.
    pub fn error_at(&self, i: usize, field: &str, message: impl Into<String>) -> IoError {
        IoError::parse(&self.file, self.lines.get(i).copied(), Some(field), message)
    }

    /// The values of column `name` for every row, in file order.
    pub fn values(&self, name: &str) -> Result<Vec<&str>, IoError> {
        let j = self.require(name)?;
        Ok(self.records.iter().map(|r| r[j].as_str()).collect())
    }

    /// The runs of equal consecutive values of column `name` (the segments of a manifest that
    /// spans several traverses), as row ranges with their value; without a column, one run over
    /// every row with an empty name.
    ///
    /// # Complexity
    /// `O(rows)`.
    pub fn segments(&self, name: Option<&str>) -> Result<Vec<(String, Range<usize>)>, IoError> {
        let Some(name) = name else {
            return Ok(vec![(String::new(), 0..self.len())]);
        };
        let values = self.values(name)?;
        Ok(runs(&values).into_iter().map(|r| (values[r.start].to_owned(), r)).collect())
    }

    /// The image files of the `file` column of `rows`, relative to `base`, each checked to be
    /// a file (an error names the manifest line).
    pub fn image_paths(
        &self,
        base: &std::path::Path,
        rows: &[usize],
    ) -> Result<Vec<std::path::PathBuf>, IoError> {
        let f = self.require("file")?;
        rows.iter()
            .map(|&i| {
                let rel = &self.records[i][f];
                if rel.is_empty() {
                    return Err(self.error_at(i, "file", "empty file name"));
                }
                let p = base.join(rel);
                if !p.is_file() {
                    return Err(self.error_at(
                        i,
                        "file",
                        format!("no such image: {}", p.display()),
                    ));
                }
                Ok(p)
            })
            .collect()
    }

    /// Column `name` as positive integers (image sizes for a cost budget), with an error at the
    /// first row that is not one.
    pub fn costs(&self, name: &str) -> Result<Vec<u64>, IoError> {
        let j = self.require(name)?;
        self.records
            .iter()
            .enumerate()
            .map(|(i, r)| {
                positive_integer(&r[j]).ok_or_else(|| {
                    self.error_at(i, name, format!("expected a positive integer, got {:?}", r[j]))
                })
            })
            .collect()
    }

    /// The rows sorted by the numeric column `name` (stable: equal values keep file order),
    /// e.g. a spacecraft clock, with an error at the first row that is not a finite number.
    pub fn order_by(&self, name: &str) -> Result<Vec<usize>, IoError> {
        let j = self.require(name)?;
        let mut keyed = Vec::with_capacity(self.len());
        for (i, r) in self.records.iter().enumerate() {
            let v: f64 = r[j].parse().ok().filter(|v: &f64| v.is_finite()).ok_or_else(|| {
                self.error_at(i, name, format!("expected a number to order by, got {:?}", r[j]))
            })?;
            keyed.push((v, i));
        }
        keyed.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        Ok(keyed.into_iter().map(|(_, i)| i).collect())
    }

    /// Column `name` as indices into `names` (e.g. the true labels as state indices), with an
    /// error at the first row whose value is not among them.
    pub fn indices_of(&self, name: &str, names: &[String]) -> Result<Vec<usize>, IoError> {
        let j = self.require(name)?;
        let index = name_index(names);
        self.records
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let v = &r[j];
                index.get(v.as_str()).copied().ok_or_else(|| {
                    self.error_at(
                        i,
                        name,
                        format!("{v:?} is not one of {}", super::error::quoted_list(names)),
                    )
                })
            })
            .collect()
    }
}

impl Table {
    /// As [`Table::indices_of`], with a value that is none of `names` read as `names.len()` (a
    /// label that is no state of the model: a foreign object, a class the model was built
    /// without). An empty cell stays an error.
    ///
    /// ```
    /// use downlink_core::io::parse_table;
    /// let t = parse_table("file,label\na,rock\nb,wheel\nc,sand\n".as_bytes(), "m.csv").unwrap();
    /// let names = ["rock".to_string(), "sand".to_string()];
    /// assert_eq!(t.indices_or_foreign("label", &names).unwrap(), [0, 2, 1]);
    /// let e = parse_table("file,label\na,\n".as_bytes(), "m.csv").unwrap();
    /// assert!(e.indices_or_foreign("label", &names).is_err());
    /// ```
    ///
    /// # Errors
    /// [`IoError`] for a missing column or an empty cell (file, line, column).
    pub fn indices_or_foreign(&self, name: &str, names: &[String]) -> Result<Vec<usize>, IoError> {
        let j = self.require(name)?;
        let index = name_index(names);
        self.records
            .iter()
            .enumerate()
            .map(|(i, r)| match r[j].as_str() {
                "" => Err(self.error_at(i, name, "empty; expected a label")),
                v => Ok(index.get(v).copied().unwrap_or(names.len())),
            })
            .collect()
    }

    /// As [`Table::indices_of`], with an empty cell read as `None` (an unlabelled row, e.g. an
    /// image too close to a mapped boundary to be labelled).
    ///
    /// ```
    /// use downlink_core::io::parse_table;
    /// let t = parse_table("file,label\na,rock\nb,\nc,sand\n".as_bytes(), "m.csv").unwrap();
    /// let names = ["rock".to_string(), "sand".to_string()];
    /// assert_eq!(t.optional_indices_of("label", &names).unwrap(), [Some(0), None, Some(1)]);
    /// ```
    ///
    /// # Errors
    /// As [`Table::indices_of`] for a missing column or a value that is not among `names`.
    pub fn optional_indices_of(
        &self,
        name: &str,
        names: &[String],
    ) -> Result<Vec<Option<usize>>, IoError> {
        let j = self.require(name)?;
        let index = name_index(names);
        self.records
            .iter()
            .enumerate()
            .map(|(i, r)| match r[j].as_str() {
                "" => Ok(None),
                v => index.get(v).copied().map(Some).ok_or_else(|| {
                    let list = super::error::quoted_list(names);
                    self.error_at(i, name, format!("{v:?} is not one of {list} (or empty)"))
                }),
            })
            .collect()
    }
}

/// The runs of consecutive `Some` entries of `codes`, as ranges: the labelled stretches
/// between unlabelled rows.
///
/// ```
/// use downlink_core::io::labelled_runs;
/// assert_eq!(labelled_runs(&[Some(0), Some(1), None, Some(1)]), vec![0..2, 3..4]);
/// assert!(labelled_runs::<u8>(&[None, None]).is_empty());
/// ```
pub fn labelled_runs<T>(codes: &[Option<T>]) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for i in 0..=codes.len() {
        match (codes.get(i).is_some_and(Option::is_some), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    out
}

/// Reads a CSV file into a [`Table`].
pub fn read_table(path: &Path) -> Result<Table, IoError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| IoError::io(file.clone(), "cannot open", e))?;
    parse_table(f, &file)
}

/// Parses CSV text into a [`Table`].
///
/// # Errors
/// An empty input, a header without data rows, duplicate column names, a row with a different
/// number of fields from the header, invalid UTF-8: each at its line.
///
/// ```
/// let t = downlink_core::io::parse_table("a,b\n1,2\n\n3,4\n".as_bytes(), "t.csv").unwrap();
/// assert_eq!(t.lines, vec![2, 4]);
/// let e = downlink_core::io::parse_table("a,b\n1,2\n3\n".as_bytes(), "t.csv").unwrap_err();
/// assert!(e.to_string().starts_with("t.csv:3: field 'b'"));
/// ```
pub fn parse_table<R: Read>(reader: R, file: &str) -> Result<Table, IoError> {
    let err = |line: Option<usize>, field: Option<&str>, message: String| {
        IoError::parse(file, line, field, message)
    };
    let input = super::read_text(reader, file)?;
    // A UTF-8 byte order mark is no part of the first column name.
    let input = input.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&input);
    let mut index = LineIndex { bytes: input, pos: 0, line: 1 };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::None)
        .from_reader(input);
    let mut rows = Vec::new();
    let mut record = csv::StringRecord::new();
    let mut last_start = 0u64;
    loop {
        match rdr.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {
                let start = record.position().map_or(0, csv::Position::byte);
                let fields = trimmed_fields(&record, &input[usize::try_from(start).unwrap_or(0)..]);
                // A whitespace-only line (e.g. a trailing one) is no record.
                if fields.len() == 1 && fields[0].is_empty() {
                    continue;
                }
                last_start = start;
                let line = record.position().map_or(rows.len() + 1, |p| index.line_at(p.byte()));
                rows.push((line, fields));
            }
            Err(e) => {
                let line = e.position().map(|p| index.line_at(p.byte()));
                return Err(csv_error(file, line, e));
            }
        }
    }
    let mut rows = rows.into_iter();
    let Some((header_line, header)) = rows.next() else {
        return Err(err(Some(1), None, "empty file: expected a header row, then data rows".into()));
    };
    let (lines, records): (Vec<usize>, Vec<Vec<String>>) = rows.unzip();
    if records.is_empty() {
        return Err(err(
            Some(header_line + 1),
            None,
            "no data rows: expected one row per item after the header".into(),
        ));
    }
    let hl = Some(header_line);
    // One hash lookup per column: a header of 200,000 columns is checked in milliseconds.
    let mut seen = std::collections::HashMap::with_capacity(header.len());
    for (j, name) in header.iter().enumerate() {
        if let Some(i) = seen.insert(name.as_str(), j) {
            return Err(err(
                hl,
                Some(name),
                format!("duplicate column name (columns {} and {})", i + 1, j + 1),
            ));
        }
    }
    // The csv crate reads an unterminated quote as a field running to the end of the file:
    // the last record then holds a line break, and an odd number of quotes from its start.
    let last = records.last().zip(lines.last()).unwrap_or((&header, &header_line));
    if let Some(j) = last.0.iter().position(|f| f.contains(['\n', '\r'])) {
        let from = usize::try_from(last_start).unwrap_or(0).min(input.len());
        if input[from..].iter().filter(|&&b| b == b'"').count() % 2 == 1 {
            return Err(err(
                Some(*last.1),
                header.get(j).map(String::as_str),
                "unterminated quote: a '\"' opens a value that runs to the end of the file".into(),
            ));
        }
    }
    for (rec, &line) in records.iter().zip(&lines) {
        if rec.len() != header.len() {
            let (n, m) = (header.len(), rec.len());
            let expected =
                format!("expected {n} fields as in the header (line {header_line}), got {m}");
            return Err(match header.get(m) {
                Some(missing) => {
                    err(Some(line), Some(missing), format!("{expected}: no value for this column"))
                }
                None => err(Some(line), None, expected),
            });
        }
    }
    Ok(Table { file: file.to_owned(), header_line, header, lines, records })
}

/// Finds the 1-based line at which a record starts.
///
/// The csv crate's record position is where the previous record ended, before any skipped empty
/// lines, so its line number is off after blank lines; this recomputes it from the bytes.
struct LineIndex<'a> {
    bytes: &'a [u8],
    /// A byte offset, and the 1-based line it lies on.
    pos: usize,
    line: usize,
}

impl LineIndex<'_> {
    /// The line of the first byte at or after `byte` that is not a line terminator.
    fn line_at(&mut self, byte: u64) -> usize {
        let n = self.bytes.len();
        let mut start = usize::try_from(byte).unwrap_or(n).min(n);
        while start < n && matches!(self.bytes[start], b'\n' | b'\r') {
            start += 1;
        }
        let newlines = |b: &[u8]| b.iter().filter(|&&c| c == b'\n').count();
        if start < self.pos {
            return 1 + newlines(&self.bytes[..start]);
        }
        self.line += newlines(&self.bytes[self.pos..start]);
        self.pos = start;
        self.line
    }
}

/// The fields of `record` with the whitespace around unquoted fields removed; a quoted field is
/// kept exactly as written between its quotes, so that a value with leading or trailing spaces
/// (a file name, say) can be given as `" name.png"`. `raw` is the input from the record's first
/// byte. `O(length of the record)`.
fn trimmed_fields(record: &csv::StringRecord, raw: &[u8]) -> Vec<String> {
    let quoted = quoted_fields(raw);
    record
        .iter()
        .enumerate()
        .map(|(j, f)| if quoted.get(j) == Some(&true) { f.to_owned() } else { f.trim().to_owned() })
        .collect()
}

/// Which fields of the CSV record starting at `raw[0]` open with a quote, up to the first line
/// break outside quotes.
fn quoted_fields(raw: &[u8]) -> Vec<bool> {
    let mut out = Vec::new();
    let mut i = 0;
    loop {
        let quoted = raw.get(i) == Some(&b'"');
        out.push(quoted);
        if quoted {
            i += 1;
            while i < raw.len() {
                if raw[i] == b'"' {
                    if raw.get(i + 1) == Some(&b'"') {
                        i += 2;
                        continue;
                    }
                    break;
                }
                i += 1;
            }
        }
        while i < raw.len() && !matches!(raw[i], b',' | b'\n' | b'\r') {
            i += 1;
        }
        if i >= raw.len() || raw[i] != b',' {
            return out;
        }
        i += 1;
    }
}

/// A CSV reading error at its line.
fn csv_error(file: &str, line: Option<usize>, e: csv::Error) -> IoError {
    match e.into_kind() {
        csv::ErrorKind::Io(source) => IoError::io(file, "cannot read", source),
        csv::ErrorKind::Utf8 { err, .. } => IoError::parse(
            file,
            line,
            None::<&str>,
            format!("invalid UTF-8 in field {}: expected text", err.field() + 1),
        ),
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => IoError::parse(
            file,
            line,
            None::<&str>,
            format!("expected {expected_len} fields as in the header, got {len}"),
        ),
        other => IoError::parse(file, line, None::<&str>, format!("unreadable CSV: {other:?}")),
    }
}

/// The maximal runs of equal consecutive values of `keys`, as index ranges covering
/// `0..keys.len()` in order.
///
/// ```
/// use downlink_core::io::runs;
/// assert_eq!(runs(&["a", "a", "b", "a"]), vec![0..2, 2..3, 3..4]);
/// assert!(runs::<u8>(&[]).is_empty());
/// ```
pub fn runs<K: PartialEq>(keys: &[K]) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=keys.len() {
        if i == keys.len() || keys[i] != keys[start] {
            out.push(start..i);
            start = i;
        }
    }
    out
}

/// A positive integer written in decimal (surrounding whitespace allowed), e.g. an image size.
pub(crate) fn positive_integer(text: &str) -> Option<u64> {
    text.trim().parse::<u64>().ok().filter(|&c| c > 0)
}

/// Whether a path names a PNG or JPEG file, by its extension (case-insensitive): the images
/// the texture pipeline reads.
pub fn is_image(path: &std::path::Path) -> bool {
    matches!(
        path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref(),
        Some("png" | "jpg" | "jpeg")
    )
}

impl Table {
    /// A one-column (`file`) table of every PNG or JPEG file in `folder`, in file-name order:
    /// the traverse order when names carry a running number or a clock count, as rover image
    /// names do.
    ///
    /// # Errors
    /// [`IoError::Io`] when the folder cannot be read; [`IoError::Parse`] when it holds no
    /// image, or an image whose name is not valid UTF-8 (named with its lossy form, never
    /// skipped).
    pub fn image_folder(folder: &std::path::Path) -> Result<Table, IoError> {
        let name = folder.display().to_string();
        let entries = std::fs::read_dir(folder)
            .map_err(|e| IoError::io(name.clone(), "cannot read the folder", e))?;
        let mut files = Vec::new();
        for entry in entries {
            let entry =
                entry.map_err(|e| IoError::io(name.clone(), "cannot read the folder", e))?;
            let path = entry.path();
            if !(path.is_file() && is_image(&path)) {
                continue;
            }
            match entry.file_name().into_string() {
                Ok(f) => files.push(f),
                Err(raw) => {
                    return Err(IoError::parse(
                        &name,
                        None,
                        Some("file"),
                        format!("{:?} is not a UTF-8 file name; rename it", raw.to_string_lossy()),
                    ))
                }
            }
        }
        files.sort();
        if files.is_empty() {
            return Err(IoError::parse(&name, None, None::<&str>, "no .png or .jpg images"));
        }
        Ok(Table {
            file: name,
            header_line: 1,
            header: vec!["file".into()],
            lines: (2..files.len() + 2).collect(),
            records: files.into_iter().map(|f| vec![f]).collect(),
        })
    }
}

/// Each name's first position: lookups in `O(1)` instead of a scan of the names, so that coding
/// `n` rows against `m` names is `O(n + m)`.
pub(crate) fn name_index(names: &[String]) -> std::collections::HashMap<&str, usize> {
    let mut index = std::collections::HashMap::with_capacity(names.len());
    for (i, n) in names.iter().enumerate() {
        index.entry(n.as_str()).or_insert(i);
    }
    index
}
