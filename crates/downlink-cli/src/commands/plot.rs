//! `downlink plot`: redraw figures from the files a run wrote.

use crate::figures::{draw_simulation, draw_sweep, SimulationRecord};
use anyhow::{bail, Context, Result};
use clap::Args;
use downlink::sim::sweep::sweep_from_csv;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Redraw figures from a sweep.csv (heat maps) or a selection.json written by \
                   simulate (the traverse figure)")]
pub struct PlotArgs {
    /// sweep.csv or selection.json
    #[arg(value_name = "FILE")]
    pub input: PathBuf,
    /// Output folder (default: the input's folder)
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

pub fn run(a: PlotArgs) -> Result<()> {
    let name = a.input.display().to_string();
    let text = std::fs::read_to_string(&a.input).with_context(|| format!("{name}: cannot read"))?;
    let dir = a.out.clone().unwrap_or_else(|| {
        a.input.parent().map(|p| p.to_path_buf()).unwrap_or_else(|| PathBuf::from("."))
    });
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let written = match a.input.extension().and_then(|e| e.to_str()) {
        Some("csv") => draw_sweep(&sweep_from_csv(&text, &name)?, &dir)?,
        Some("json") => {
            let record: SimulationRecord = serde_json::from_str(&text).map_err(|e| {
                anyhow::anyhow!("{name}:{}: not a selection.json of simulate: {e}", e.line())
            })?;
            draw_simulation(&record, &dir)?
        }
        _ => bail!("{name}: expected a .csv (sweep) or .json (simulate) file"),
    };
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
