//! One module per subcommand.

pub mod bench;
pub mod demo;
pub mod evaluate;
pub mod fit;
pub mod plot;
pub mod posterior;
pub mod select;
pub mod simulate;
pub mod sweep;
pub mod texture;
