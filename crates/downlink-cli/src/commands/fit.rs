//! `downlink fit` (being written).
use anyhow::Result;
use clap::Args;

#[derive(Args, Debug)]
pub struct FitArgs {}

pub fn run(_a: FitArgs) -> Result<()> {
    anyhow::bail!("not yet")
}
