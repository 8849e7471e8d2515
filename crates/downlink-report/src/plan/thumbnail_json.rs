//! How a plan stores thumbnails: `{"mime", "width", "height", "base64"}`, checked on reading.

use crate::report::Thumbnail;
use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

#[derive(Serialize, Deserialize)]
struct Stored {
    mime: String,
    width: u32,
    height: u32,
    base64: String,
}

impl Serialize for Thumbnail {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        Stored {
            mime: self.mime.to_owned(),
            width: self.width,
            height: self.height,
            base64: crate::report::base64(&self.bytes),
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for Thumbnail {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = Stored::deserialize(d)?;
        let mime = match s.mime.as_str() {
            "image/jpeg" => "image/jpeg",
            "image/png" => "image/png",
            other => {
                return Err(D::Error::custom(format!(
                    "thumbnail mime: expected \"image/jpeg\" or \"image/png\", got {other:?}"
                )))
            }
        };
        if s.width == 0 || s.height == 0 {
            return Err(D::Error::custom(format!(
                "thumbnail: expected a size of at least 1x1 pixels, got {}x{}",
                s.width, s.height
            )));
        }
        let bytes = decode_base64(&s.base64).map_err(D::Error::custom)?;
        Ok(Thumbnail { mime, bytes, width: s.width, height: s.height })
    }
}

/// Standard base64 with `=` padding (RFC 4648 section 4), the inverse of
/// [`crate::report::base64`].
pub(crate) fn decode_base64(text: &str) -> Result<Vec<u8>, String> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let bytes = text.as_bytes();
    if bytes.len() % 4 != 0 {
        return Err(format!("thumbnail base64: length {} is not a multiple of 4", bytes.len()));
    }
    let mut out = Vec::with_capacity(bytes.len() / 4 * 3);
    for (i, chunk) in bytes.chunks(4).enumerate() {
        let last = i + 1 == bytes.len() / 4;
        let pad = chunk.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 || (pad > 0 && !last) {
            return Err("thumbnail base64: misplaced '=' padding".into());
        }
        let mut n = 0u32;
        for &c in &chunk[..4 - pad] {
            let v = value(c).ok_or_else(|| {
                format!("thumbnail base64: {:?} is not a base64 character", char::from(c))
            })?;
            n = (n << 6) | v;
        }
        n <<= 6 * pad as u32;
        let three = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&three[..3 - pad]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::decode_base64;
    use crate::report::base64;

    #[test]
    fn decoding_inverts_encoding_and_rejects_garbage() {
        // The encoder is checked against the RFC 4648 vectors in report::thumb; every length
        // class (0, 1 and 2 padding characters) and every byte value round-trips here.
        let bytes: Vec<u8> = (0..=255u8).collect();
        for n in 0..=bytes.len() {
            assert_eq!(decode_base64(&base64(&bytes[..n])).unwrap(), &bytes[..n], "{n} bytes");
        }
        assert_eq!(decode_base64("Zm9vYmE=").unwrap(), b"fooba"); // RFC 4648 section 10
        for bad in ["Zg=", "Z===", "Zg==Zm9v", "Zm9*", "é123"] {
            assert!(decode_base64(bad).is_err(), "{bad:?}");
        }
    }
}
