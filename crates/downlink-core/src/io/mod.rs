//! Input and output formats: the model file (TOML), the traverse file (CSV), and an atomic
//! writer for every output.
//!
//! * [`read_model`] / [`parse_model`] / [`write_model`] / [`model_to_toml`]: an [`Hmm`] as TOML
//!   (`states`, `symbols`, `initial`, `transition`, `emission`), written so that it reads back
//!   exactly.
//! * [`read_traverse`] / [`parse_traverse`]: one CSV row per image in traverse order, with a
//!   discrete classification (`obs`) or per-state likelihoods (`lik_<state>`), and optional
//!   `id`, `cost` and `known` columns, turned into [`Evidence`].
//! * [`locate_hmm_error`]: places an inference error about image `t` at its row of the traverse
//!   file.
//! * [`write_atomic`]: temporary file, `fsync`, rename; never a half-written output.
//! * [`write_set`]: several files of one run, committed together (a staging folder swapped in).
//! * [`fault`]: fault injection for the tests of both writers.
//! * [`read_text`]: every text input is read with its size capped ([`MAX_TEXT_BYTES`]) and
//!   refused at its first NUL byte.
//!
//! Every error is an [`IoError`] whose message is one line `file:line: field 'x': what was
//! expected`.
//!
//! [`Hmm`]: crate::hmm::Hmm
//! [`Evidence`]: crate::hmm::Evidence

mod atomic;
mod error;
pub mod fault;
mod model_file;
mod split;
mod table;
mod text;
mod traverse;

pub use atomic::{commit_folder, lock_output, stage_folder, write_atomic, write_set, OutputLock};
pub use error::{clip, clip_quoted, IoError, VALUE_MAX};
pub use error::{one_line, quoted_list};
pub use model_file::{
    envelope_to_toml, model_to_toml, model_to_toml_with_comment, parse_model, parse_model_file,
    read_model, read_model_file, write_model, write_model_with_comment, ModelFile,
};
pub use split::{split_table, DatasetSplit, SplitParams, SplitRule};
pub use table::{is_image, labelled_runs, parse_table, read_table, runs, Table};
pub use text::{read_text, read_text_file, MAX_TEXT_BYTES};
pub use traverse::{
    locate_hmm_error, parse_traverse, parse_traverse_with, read_traverse, read_traverse_with,
    Traverse, MISSING_TOKEN,
};
