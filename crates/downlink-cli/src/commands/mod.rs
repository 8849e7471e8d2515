//! One module per subcommand.

pub mod bench;
pub mod demo;
pub mod evaluate;
pub mod fit;
pub mod posterior;
pub mod select;
