//! Escaping of text for XML (SVG) and HTML.

/// Escapes `&`, `<`, `>`, `"` and `'`, so that the text is safe in element content and in
/// double- or single-quoted attribute values of XML and HTML. `O(len)`.
///
/// ```
/// use downlink_report::chart::escape::xml;
/// assert_eq!(xml(r#"<a href="x">&'</a>"#), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;");
/// assert_eq!(xml("plain ünïcode"), "plain ünïcode");
/// ```
pub fn xml(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(ch),
        }
    }
    out
}

/// `s` with control characters (line breaks, tabs) replaced by spaces: text drawn on one line
/// (a title, a label) has no glyph for them.
///
/// ```
/// assert_eq!(downlink_report::chart::escape::one_line("a\nb\tc"), "a b c");
/// ```
pub fn one_line(s: &str) -> String {
    s.chars().map(|c| if c.is_control() { ' ' } else { c }).collect()
}
