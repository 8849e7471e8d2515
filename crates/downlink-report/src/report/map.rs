//! The report's map section (the track over the unit map, `<svg id="map">`, and the table of
//! mapped boundary crossings against the posterior's), and the seed paper's Fig. 10 view: the
//! first and last returned images, large.

use super::{Highlight, ReportData, ReportError};
use crate::chart::escape::xml as esc;
use std::fmt::Write;

/// Width of the map panel (pixels).
pub const MAP_WIDTH: f64 = 900.0;

/// The map section, when the report has a map.
pub(super) fn section(h: &mut String, data: &ReportData) -> Result<(), ReportError> {
    let Some(map) = &data.map else { return Ok(()) };
    let svg =
        map.chart.scene(MAP_WIDTH)?.inline_svg("map").replacen("<svg ", r#"<svg id="map" "#, 1);
    let _ = write!(
        h,
        r#"<section id="where"><h2>Where the images were taken</h2>
<p class="note">{about}. Each image is a point in the colour of its most probable unit, paler where it stays uncertain after the return; the returned images are ringed and numbered in the order to send them (hover for the image and its figures). Crosses mark where the track crosses a mapped boundary, diamonds where the posterior places that change.</p>
<div class="chartbox">{svg}</div>
"#,
        about = esc(&map.about),
    );
    if !map.crossings.is_empty() {
        h.push_str(
            r#"<div class="tablebox"><table><thead><tr><th>between images</th><th>mapped units</th><th class="n">map, m along track</th><th class="n">posterior, m</th><th class="n">offset, m</th><th class="n">offset, images</th><th class="n">expected changes</th></tr></thead><tbody>"#,
        );
        let name = |u: &Option<String>| esc(u.as_deref().unwrap_or("off the map"));
        let opt = |v: Option<f64>, p: usize, sign: bool| match v {
            Some(v) if sign => format!("{v:+.p$}"),
            Some(v) => format!("{v:.p$}"),
            None => "–".into(),
        };
        for c in &map.crossings {
            let e = &c.estimate;
            let _ = write!(
                h,
                r#"<tr><td>{} – {}</td><td>{} → {}</td><td class="n">{:.1}</td><td class="n">{}</td><td class="n">{}</td><td class="n">{}</td><td class="n">{:.2}</td></tr>"#,
                c.mapped.after_image,
                c.mapped.after_image + 1,
                name(&c.mapped.from),
                name(&c.mapped.to),
                c.mapped.along_track_m,
                opt(e.expected_along_track_m, 1, false),
                opt(e.offset_m, 1, true),
                opt(e.offset_images, 1, true),
                e.change_probability
            );
        }
        h.push_str("</tbody></table></div>\n");
    }
    h.push_str("</section>\n");
    Ok(())
}

/// The first and last returned images, large, when the report has them.
pub(super) fn first_last(h: &mut String, highlights: &[Highlight]) {
    if highlights.is_empty() {
        return;
    }
    h.push_str(
        r#"<section id="first-last"><h2>First and last returned images</h2><p class="note">The ends of the returned set, large (the seed paper's Fig. 10).</p><div class="big">"#,
    );
    for im in highlights {
        let _ = write!(
            h,
            r##"<figure><a href="#row-{i}"><img src="{src}" width="{w}" height="{hgt}" alt="image {i}"></a><figcaption>{cap}</figcaption></figure>"##,
            i = im.index,
            src = im.thumbnail.data_url(),
            w = im.thumbnail.width,
            hgt = im.thumbnail.height,
            cap = esc(&im.caption)
        );
    }
    h.push_str("</div></section>\n");
}
