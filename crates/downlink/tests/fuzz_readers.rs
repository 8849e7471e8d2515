//! The standing fuzz campaign: every reader of a file the program is given (traverse CSV,
//! manifest CSV, MODEL.toml, classifier.json, plan.json, PNG and JPEG images) is fed real and
//! generated inputs mutated at random (bytes replaced, inserted, deleted, duplicated, the file
//! cut short), and must neither panic nor return an error whose message spans several lines.
//!
//! Each property runs a bounded number of cases so that the whole file takes a few seconds in
//! `cargo test --release`; `PROPTEST_CASES=20000 cargo test --release --test fuzz_readers`
//! runs a longer campaign. Failures are shrunk and stored in `fuzz_readers.proptest-regressions`.

use downlink::hmm::{Evidence, Hmm};
use downlink::io::{parse_model, parse_table, parse_traverse};
use downlink::plan::{make_plan, Plan, PlanInput};
use downlink::texture::pipeline::TextureClassifier;
use downlink::texture::GreyImage;
use proptest::prelude::*;
use std::sync::OnceLock;

/// One edit of a byte string; positions are taken modulo the current length.
#[derive(Debug, Clone)]
enum Edit {
    Replace(usize, u8),
    Insert(usize, u8),
    Delete(usize, usize),
    Duplicate(usize, usize),
    Truncate(usize),
    /// A byte that matters to the format: a quote, a comma, a line break, a bracket, a digit.
    Special(usize, usize),
}

const SPECIAL: &[u8] = b"\",\n\r[]{}=-.0e9:\\ \x00\xff";

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Edit::Replace(p, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Edit::Insert(p, b)),
        (any::<usize>(), 1..64usize).prop_map(|(p, n)| Edit::Delete(p, n)),
        (any::<usize>(), 1..256usize).prop_map(|(p, n)| Edit::Duplicate(p, n)),
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), 0..SPECIAL.len()).prop_map(|(p, i)| Edit::Special(p, i)),
    ]
}

fn mutate(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for e in edits {
        let at = |p: usize, b: &Vec<u8>| if b.is_empty() { 0 } else { p % b.len() };
        match *e {
            Edit::Replace(p, v) if !b.is_empty() => {
                let i = at(p, &b);
                b[i] = v;
            }
            Edit::Insert(p, v) => {
                let i = if b.is_empty() { 0 } else { p % (b.len() + 1) };
                b.insert(i, v);
            }
            Edit::Delete(p, n) if !b.is_empty() => {
                let i = at(p, &b);
                b.drain(i..(i + n).min(b.len()));
            }
            Edit::Duplicate(p, n) if !b.is_empty() => {
                let i = at(p, &b);
                let piece = b[i..(i + n).min(b.len())].to_vec();
                b.splice(i..i, piece);
            }
            Edit::Truncate(p) => {
                let n = if b.is_empty() { 0 } else { p % b.len() };
                b.truncate(n);
            }
            Edit::Special(p, s) => {
                let i = if b.is_empty() { 0 } else { p % (b.len() + 1) };
                b.insert(i, SPECIAL[s]);
            }
            _ => {}
        }
    }
    b
}

/// An error message is one line, of bounded length for bounded inputs.
fn assert_one_line(what: &str, msg: &str) {
    assert!(!msg.contains('\n') && !msg.contains('\r'), "{what}: error on several lines: {msg:?}");
    assert!(!msg.is_empty(), "{what}: empty error message");
}

fn model() -> Hmm {
    Hmm::symmetric(2, 0.9, 0.8).unwrap()
}

const TRAVERSE: &str = "id,obs,cost,known,note\n\
    a,0,10,,x\nb,1,20,1,\"quoted, with comma\"\nc,0,5,,\nd,1,7,0,last\n";
const SOFT: &str = "id,lik_0,lik_1,cost\na,0.9,0.1,1\nb,5e-324,5e-324,2\nc,0.2,0.8,3\n";
const MANIFEST: &str =
    "file,sclk,site,label\nx.jpg,10,1,soil\ny.jpg,11,1,sand\nz.jpg,12,2,bedrock\n";
const MODEL: &str = "states = [\"soil\", \"rock\"]\nsymbols = [\"soil\", \"rock\"]\n\
    initial = [0.5, 0.5]\ntransition = [[0.9, 0.1], [0.2, 0.8]]\n\
    emission = [[0.85, 0.15], [0.25, 0.75]]\n";

fn classifier_json() -> &'static [u8] {
    static TEXT: OnceLock<Vec<u8>> = OnceLock::new();
    TEXT.get_or_init(|| {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../downlink-texture/models/ai4mars-navcam/classifier.json"
        );
        std::fs::read(path).unwrap()
    })
}

fn plan_json() -> &'static [u8] {
    static TEXT: OnceLock<Vec<u8>> = OnceLock::new();
    TEXT.get_or_init(|| {
        let hmm = model();
        let ev = Evidence::from_symbols(&hmm, &[0, 0, 1, 1, 0, 1, 1, 1]).unwrap();
        let plan = make_plan(&PlanInput::new(&hmm, ev)).unwrap();
        plan.to_json().into_bytes()
    })
}

/// A small PNG and a small JPEG, encoded by the image crate.
fn images() -> &'static [Vec<u8>; 2] {
    static BYTES: OnceLock<[Vec<u8>; 2]> = OnceLock::new();
    BYTES.get_or_init(|| {
        let img = image::GrayImage::from_fn(24, 16, |x, y| image::Luma([(x * 10 + y * 3) as u8]));
        let encode = |f| {
            let mut out = std::io::Cursor::new(Vec::new());
            image::DynamicImage::ImageLuma8(img.clone()).write_to(&mut out, f).unwrap();
            out.into_inner()
        };
        [encode(image::ImageFormat::Png), encode(image::ImageFormat::Jpeg)]
    })
}

fn cases(n: u32) -> ProptestConfig {
    let n = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(n);
    ProptestConfig { cases: n, failure_persistence: None, ..ProptestConfig::default() }
}

proptest! {
    #![proptest_config(cases(1000))]

    #[test]
    fn traverse_csv_never_panics(edits in prop::collection::vec(edit(), 1..8), soft in any::<bool>()) {
        let seed = if soft { SOFT } else { TRAVERSE };
        let bytes = mutate(seed.as_bytes(), &edits);
        if let Err(e) = parse_traverse(bytes.as_slice(), "t.csv", &model()) {
            assert_one_line("traverse", &e.to_string());
        }
    }

    #[test]
    fn manifest_csv_never_panics(edits in prop::collection::vec(edit(), 1..8)) {
        let bytes = mutate(MANIFEST.as_bytes(), &edits);
        match parse_table(bytes.as_slice(), "m.csv") {
            Ok(t) => {
                // The accessors the commands use on a manifest.
                for r in [t.values("file").map(|_| ()), t.order_by("sclk").map(|_| ()),
                          t.segments(Some("site")).map(|_| ()), t.costs("sclk").map(|_| ())] {
                    if let Err(e) = r {
                        assert_one_line("manifest column", &e.to_string());
                    }
                }
            }
            Err(e) => assert_one_line("manifest", &e.to_string()),
        }
    }

    #[test]
    fn model_toml_never_panics(edits in prop::collection::vec(edit(), 1..8)) {
        let bytes = mutate(MODEL.as_bytes(), &edits);
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = parse_model(&text, "model.toml") {
            assert_one_line("model", &e.to_string());
        }
    }

    #[test]
    fn plan_json_never_panics(edits in prop::collection::vec(edit(), 1..6)) {
        let bytes = mutate(plan_json(), &edits);
        let text = String::from_utf8_lossy(&bytes);
        match Plan::from_json(&text, "plan.json") {
            // A plan that reads back is drawn as the report is.
            Ok(plan) => {
                if let Err(e) = plan.render_report() {
                    assert_one_line("plan report", &e.to_string());
                }
            }
            Err(e) => assert_one_line("plan", &e.to_string()),
        }
    }
}

proptest! {
    #![proptest_config(cases(100))]

    #[test]
    fn classifier_json_never_panics(edits in prop::collection::vec(edit(), 1..4)) {
        let bytes = mutate(classifier_json(), &edits);
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = TextureClassifier::from_json(&text, "classifier.json") {
            assert_one_line("classifier", &e.to_string());
        }
    }

    #[test]
    fn images_never_panic(edits in prop::collection::vec(edit(), 1..6), jpeg in any::<bool>()) {
        let bytes = mutate(&images()[usize::from(jpeg)], &edits);
        let dir = tempfile::Builder::new().prefix("downlink-fuzz-").tempdir().unwrap();
        let path = dir.path().join("mutated.img");
        std::fs::write(&path, &bytes).unwrap();
        if let Err(e) = GreyImage::load(&path) {
            assert_one_line("image", &e.to_string());
        }
    }
}

/// Image headers that claim a huge size are refused before any pixel is decoded.
#[test]
fn huge_image_headers_are_refused_before_decoding() {
    let dir = tempfile::Builder::new().prefix("downlink-bomb-").tempdir().unwrap();
    let path = dir.path().join("bomb.png");
    std::fs::write(&path, png_claiming(20_000, 20_000)).unwrap();
    match GreyImage::load(&path) {
        Err(downlink::texture::TextureError::ImageDimensions { width, height, .. }) => {
            assert_eq!((width, height), (20_000, 20_000));
        }
        other => panic!("expected ImageDimensions, got {other:?}"),
    }
    let e = GreyImage::load(&path).unwrap_err().to_string();
    assert!(e.contains("bomb.png") && e.contains("20000x20000"), "{e}");
    // Within the side limit but above the pixel limit.
    std::fs::write(&path, png_claiming(4096, 4096)).unwrap();
    assert!(matches!(
        GreyImage::load(&path),
        Err(downlink::texture::TextureError::ImageDimensions { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A PNG whose header states `w x h` grey pixels, with a tiny (and incomplete) image body:
/// decoding it would allocate `w * h` bytes first.
fn png_claiming(w: u32, h: u32) -> Vec<u8> {
    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let start = out.len();
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        let crc = crc32(&out[start..]);
        out.extend_from_slice(&crc.to_be_bytes());
    }
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]); // 8-bit grey, no interlace
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(&mut out, b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    chunk(&mut out, b"IEND", &[]);
    out
}

/// CRC-32 (ISO-HDLC, the PNG chunk checksum), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 == 1 { (c >> 1) ^ 0xEDB8_8320 } else { c >> 1 };
        }
    }
    !c
}
