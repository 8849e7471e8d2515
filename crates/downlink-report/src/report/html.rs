//! The page: style sheet and sections; the charts come from [`crate::chart`] and
//! [`super::bars`].

use super::bars;
use super::derive_view::View;
use super::map;
use super::priority;
use super::{ReportData, ReportError, ReportImage};
use crate::chart::escape::xml as esc;
use crate::chart::palette::{self, BEFORE, INK, MUTED, RETURNED, UNKNOWN};
use crate::chart::WIDTH;
use std::fmt::Write;

/// A fraction as a percentage with one decimal.
fn pct(v: f64) -> String {
    format!("{:.1}%", 100.0 * v)
}

/// The style sheet: system fonts only, one column of at most 1200 px.
fn css() -> String {
    format!(
        r#"
:root {{ --ink: {INK}; --muted: {MUTED}; --line: #d0d7de; --soft: #f6f8fa; --ret: {RETURNED};
  --font: system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, "Noto Sans",
    "Liberation Sans", "DejaVu Sans", sans-serif;
  --mono: ui-monospace, SFMono-Regular, Menlo, Consolas, "Liberation Mono", "DejaVu Sans Mono",
    monospace; color-scheme: light; }}
* {{ box-sizing: border-box; }}
body {{ margin: 0; background: #eef1f4; color: var(--ink); font: 15px/1.45 var(--font); }}
main {{ max-width: 1200px; margin: 0 auto; padding: 24px 20px 40px; }}
header {{ margin-bottom: 18px; }}
.kicker {{ color: var(--muted); font-size: 12px; letter-spacing: .08em; text-transform: uppercase; }}
h1 {{ font-size: 26px; margin: 2px 0 4px; line-height: 1.2; }}
.sub {{ color: var(--muted); margin: 0; }}
section {{ background: #fff; border: 1px solid var(--line); border-radius: 10px;
  padding: 16px 18px 18px; margin: 0 0 18px; }}
h2 {{ font-size: 17px; margin: 0 0 4px; }}
.note {{ color: var(--muted); font-size: 13px; margin: 0 0 10px; max-width: 80ch; }}
.cards {{ display: grid; grid-template-columns: repeat(auto-fit, minmax(140px, 1fr)); gap: 12px;
  background: none; border: 0; padding: 0; }}
.card {{ background: #fff; border: 1px solid var(--line); border-radius: 10px; padding: 12px 14px; }}
.card.key {{ border-left: 5px solid var(--ret); }}
.card .k {{ color: var(--muted); font-size: 12px; text-transform: uppercase; letter-spacing: .05em; }}
.card .v {{ font-size: 24px; font-weight: 650; line-height: 1.25; font-variant-numeric: tabular-nums; }}
.card .v small {{ font-size: 14px; font-weight: 500; color: var(--muted); }}
.card .d {{ color: var(--muted); font-size: 12.5px; }}
.legend {{ list-style: none; display: flex; flex-wrap: wrap; gap: 6px 18px; padding: 0;
  margin: 0 0 10px; font-size: 13px; }}
.legend li {{ display: flex; align-items: center; gap: 6px; }}
.sw {{ display: inline-block; width: 14px; height: 14px; border-radius: 3px; flex: none;
  vertical-align: -2px; }}
.sw.ret {{ background: #fff; border: 3px solid var(--ret); }}
.sw.tri {{ width: 0; height: 0; border-radius: 0; border-left: 7px solid transparent;
  border-right: 7px solid transparent; border-top: 12px solid var(--ret); }}
.strip {{ display: grid; grid-template-columns: repeat(auto-fill, minmax(76px, 1fr)); gap: 10px 8px;
  max-height: 600px; overflow-y: auto; padding: 8px; background: var(--soft);
  border: 1px solid var(--line); border-radius: 8px; }}
.tile {{ position: relative; display: block; border: 3px solid var(--c); border-radius: 5px;
  background: #fff; color: inherit; text-decoration: none; }}
.tile img, .tile .ph {{ display: block; width: 100%; height: auto; aspect-ratio: 1 / 1; object-fit: cover;
  border-radius: 2px 2px 0 0; }}
.ph {{ background: repeating-linear-gradient(45deg, #d8dde2 0 6px, #e6eaee 6px 12px); }}
.tile .cap {{ display: flex; align-items: center; gap: 3px; padding: 1px 3px; font-size: 11px;
  font-family: var(--mono); }}
.tile .cap .ix {{ flex: 1; }}
.chip {{ display: inline-block; width: 9px; height: 9px; border-radius: 2px; }}
.tile.sel {{ outline: 4px solid var(--ret); outline-offset: 1px; box-shadow: 0 3px 10px rgba(0,0,0,.35); }}
.tile .badge {{ position: absolute; top: -9px; left: 50%; transform: translateX(-50%);
  background: var(--ret); color: #fff; font-size: 10px; font-weight: 700; padding: 0 6px;
  border-radius: 8px; white-space: nowrap; }}
.tile:hover {{ outline: 2px solid var(--muted); }}
.tile.sel:hover {{ outline: 4px solid var(--ret); }}
.chartbox {{ overflow-x: auto; }}
svg {{ display: block; }}
svg.chart {{ width: 100%; height: auto; min-width: 760px; }}
svg.bars {{ width: 100%; max-width: 540px; height: auto; }}
svg.curve {{ width: 100%; max-width: 640px; height: auto; }}
svg.map {{ width: 100%; max-width: 900px; height: auto; }}
svg .reveal .pop {{ display: none; }}
svg .reveal:hover .pop {{ display: inline; }}
.big {{ display: flex; flex-wrap: wrap; gap: 16px; }}
.big figure {{ margin: 0; }}
.big img {{ display: block; max-width: 100%; height: auto; border: 3px solid var(--ret); border-radius: 4px; }}
.big figcaption {{ font-size: 12.5px; color: var(--muted); margin-top: 4px; }}
svg text {{ font-family: var(--font); font-variant-numeric: tabular-nums; }}
svg .hov {{ fill: #000; }}
svg .hov:hover {{ fill-opacity: .08; }}
.cmp {{ display: flex; flex-wrap: wrap; gap: 18px 28px; align-items: flex-start; }}
.cmp > div:first-child {{ flex: 0 1 480px; }}
.cmp > div:last-child {{ flex: 1 1 560px; min-width: 0; }}
.cmp th {{ white-space: normal; vertical-align: bottom; }}
table {{ border-collapse: collapse; width: 100%; font-size: 13.5px; }}
th, td {{ text-align: left; padding: 6px 8px; border-bottom: 1px solid #e4e8ec; vertical-align: middle; }}
th {{ font-size: 12px; color: var(--muted); font-weight: 600; background: var(--soft); }}
td.n, th.n {{ text-align: right; font-variant-numeric: tabular-nums; }}
td.n {{ white-space: nowrap; }}
tr.me td {{ font-weight: 700; }}
tr.prior td {{ color: var(--muted); }}
.tablebox {{ overflow-x: auto; }}
.returned td.file {{ font-family: var(--mono); font-size: 12px; overflow-wrap: anywhere; min-width: 150px; }}
.returned img, .returned .ph {{ display: block; width: 76px; height: auto; border: 3px solid var(--c);
  border-radius: 4px; }}
.returned .ph {{ height: 76px; }}
.returned tr:target td {{ background: #fff8c5; }}
.pbar {{ display: flex; width: 150px; height: 10px; border-radius: 3px; overflow: hidden;
  background: {UNKNOWN}; margin-bottom: 3px; }}
.pbar span {{ display: block; height: 100%; }}
.ptext {{ font-size: 11px; color: var(--muted); font-variant-numeric: tabular-nums; white-space: nowrap; }}
.lab {{ white-space: nowrap; }}
.wrong {{ color: #a40e26; font-weight: 600; white-space: nowrap; }}
footer {{ color: var(--muted); font-size: 12.5px; padding: 4px 4px 0; }}
footer table {{ font-size: 12.5px; width: auto; }}
footer td {{ padding: 3px 14px 3px 0; border: 0; }}
footer td.v {{ font-family: var(--mono); word-break: break-all; }}
@media print {{ body {{ background: #fff; }} .strip {{ max-height: none; overflow: visible; }}
  section {{ break-inside: avoid; }} }}
"#
    )
}

/// A small square in a state's colour, or grey for `None`.
fn chip(state: Option<usize>, title: &str) -> String {
    format!(
        r#"<span class="chip" style="background:{}" title="{}"></span>"#,
        state.map_or(UNKNOWN, palette::state),
        esc(title)
    )
}

/// An `<img>` of the thumbnail, or a placeholder.
fn picture(img: &ReportImage) -> String {
    match &img.thumbnail {
        Some(t) => format!(
            r#"<img src="{}" width="{}" height="{}" alt="image {}">"#,
            t.data_url(),
            t.width,
            t.height,
            img.index
        ),
        None => format!(
            r#"<span class="ph" role="img" aria-label="image {}: no thumbnail"></span>"#,
            img.index
        ),
    }
}

/// The legend of states (and, optionally, of the returned-image marks).
fn legend(data: &ReportData, extra: &str) -> String {
    let mut s = String::from(r#"<ul class="legend">"#);
    for (k, name) in data.states.iter().enumerate() {
        let _ = write!(
            s,
            r#"<li><span class="sw" style="background:{}"></span>{}</li>"#,
            palette::state(k),
            esc(name)
        );
    }
    s.push_str(extra);
    s.push_str("</ul>");
    s
}

/// One card of the header.
fn card(out: &mut String, class: &str, key: &str, value: &str, detail: &str) {
    let _ = write!(
        out,
        r#"<div class="card {class}"><div class="k">{key}</div><div class="v">{value}</div><div class="d">{detail}</div></div>"#
    );
}

/// The whole page. `data` has been checked; `view` is derived from it.
pub(crate) fn page(data: &ReportData, view: &View) -> Result<String, ReportError> {
    let n = data.images.len();
    let k = view.selected.len();
    let method = esc(&data.method);
    let chosen = data.scores.iter().find(|s| s.method == data.method);
    let first = data.images[0].index;
    let last = data.images[n - 1].index;
    let mut h = String::with_capacity(256 * 1024);

    let _ = write!(
        h,
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="downlink {ver}">
<title>{title}</title>
<style>{css}</style>
</head>
<body>
<main>
<header>
<div class="kicker">downlink · selective data return report</div>
<h1>{title}</h1>
<p class="sub">{n} images along the traverse (index {first}–{last}) · <b>{k} returned</b> by <b>{method}</b> · budget {budget} · {d} states</p>
</header>
"#,
        ver = env!("CARGO_PKG_VERSION"),
        title = esc(&data.title),
        css = css(),
        budget = esc(&data.budget),
        d = data.states.len()
    );

    // Header cards.
    h.push_str(r#"<section class="cards">"#);
    card(
        &mut h,
        "key",
        "returned",
        &format!("{k}<small> of {n}</small>"),
        &format!("images, by {method} · budget {}", esc(&data.budget)),
    );
    if let Some(s) = chosen {
        let er = s.expected_residual_entropy_bits;
        let prior = data.prior_residual_entropy_bits;
        let drop = if prior > 0.0 {
            format!(" ({:+.0}%)", 100.0 * (er / prior - 1.0))
        } else {
            String::new()
        };
        card(
            &mut h,
            "key",
            "expected residual entropy",
            &format!("{er:.2} <small>bits</small>"),
            &format!("{prior:.2} bits if nothing is returned{drop}"),
        );
    } else {
        card(
            &mut h,
            "",
            "residual entropy, nothing returned",
            &format!("{:.2} <small>bits</small>", data.prior_residual_entropy_bits),
            "no score given for the reported method",
        );
    }
    for other in data.scores.iter().filter(|s| s.method != data.method).take(2) {
        let er = other.expected_residual_entropy_bits;
        let detail = match chosen {
            Some(c) if c.expected_residual_entropy_bits > 0.0 => format!(
                "{:+.0}% left unknown compared with {method}",
                100.0 * (er / c.expected_residual_entropy_bits - 1.0)
            ),
            _ => "expected residual entropy".into(),
        };
        card(
            &mut h,
            "",
            &format!("{}, same budget", esc(&other.method)),
            &format!("{er:.2} <small>bits</small>"),
            &detail,
        );
    }
    if let Some(a) = data.classification_accuracy {
        card(&mut h, "", "classification accuracy", &pct(a), "onboard classifier vs truth");
    }
    if let Some(a) = data.viterbi_accuracy {
        card(&mut h, "", "Viterbi accuracy", &pct(a), "most likely labels vs truth, before return");
    }
    if let Some(e) = chosen.and_then(|s| s.label_error) {
        card(
            &mut h,
            "",
            "label error after return",
            &pct(e),
            &format!("images mislabelled once the {k} true labels are known"),
        );
    }
    h.push_str("</section>\n");

    // Thumbnails.
    let _ = write!(
        h,
        r#"<section id="traverse"><h2>The traverse, image by image</h2>
<p class="note">In traverse order. The frame is the colour of the most likely (Viterbi) state; the small squares are the classification{truth_note}. Images returned by {method} have a thick dark frame; click one to jump to its row in the table. Hover over an image for its file, classification and posterior.</p>
{legend}<div class="strip">"#,
        truth_note = if view.has_truth { " and the truth" } else { "" },
        legend =
            legend(data, &format!(r#"<li><span class="sw ret"></span>returned by {method}</li>"#))
    );
    for (pos, img) in data.images.iter().enumerate() {
        let title = esc(view.chart.hover.as_ref().map_or("", |h| h[pos].as_str()));
        let colour = palette::state(img.viterbi);
        let mut chips = chip(view.class_state[pos], &format!("classified {}", img.classification));
        if let Some(t) = img.truth {
            chips.push_str(&chip(Some(t), &format!("truth {}", data.states[t])));
        }
        if img.selected {
            let _ = write!(
                h,
                r##"<a class="tile sel" id="img-{i}" href="#row-{i}" style="--c:{colour}" title="{title}"><span class="badge">returned</span>{pic}<span class="cap"><span class="ix">{i}</span>{chips}</span></a>"##,
                i = img.index,
                pic = picture(img)
            );
        } else {
            let _ = write!(
                h,
                r#"<div class="tile" id="img-{i}" style="--c:{colour}" title="{title}">{pic}<span class="cap"><span class="ix">{i}</span>{chips}</span></div>"#,
                i = img.index,
                pic = picture(img)
            );
        }
    }
    h.push_str("</div></section>\n");

    // Traverse chart.
    let _ = write!(
        h,
        r#"<section id="chart"><h2>State estimate along the traverse</h2>
<p class="note">One track per state: the posterior probability P(state | all classifications) of each image, from the hidden Markov model over the whole traverse. Below: the expected entropy of each image before and after the return, the onboard classification (marks), the most likely labels (Viterbi band){truth_note}. Returned images are marked ▼ on top with a line across the tracks.{binned}</p>
{legend}<div class="chartbox">{chart}</div></section>
"#,
        truth_note = if view.has_truth {
            ", the truth (band) and where the Viterbi labels are wrong"
        } else {
            ""
        },
        binned = if view.chart.layout(WIDTH).bins.count() < last - first + 1 {
            " With more images than pixels, neighbouring images share a column: probabilities and entropies are averaged, marks and bands show the majority."
        } else {
            ""
        },
        legend = legend(
            data,
            &format!(
                r#"<li><span class="sw tri"></span>returned by {method}</li><li><span class="sw" style="background:{BEFORE}"></span>entropy before return</li><li><span class="sw" style="background:{MUTED}"></span>expected entropy after return</li>"#
            )
        ),
        chart = view.chart.scene(WIDTH)?.inline_svg("chart")
    );

    // The map, and the ends of the returned set.
    map::section(&mut h, data)?;
    map::first_last(&mut h, &data.highlights);

    // Comparison.
    if !data.scores.is_empty() {
        comparison(&mut h, data);
    }

    // Send order.
    priority::section(&mut h, data);

    // Returned images.
    returned_table(&mut h, data, view);

    // Footer.
    h.push_str("<footer><table>");
    for (key, value) in &data.inputs {
        let _ = write!(h, r#"<tr><td>{}</td><td class="v">{}</td></tr>"#, esc(key), esc(value));
    }
    let _ = write!(
        h,
        r#"<tr><td>report</td><td class="v">downlink {} · one self-contained file: no scripts, fonts or images are fetched</td></tr></table>
<p>Entropies are in bits. Method: D. R. Thompson, T. Smith and D. Wettergreen, “Information-optimal selective data return for autonomous rover traverse science and survey”, ICRA 2008.</p></footer>
</main>
</body>
</html>
"#,
        env!("CARGO_PKG_VERSION")
    );
    Ok(h)
}

/// The residual entropy bar chart and table.
fn comparison(h: &mut String, data: &ReportData) {
    let method = esc(&data.method);
    let chosen = data.scores.iter().find(|s| s.method == data.method);
    let any_realised = data.scores.iter().any(|s| s.realised_residual_entropy_bits.is_some());
    let any_error = data.scores.iter().any(|s| s.label_error.is_some());
    let _ = write!(
        h,
        r#"<section id="comparison"><h2>How much is left unknown: {method} against other methods, same budget ({budget})</h2>
<p class="note">Expected residual entropy ER(S): the uncertainty about the labels of the images not returned, expected before the returned images arrive (bits, summed over the traverse). {realised_note}</p>
<div class="cmp"><div>{bars}</div><div class="tablebox"><table><thead><tr><th>method</th><th class="n">returned</th><th class="n">expected ER (bits)</th><th class="n">vs nothing</th>{vs_head}{realised_head}{error_head}</tr></thead><tbody>"#,
        budget = esc(&data.budget),
        realised_note = if any_realised {
            "Realised (thin bars): the entropy actually left once the true labels of the returned images are seen; label error: images whose most probable label after the return is wrong."
        } else {
            ""
        },
        bars = bars::er_bars(data).inline_svg("bars"),
        vs_head = if chosen.is_some() {
            format!(r#"<th class="n">vs {method}</th>"#)
        } else {
            String::new()
        },
        realised_head = if any_realised { r#"<th class="n">realised (bits)</th>"# } else { "" },
        error_head = if any_error { r#"<th class="n">label error</th>"# } else { "" },
    );
    let prior = data.prior_residual_entropy_bits;
    let _ = write!(
        h,
        r#"<tr class="prior"><td>nothing returned</td><td class="n">0</td><td class="n">{prior:.3}</td><td class="n">—</td>{}{}{}</tr>"#,
        if chosen.is_some() { r#"<td class="n"></td>"# } else { "" },
        if any_realised { r#"<td class="n"></td>"# } else { "" },
        if any_error { r#"<td class="n"></td>"# } else { "" },
    );
    for s in &data.scores {
        let er = s.expected_residual_entropy_bits;
        let vs_prior =
            if prior > 0.0 { format!("{:+.1}%", 100.0 * (er / prior - 1.0)) } else { "—".into() };
        let vs_chosen = match chosen {
            Some(c) if c.method == s.method => r#"<td class="n">—</td>"#.into(),
            Some(c) if c.expected_residual_entropy_bits > 0.0 => format!(
                r#"<td class="n">{:+.1}%</td>"#,
                100.0 * (er / c.expected_residual_entropy_bits - 1.0)
            ),
            Some(_) => r#"<td class="n">—</td>"#.into(),
            None => String::new(),
        };
        let opt = |v: Option<String>| {
            format!(r#"<td class="n">{}</td>"#, v.unwrap_or_else(|| "—".into()))
        };
        let _ = write!(
            h,
            r#"<tr{cls}><td>{name}</td><td class="n">{count}</td><td class="n">{er:.3}</td><td class="n">{vs_prior}</td>{vs_chosen}{realised}{error}</tr>"#,
            cls = if s.method == data.method { r#" class="me""# } else { "" },
            name = esc(&s.method),
            count = s.selected.len(),
            realised = if any_realised {
                opt(s.realised_residual_entropy_bits.map(|v| format!("{v:.3}")))
            } else {
                String::new()
            },
            error = if any_error { opt(s.label_error.map(pct)) } else { String::new() },
        );
    }
    h.push_str("</tbody></table>");
    if let (Some(c), Some(v)) = (data.classification_accuracy, data.viterbi_accuracy) {
        let _ = write!(
            h,
            r#"<p class="note" style="margin-top:10px">Against the truth: the onboard classification is right for {} of the images, the Viterbi labels (all classifications, before the return) for {}.</p>"#,
            pct(c),
            pct(v)
        );
    }
    h.push_str("</div></div></section>\n");
}

/// The table of returned images.
fn returned_table(h: &mut String, data: &ReportData, view: &View) {
    let method = esc(&data.method);
    let send = data.images.iter().any(|i| i.priority.is_some());
    let why = data.images.iter().any(|i| i.reason.is_some());
    let _ = write!(
        h,
        r#"<section id="returned"><h2>Returned images ({k})</h2>
<p class="note">The images {method} sends home, in traverse order{send_note}. Entropy: H(X<sub>t</sub> | classifications) before the return → expected after it (0 for a returned image, whose label becomes known).</p>
<div class="tablebox"><table class="returned"><thead><tr><th class="n">index</th>{send_head}<th>image</th><th>file</th><th>classification</th><th>posterior</th><th>Viterbi</th>{truth_head}<th class="n">entropy (bits)<br>before → after</th>{why_head}</tr></thead><tbody>"#,
        k = view.selected.len(),
        truth_head = if view.has_truth { "<th>truth</th>" } else { "" },
        send_note = if send {
            "; send: the place in the send order (1 = first), why: what the posterior shows around the image (image numbers are indices)"
        } else {
            ""
        },
        send_head = if send { r#"<th class="n">send</th>"# } else { "" },
        why_head = if why { "<th>why</th>" } else { "" },
    );
    if view.selected.is_empty() {
        let _ = write!(h, r#"<tr><td colspan="8">No images are returned.</td></tr>"#);
    }
    for (pos, img) in data.images.iter().enumerate().filter(|(_, i)| i.selected) {
        let class = match view.class_prob[pos] {
            Some(p) => format!("{} ({p:.2})", esc(&img.classification)),
            None => esc(&img.classification),
        };
        let mut bar = String::from(r#"<div class="pbar">"#);
        for (s, p) in img.posterior.iter().enumerate() {
            let _ = write!(
                bar,
                r#"<span style="width:{:.2}%;background:{}"></span>"#,
                100.0 * p.clamp(0.0, 1.0),
                palette::state(s)
            );
        }
        bar.push_str("</div>");
        let ptext: Vec<String> = data
            .states
            .iter()
            .zip(&img.posterior)
            .map(|(s, p)| format!("{} {p:.2}", esc(s)))
            .collect();
        let truth = if view.has_truth {
            match img.truth {
                Some(t) => {
                    let wrong = if t != img.viterbi {
                        r#" <span class="wrong" title="Viterbi label is wrong">≠ Viterbi</span>"#
                    } else {
                        ""
                    };
                    format!(
                        r#"<td><span class="lab">{} {}</span>{wrong}</td>"#,
                        chip(Some(t), ""),
                        esc(&data.states[t])
                    )
                }
                None => "<td>—</td>".into(),
            }
        } else {
            String::new()
        };
        let _ = write!(
            h,
            r##"<tr id="row-{i}"><td class="n"><a href="#img-{i}">{i}</a></td>{send}<td style="--c:{vc}">{pic}</td><td class="file">{file}</td><td><span class="lab">{cchip} {class}</span></td><td>{bar}<div class="ptext">{ptext}</div></td><td><span class="lab">{vchip} {vname}</span></td>{truth}<td class="n">{hb:.3} → {ha:.3}</td>{why}</tr>"##,
            i = img.index,
            send = if send {
                format!(
                    r#"<td class="n">{}</td>"#,
                    img.priority.map_or("—".into(), |p| p.to_string())
                )
            } else {
                String::new()
            },
            why = if why {
                format!("<td>{}</td>", img.reason.as_deref().map_or("—".into(), esc))
            } else {
                String::new()
            },
            vc = palette::state(img.viterbi),
            pic = picture(img),
            file = esc(&img.file),
            cchip = chip(view.class_state[pos], ""),
            ptext = ptext.join(" · "),
            vchip = chip(Some(img.viterbi), ""),
            vname = esc(&data.states[img.viterbi]),
            hb = img.entropy_before_bits,
            ha = img.entropy_after_bits
        );
    }
    h.push_str("</tbody></table></div></section>\n");
}
