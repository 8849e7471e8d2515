use std::fmt::Write as _;
use thiserror::Error;

/// Errors of reading and writing model and traverse files.
///
/// Every message is one line that names the file, the 1-based line when it is known, the field
/// (TOML key or CSV column) and what was expected:
///
/// ```text
/// model.toml:4: field 'transition': row 2 sums to 0.95, expected 1 (within 1e-6)
/// traverse.csv:7: field 'cost': expected a positive integer, got "2.5"
/// ```
///
/// Rows and columns named inside a message are 1-based, like line numbers. Line breaks in
/// values taken from the input are escaped, so the message never spans several lines.
///
/// ```
/// use downlink_core::io::IoError;
/// let e = IoError::parse("traverse.csv", Some(7), Some("cost"), "expected a positive integer");
/// assert_eq!(e.to_string(), "traverse.csv:7: field 'cost': expected a positive integer");
/// assert_eq!(e.line(), Some(7));
/// let e = IoError::parse("model.toml", None, None::<&str>, "empty file");
/// assert_eq!(e.to_string(), "model.toml: empty file");
/// let e = IoError::io("out.csv", "cannot write", std::io::ErrorKind::StorageFull.into());
/// assert_eq!(e.to_string(), "out.csv: cannot write: no storage space");
/// ```
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum IoError {
    /// The content of a file is malformed or inconsistent with the model.
    #[error("{}", format_parse(.file, *.line, .field.as_deref(), .message))]
    Parse {
        /// The file, as given by the caller.
        file: String,
        /// 1-based line, when known.
        line: Option<usize>,
        /// The TOML key or CSV column at fault, when known.
        field: Option<String>,
        /// What was wrong and what was expected.
        message: String,
    },
    /// The operating system failed to read or write a file.
    #[error("{}: {}: {}", one_line(.file), .action, one_line(&.source.to_string()))]
    Io {
        /// The file, as given by the caller.
        file: String,
        /// What failed, e.g. `cannot read`.
        action: &'static str,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl IoError {
    /// A [`IoError::Parse`] error.
    pub fn parse(
        file: impl Into<String>,
        line: Option<usize>,
        field: Option<impl Into<String>>,
        message: impl Into<String>,
    ) -> Self {
        IoError::Parse {
            file: file.into(),
            line,
            field: field.map(Into::into),
            message: message.into(),
        }
    }

    /// A [`IoError::Io`] error; `action` says what failed, e.g. `cannot read`.
    pub fn io(file: impl Into<String>, action: &'static str, source: std::io::Error) -> Self {
        IoError::Io { file: file.into(), action, source }
    }

    /// The file the error is about.
    pub fn file(&self) -> &str {
        match self {
            IoError::Parse { file, .. } | IoError::Io { file, .. } => file,
        }
    }

    /// The 1-based line, when known.
    pub fn line(&self) -> Option<usize> {
        match self {
            IoError::Parse { line, .. } => *line,
            IoError::Io { .. } => None,
        }
    }

    /// The TOML key or CSV column at fault, when known.
    pub fn field(&self) -> Option<&str> {
        match self {
            IoError::Parse { field, .. } => field.as_deref(),
            IoError::Io { .. } => None,
        }
    }
}

/// `file:line: field 'x': message`, omitting the missing parts, on one line.
fn format_parse(file: &str, line: Option<usize>, field: Option<&str>, message: &str) -> String {
    let mut s = one_line(file);
    if let Some(line) = line {
        let _ = write!(s, ":{line}");
    }
    s.push_str(": ");
    if let Some(field) = field {
        let _ = write!(s, "field '{}': ", one_line(&clip(field)));
    }
    s.push_str(&clip_quoted(&one_line(message)));
    s
}

/// `msg` with every double-quoted value longer than [`VALUE_MAX`] characters cut as [`clip`]
/// cuts it (backslash escapes inside the quotes are honoured), so that a 10 MB bad value in a
/// file gives an error line of about a hundred characters. Text outside quotes is kept.
///
/// ```
/// let msg = format!("got {:?}, expected a number", "9".repeat(5000));
/// let cut = downlink_core::io::clip_quoted(&msg);
/// assert!(cut.len() < 150, "{cut}");
/// assert!(cut.ends_with("(5000 characters), expected a number"));
/// assert_eq!(downlink_core::io::clip_quoted(r#"got "a\"b""#), r#"got "a\"b""#);
/// ```
pub fn clip_quoted(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len().min(4096));
    let mut rest = msg;
    while let Some(open) = rest.find('"') {
        out.push_str(&rest[..=open]);
        let inner = &rest[open + 1..];
        let mut escaped = false;
        let close = inner.char_indices().find_map(|(i, c)| {
            let end = c == '"' && !escaped;
            escaped = c == '\\' && !escaped;
            end.then_some(i)
        });
        let Some(close) = close else {
            out.push_str(inner);
            return out;
        };
        let value = &inner[..close];
        // A value cut already (VALUE_MAX characters and the ellipsis) is not cut again.
        match value.char_indices().nth(VALUE_MAX + 1).and(value.char_indices().nth(VALUE_MAX)) {
            Some((end, _)) => {
                let _ = write!(out, "{}…\" ({} characters)", &value[..end], value.chars().count());
            }
            None => {
                out.push_str(value);
                out.push('"');
            }
        }
        rest = &inner[close + 1..];
    }
    out.push_str(rest);
    out
}

/// Escapes line breaks and other control characters so that `s` prints on one line.
pub fn one_line(s: &str) -> String {
    if !s.chars().any(char::is_control) {
        return s.to_owned();
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if c.is_control() {
            out.extend(c.escape_debug());
        } else {
            out.push(c);
        }
    }
    out
}

/// A list of names for messages: `"a", "b", "c"`.
///
/// At most `LIST_MAX` names are shown, each cut to `VALUE_MAX` characters, so that a header
/// of 200,000 columns or a 10 MB name never makes a 10 MB message.
pub fn quoted_list(names: &[String]) -> String {
    let mut s = names
        .iter()
        .take(LIST_MAX)
        .map(|n| format!("{:?}", clip(n)))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > LIST_MAX {
        let _ = write!(s, " and {} more", names.len() - LIST_MAX);
    }
    s
}

/// Longest list shown in a message by [`quoted_list`].
pub(crate) const LIST_MAX: usize = 20;

/// Longest value quoted back in a message, in characters (see [`clip`]).
pub const VALUE_MAX: usize = 80;

/// `s` cut to its first [`VALUE_MAX`] characters, with `…` and the full length when cut: how a
/// value from a file is quoted back in an error message.
///
/// ```
/// let long = "x".repeat(10_000_000);
/// let shown = downlink_core::io::clip(&long);
/// assert!(shown.chars().count() < 120);
/// assert!(shown.ends_with("… (10000000 characters)"));
/// assert_eq!(downlink_core::io::clip("short"), "short");
/// ```
pub fn clip(s: &str) -> std::borrow::Cow<'_, str> {
    match s.char_indices().nth(VALUE_MAX) {
        None => std::borrow::Cow::Borrowed(s),
        Some((end, _)) => {
            std::borrow::Cow::Owned(format!("{}… ({} characters)", &s[..end], s.chars().count()))
        }
    }
}
