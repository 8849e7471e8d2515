//! `downlink plot`: redraw figures (and the report) from the files a run wrote.

use crate::figures::{draw_simulation, draw_sweep, pair, write_each, Files, SimulationRecord};
use crate::output::{create_dir, emit, shown, wrote, Output};
use anyhow::{bail, Result};
use clap::Args;
use downlink::plan::{Plan, PLAN_FORMAT};
use downlink::plot::{map_png, map_svg, traverse_png, traverse_svg};
use downlink::sim::sweep::sweep_from_csv;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(
    about = "Redraw figures from a sweep.csv (heat maps), a selection.json of simulate (the \
                   traverse figure) or a plan.json of run (report.html, the traverse figure and, \
                   with a map, map.svg and map.png)"
)]
pub struct PlotArgs {
    /// sweep.csv, selection.json or plan.json
    #[arg(value_name = "FILE")]
    pub input: PathBuf,
    /// Output folder (default: the input's folder)
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the files written as JSON
    #[arg(long)]
    pub json: bool,
}

/// What `plot` prints.
#[derive(Serialize)]
struct Plotted {
    input: String,
    written: Vec<String>,
}

impl Output for Plotted {
    fn text(&self) -> String {
        wrote(&self.written)
    }
}

/// What a file holds, read and checked before anything is written.
enum Drawable {
    Sweep(Vec<downlink::sim::sweep::SweepRow>),
    Simulation(Box<SimulationRecord>),
    Plan(Box<Plan>),
}

fn read(path: &Path) -> Result<Drawable> {
    let name = path.display().to_string();
    let text = downlink::io::read_text_file(path)?;
    match path.extension().and_then(|e| e.to_str()) {
        Some("csv") => Ok(Drawable::Sweep(sweep_from_csv(&text, &name)?)),
        Some("json") => {
            /// Only the format tag; every other field is skipped unparsed.
            #[derive(serde::Deserialize)]
            struct Tag {
                format: Option<String>,
            }
            // Not a JSON object with a format tag: reported below as not a selection.json.
            let tag = serde_json::from_str::<Tag>(&text).ok().and_then(|t| t.format);
            if tag.as_deref() == Some(PLAN_FORMAT) {
                return Ok(Drawable::Plan(Box::new(Plan::from_json(&text, &name)?)));
            }
            let record = serde_json::from_str(&text).map_err(|e| {
                anyhow::anyhow!(
                    "{name}:{}: neither a plan.json of run nor a selection.json of simulate: {e}",
                    e.line()
                )
            })?;
            Ok(Drawable::Simulation(Box::new(record)))
        }
        _ => bail!("{name}: expected a .csv (sweep) or .json (simulate, run) file"),
    }
}

/// report.html and the traverse figure of a plan.
pub fn draw_plan(plan: &Plan) -> Result<Files> {
    let html = plan.render_report()?;
    let fig = plan.traverse_figure()?;
    let mut files = vec![("report.html".to_owned(), html.into_bytes())];
    files.extend(pair("traverse", traverse_svg(&fig)?, traverse_png(&fig)?));
    if let Some(chart) = plan.map_chart() {
        files.extend(pair("map", map_svg(&chart)?, map_png(&chart)?));
    }
    Ok(files)
}

pub fn run(a: PlotArgs) -> Result<()> {
    let drawable = read(&a.input)?;
    let dir = a.out.clone().unwrap_or_else(|| {
        a.input.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."))
    });
    create_dir(&dir)?;
    let files = match drawable {
        Drawable::Sweep(rows) => draw_sweep(&rows)?,
        Drawable::Simulation(record) => draw_simulation(&record)?,
        Drawable::Plan(plan) => draw_plan(&plan)?,
    };
    let written = write_each(&dir, &files)?;
    emit(&Plotted { input: a.input.display().to_string(), written: shown(&written) }, a.json)
}
