//! Reading a text input (CSV or TOML) with its size capped and binary data refused as soon as
//! it is seen, so that `/dev/zero` or a huge file given by mistake fails at once instead of
//! filling the memory.

use super::IoError;
use std::io::Read;

/// The largest text input read (1 GiB: a traverse of ten million rows).
pub const MAX_TEXT_BYTES: u64 = 1 << 30;

/// Bytes read at a time.
const CHUNK: usize = 1 << 16;

/// Reads all of `reader`: at most [`MAX_TEXT_BYTES`], in chunks, stopping at the first NUL byte
/// (no CSV or TOML text holds one; `/dev/zero` is nothing else).
///
/// # Errors
/// [`IoError::Parse`] for a NUL byte (naming its offset) or an input over the limit;
/// [`IoError::Io`] when reading fails.
///
/// ```
/// use downlink_core::io::read_text;
/// assert_eq!(read_text("a,b\n".as_bytes(), "t.csv").unwrap(), b"a,b\n");
/// let e = read_text(std::io::repeat(0).take(1 << 40), "/dev/zero").unwrap_err();
/// assert!(e.to_string().contains("NUL byte at byte 0"), "{e}");
/// # use std::io::Read;
/// ```
pub fn read_text<R: Read>(reader: R, file: &str) -> Result<Vec<u8>, IoError> {
    read_text_capped(reader, file, MAX_TEXT_BYTES)
}

/// Reads the text file at `path` with [`read_text`], as UTF-8.
///
/// # Errors
/// [`IoError::Io`] when it cannot be opened or read or is not UTF-8 (naming the byte);
/// [`IoError::Parse`] for binary data or a file over the limit.
pub fn read_text_file(path: &std::path::Path) -> Result<String, IoError> {
    let file = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| IoError::io(file.clone(), "cannot read", e))?;
    let bytes = read_text(f, &file)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let source = std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not valid UTF-8 (at byte {at})"),
        );
        IoError::io(file.clone(), "cannot read", source)
    })
}

/// [`read_text`] with another limit.
pub(crate) fn read_text_capped<R: Read>(
    reader: R,
    file: &str,
    limit: u64,
) -> Result<Vec<u8>, IoError> {
    let mut reader = reader.take(limit + 1);
    let mut out = Vec::new();
    let mut chunk = vec![0u8; CHUNK];
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(IoError::io(file, "cannot read", e)),
        };
        if let Some(i) = chunk[..n].iter().position(|&b| b == 0) {
            let at = out.len() + i;
            return Err(IoError::parse(
                file,
                None,
                None::<&str>,
                format!(
                    "binary data (a NUL byte at byte {at}): expected a text (CSV or TOML) file"
                ),
            ));
        }
        out.extend_from_slice(&chunk[..n]);
        if out.len() as u64 > limit {
            return Err(IoError::parse(
                file,
                None,
                None::<&str>,
                format!("larger than {limit} bytes, the most a text input may have"),
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limit_and_nul_bytes() {
        assert_eq!(read_text_capped("abc".as_bytes(), "f", 3).unwrap(), b"abc");
        let e = read_text_capped("abcd".as_bytes(), "f", 3).unwrap_err().to_string();
        assert!(e.contains("larger than 3 bytes"), "{e}");
        let mut long = vec![b'x'; 200_000];
        long[150_000] = 0;
        let e = read_text(long.as_slice(), "f").unwrap_err().to_string();
        assert!(e.contains("byte 150000"), "{e}");
    }
}
