//! The map panel: the geologists' unit polygons, the rover's track over them, every image as a
//! point coloured by its most probable unit and paled by its remaining entropy, the returned
//! images marked and numbered, the mapped and the posterior's boundary crossings, a scale bar
//! and a north arrow (the seed paper's Figs. 8 and 9).
//!
//! Coordinates are planar metres, `x` east and `y` north (a lon/lat map is projected before it
//! gets here). The view is the track's bounding box with a margin; polygons reaching beyond it
//! are cut by the picture's edge. One metre is the same number of pixels along both axes.
//!
//! ```
//! use downlink_report::chart::map::{MapChart, MapFeature, MapPoint};
//! let square = |x0: f64, x1: f64| vec![vec![[x0, 0.0], [x1, 0.0], [x1, 100.0], [x0, 100.0]]];
//! let chart = MapChart {
//!     states: vec!["bedrock".into(), "sand".into()],
//!     features: vec![
//!         MapFeature { unit: "bedrock".into(), rings: square(0.0, 50.0) },
//!         MapFeature { unit: "sand".into(), rings: square(50.0, 100.0) },
//!     ],
//!     points: (0..10)
//!         .map(|t| MapPoint {
//!             x: 5.0 + 10.0 * t as f64,
//!             y: 50.0,
//!             state: usize::from(t >= 5),
//!             entropy_bits: 0.1,
//!             priority: (t == 4 || t == 5).then(|| if t == 4 { 1 } else { 2 }),
//!             ..MapPoint::default()
//!         })
//!         .collect(),
//!     ..MapChart::default()
//! };
//! let svg = chart.scene(720.0).unwrap().inline_svg("map");
//! assert!(svg.contains("fill-rule=\"evenodd\"")); // the unit polygons
//! // The view is the track (90 m) with margins, 112 m wide: a scale bar of 25 m, the round
//! // length nearest above a fifth of it.
//! assert!(svg.contains(">25 m</text>"));
//! ```
//!
//! # Complexity
//! `O(V + T)` shapes for `V` polygon corners and `T` images.

use super::escape::one_line;
use super::palette::{self, Rgb, INK, MUTED, RETURNED, WHITE};
use super::scene::{Anchor, Baseline, Font, Item, Scene};
use super::ticks::nice_step;
use super::ChartError;
use serde::{Deserialize, Serialize};

/// One polygon of the unit map: its unit and its rings (the outer ring, then any holes), in
/// planar metres.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MapFeature {
    /// The unit's name.
    pub unit: String,
    /// Rings of `[x, y]` corners (metres); the first is the outer ring.
    pub rings: Vec<Vec<[f64; 2]>>,
}

/// One image on the map.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MapPoint {
    /// Easting (metres).
    pub x: f64,
    /// Northing (metres).
    pub y: f64,
    /// Its most probable state after the return.
    pub state: usize,
    /// Its remaining entropy `H(X_t | X_S, Y)` (bits).
    pub entropy_bits: f64,
    /// Its place in the downlink order (1 = first), for a returned image.
    pub priority: Option<usize>,
    /// Its tool tip: file and figures.
    pub title: String,
    /// A thumbnail shown on hover (a `data:` URI), for a returned image.
    pub thumbnail: Option<String>,
}

/// A boundary crossing marked on the track.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MapMark {
    /// Easting (metres).
    pub x: f64,
    /// Northing (metres).
    pub y: f64,
    /// `false`: where the track crosses the mapped boundary (a cross); `true`: where the
    /// posterior places the change (a diamond).
    pub posterior: bool,
    /// Tool tip.
    pub title: String,
}

/// The map panel's input.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MapChart {
    /// State names (a unit named as a state gets that state's colour; others are grey).
    pub states: Vec<String>,
    /// The unit polygons, drawn in order.
    pub features: Vec<MapFeature>,
    /// The images in traverse order; consecutive points are joined by the track.
    pub points: Vec<MapPoint>,
    /// Boundary crossings.
    pub marks: Vec<MapMark>,
    /// Images that start a new traverse: the track is not drawn into them.
    pub segment_starts: Vec<usize>,
}

/// Width of the legend to the right of the map (pixels).
const LEGEND_W: f64 = 190.0;
/// Margin around the map area (pixels).
const PAD: f64 = 14.0;
/// Margin around the track's bounding box, as a fraction of its larger side.
const VIEW_MARGIN: f64 = 0.12;
/// Smallest extent of the view (metres), for a track that hardly moves.
const MIN_EXTENT_M: f64 = 10.0;
/// Radius of an image's point and of a returned image's ring (pixels).
const POINT_R: f64 = 3.5;
/// Radius of a returned image's ring (pixels).
const RETURNED_R: f64 = 7.0;
/// Side of a hover thumbnail (pixels).
const THUMB: f64 = 120.0;
/// Unit colour of a unit that is no state.
const OTHER_UNIT: Rgb = Rgb(0xb0, 0xb0, 0xb0);

/// The metres-to-pixels mapping of the view.
#[derive(Debug, Clone, Copy)]
struct View {
    x0: f64,
    y1: f64,
    scale: f64,
    left: f64,
    top: f64,
    w: f64,
    h: f64,
}

impl View {
    fn px(&self, x: f64, y: f64) -> (f64, f64) {
        (self.left + (x - self.x0) * self.scale, self.top + (self.y1 - y) * self.scale)
    }
}

impl MapChart {
    /// Checks that there are points, every coordinate and entropy is finite, and every state
    /// index is one of [`MapChart::states`].
    ///
    /// # Errors
    /// [`ChartError::Empty`], [`ChartError::TooManyStates`], [`ChartError::InvalidValue`] or
    /// [`ChartError::IndexOutOfRange`], naming the field (`map.points[3].x`, ...).
    pub fn check(&self) -> Result<(), ChartError> {
        if self.points.is_empty() {
            return Err(ChartError::Empty { field: "map.points".into() });
        }
        if self.states.is_empty() {
            return Err(ChartError::Empty { field: "states".into() });
        }
        if self.states.len() > palette::MAX_STATES {
            return Err(ChartError::TooManyStates {
                states: self.states.len(),
                max: palette::MAX_STATES,
            });
        }
        let finite = |field: String, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ChartError::InvalidValue {
                    field,
                    value: v,
                    expected: "a finite number".into(),
                })
            }
        };
        for (i, p) in self.points.iter().enumerate() {
            finite(format!("map.points[{i}].x"), p.x)?;
            finite(format!("map.points[{i}].y"), p.y)?;
            finite(format!("map.points[{i}].entropy_bits"), p.entropy_bits)?;
            if p.state >= self.states.len() {
                return Err(ChartError::IndexOutOfRange {
                    field: format!("map.points[{i}].state"),
                    position: i,
                    value: p.state,
                    limit: self.states.len(),
                });
            }
        }
        for (f, feature) in self.features.iter().enumerate() {
            for (r, ring) in feature.rings.iter().enumerate() {
                for (k, q) in ring.iter().enumerate() {
                    finite(format!("map.features[{f}].rings[{r}][{k}]"), q[0])?;
                    finite(format!("map.features[{f}].rings[{r}][{k}]"), q[1])?;
                }
            }
        }
        for (i, m) in self.marks.iter().enumerate() {
            finite(format!("map.marks[{i}].x"), m.x)?;
            finite(format!("map.marks[{i}].y"), m.y)?;
        }
        Ok(())
    }

    /// The colour of a unit: its state's, or grey for a unit that is no state.
    fn unit_colour(&self, unit: &str) -> Rgb {
        self.states.iter().position(|s| s == unit).map_or(OTHER_UNIT, palette::state)
    }

    /// The view: the points' bounding box with a margin, fitted into the area left of the
    /// legend with one scale for both axes.
    fn view(&self, width: f64) -> View {
        let xs = self.points.iter().map(|p| p.x).chain(self.marks.iter().map(|m| m.x));
        let ys = self.points.iter().map(|p| p.y).chain(self.marks.iter().map(|m| m.y));
        let span = |v: &mut dyn Iterator<Item = f64>| {
            v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)))
        };
        let (mut x0, mut x1) = span(&mut xs.into_iter());
        let (mut y0, mut y1) = span(&mut ys.into_iter());
        let extent = (x1 - x0).max(y1 - y0).max(MIN_EXTENT_M);
        let grow = |lo: &mut f64, hi: &mut f64| {
            let mid = 0.5 * (*lo + *hi);
            let half = 0.5 * (*hi - *lo).max(0.3 * extent) + VIEW_MARGIN * extent;
            (*lo, *hi) = (mid - half, mid + half);
        };
        grow(&mut x0, &mut x1);
        grow(&mut y0, &mut y1);
        let w = (width - LEGEND_W - 2.0 * PAD).max(100.0);
        let h = (w * (y1 - y0) / (x1 - x0)).clamp(0.5 * w, 1.1 * w);
        let scale = (w / (x1 - x0)).min(h / (y1 - y0));
        // Centre the box in the area.
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let x0 = cx - 0.5 * w / scale;
        let y1 = cy + 0.5 * h / scale;
        View { x0, y1, scale, left: PAD, top: PAD, w, h }
    }

    /// The map panel as a [`Scene`] `width` pixels wide.
    ///
    /// # Errors
    /// As [`MapChart::check`].
    pub fn scene(&self, width: f64) -> Result<Scene, ChartError> {
        self.check()?;
        let v = self.view(width);
        let height = v.h + 2.0 * PAD + 22.0;
        let mut items = vec![Item::Rect {
            x: v.left,
            y: v.top,
            w: v.w,
            h: v.h,
            fill: palette::TRACK,
            opacity: 1.0,
        }];
        let mut clipped = Vec::new();
        for f in &self.features {
            let rings = f
                .rings
                .iter()
                .map(|r| r.iter().map(|q| clamp_px(v.px(q[0], q[1]))).collect())
                .collect();
            clipped.push(Item::Area {
                rings,
                fill: self.unit_colour(&f.unit),
                opacity: 0.28,
                stroke: Some((MUTED, 1.2)),
                title: Some(format!("map unit {}", one_line(&f.unit))),
            });
        }
        items.push(Item::Clipped { x: v.left, y: v.top, w: v.w, h: v.h, items: clipped });
        items.extend(self.track(&v));
        let (points, returned) = self.points_items(&v, width, height);
        items.extend(points);
        // Crossings over the images' points, under the returned ones.
        items.extend(self.marks.iter().flat_map(|m| mark(&v, m)));
        items.extend(returned);
        items.extend(scale_bar(&v));
        items.extend(north_arrow(&v));
        items.extend(self.legend(width - LEGEND_W + 4.0));
        Ok(Scene {
            width,
            height,
            label: "Map: unit polygons, the track, every image and the returned images".into(),
            items,
        })
    }

    /// The track: grey lines between consecutive images of one traverse.
    fn track(&self, v: &View) -> Vec<Item> {
        (1..self.points.len())
            .filter(|t| !self.segment_starts.contains(t))
            .map(|t| {
                let (a, b) = (&self.points[t - 1], &self.points[t]);
                Item::Line {
                    from: v.px(a.x, a.y),
                    to: v.px(b.x, b.y),
                    stroke: MUTED,
                    width: 1.5,
                    opacity: 0.8,
                    dashed: false,
                }
            })
            .collect()
    }

    /// Every image's point, and apart the returned ones, ringed and numbered, with a pop-up
    /// thumbnail.
    fn points_items(&self, v: &View, width: f64, height: f64) -> (Vec<Item>, Vec<Item>) {
        let d = self.states.len().max(2) as f64;
        let mut out = Vec::new();
        let mut returned = Vec::new();
        for p in &self.points {
            let (x, y) = v.px(p.x, p.y);
            let pale = (p.entropy_bits / d.log2()).clamp(0.0, 1.0);
            let fill = mix(palette::state(p.state), WHITE, 0.8 * pale);
            let title = Some(p.title.clone());
            match p.priority {
                None => out.push(Item::Circle { x, y, r: POINT_R, fill, stroke: None, title }),
                Some(k) => returned.push((k, x, y, fill, p)),
            }
        }
        // Returned images on top, the first in the downlink order last (on top of all).
        returned.sort_by_key(|r| std::cmp::Reverse(r.0));
        let font = Font { size: 11.0, bold: true, fill: INK };
        let mut rings = Vec::new();
        for (k, x, y, fill, p) in returned {
            let ring = Item::Circle {
                x,
                y,
                r: RETURNED_R,
                fill,
                stroke: Some((RETURNED, 2.0)),
                title: Some(p.title.clone()),
            };
            let label = Item::text(
                font,
                (x + RETURNED_R + 2.0, y - RETURNED_R),
                &k.to_string(),
                LEFT_BOTTOM,
            );
            let popup = match &p.thumbnail {
                Some(href) => {
                    let px = if x + 12.0 + THUMB < width { x + 12.0 } else { x - 12.0 - THUMB };
                    let py = (y - THUMB / 2.0).clamp(0.0, (height - THUMB).max(0.0));
                    vec![
                        Item::Rect {
                            x: px - 2.0,
                            y: py - 2.0,
                            w: THUMB + 4.0,
                            h: THUMB + 4.0,
                            fill: RETURNED,
                            opacity: 1.0,
                        },
                        Item::Image { x: px, y: py, w: THUMB, h: THUMB, href: href.clone() },
                    ]
                }
                None => Vec::new(),
            };
            rings.push(Item::Reveal { items: vec![ring, label], popup });
        }
        (out, rings)
    }

    /// The legend: one swatch per unit of the map (in the order the map names them: the
    /// features are drawn last-named first), then the marks.
    fn legend(&self, x: f64) -> Vec<Item> {
        let mut units: Vec<&str> = Vec::new();
        for f in self.features.iter().rev() {
            if !units.contains(&f.unit.as_str()) {
                units.push(&f.unit);
            }
        }
        let font = Font { size: 11.0, bold: false, fill: INK };
        let head = Font { bold: true, ..font };
        let mut out = vec![Item::text(head, (x, PAD + 10.0), "Map units", LEFT_MIDDLE)];
        let mut y = PAD + 28.0;
        for u in units {
            out.push(Item::Rect {
                x,
                y: y - 6.0,
                w: 14.0,
                h: 12.0,
                fill: self.unit_colour(u),
                opacity: 0.5,
            });
            out.push(Item::text(font, (x + 20.0, y), &short_name(u), LEFT_MIDDLE));
            y += 18.0;
        }
        y += 8.0;
        out.push(Item::text(head, (x, y), "Images", LEFT_MIDDLE));
        y += 18.0;
        let entries: [(&str, Item); 4] = [
            (
                "most probable unit",
                Item::Circle {
                    x: x + 7.0,
                    y,
                    r: POINT_R,
                    fill: palette::state(0),
                    stroke: None,
                    title: None,
                },
            ),
            (
                "paler: more uncertain",
                Item::Circle {
                    x: x + 7.0,
                    y: y + 18.0,
                    r: POINT_R,
                    fill: mix(palette::state(0), WHITE, 0.8),
                    stroke: None,
                    title: None,
                },
            ),
            (
                "returned (downlink order)",
                Item::Circle {
                    x: x + 7.0,
                    y: y + 36.0,
                    r: RETURNED_R - 1.0,
                    fill: WHITE,
                    stroke: Some((RETURNED, 2.0)),
                    title: None,
                },
            ),
            ("mapped boundary crossing", cross(x + 7.0, y + 54.0)),
        ];
        for (k, (text, swatch)) in entries.into_iter().enumerate() {
            out.push(swatch);
            out.push(Item::text(font, (x + 20.0, y + 18.0 * k as f64), text, LEFT_MIDDLE));
        }
        out.push(diamond(x + 7.0, y + 72.0));
        out.push(Item::text(font, (x + 20.0, y + 72.0), "posterior's crossing", LEFT_MIDDLE));
        out
    }
}

const LEFT_MIDDLE: (Anchor, Baseline) = (Anchor::Start, Baseline::Middle);
const LEFT_BOTTOM: (Anchor, Baseline) = (Anchor::Start, Baseline::Alphabetic);

/// A unit name cut for the legend.
fn short_name(u: &str) -> String {
    let u = one_line(u);
    match u.char_indices().nth(24) {
        Some((i, _)) => format!("{}…", &u[..i]),
        None => u,
    }
}

/// Pixel coordinates kept within a range bitmaps and viewers handle (a polygon far outside the
/// view is cut by the picture's edge in any case).
fn clamp_px((x, y): (f64, f64)) -> (f64, f64) {
    const LIMIT: f64 = 1.0e5;
    (x.clamp(-LIMIT, LIMIT), y.clamp(-LIMIT, LIMIT))
}

/// `a` moved toward `b` by `f` in `[0, 1]`, channel by channel.
fn mix(a: Rgb, b: Rgb, f: f64) -> Rgb {
    let ch = |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * f).round() as u8;
    Rgb(ch(a.0, b.0), ch(a.1, b.1), ch(a.2, b.2))
}

/// A small cross centred on `(x, y)`.
fn cross(x: f64, y: f64) -> Item {
    let r = 4.5;
    let l =
        |from, to| Item::Line { from, to, stroke: INK, width: 2.0, opacity: 1.0, dashed: false };
    Item::Shifted {
        dy: 0.0,
        items: vec![l((x - r, y - r), (x + r, y + r)), l((x - r, y + r), (x + r, y - r))],
    }
}

/// A small diamond centred on `(x, y)`.
fn diamond(x: f64, y: f64) -> Item {
    let r = 5.5;
    Item::Area {
        rings: vec![vec![(x, y - r), (x + r, y), (x, y + r), (x - r, y)]],
        fill: WHITE,
        opacity: 1.0,
        stroke: Some((INK, 1.5)),
        title: None,
    }
}

/// A crossing mark with its tool tip.
fn mark(v: &View, m: &MapMark) -> Vec<Item> {
    let (x, y) = v.px(m.x, m.y);
    let shape = if m.posterior { diamond(x, y) } else { cross(x, y) };
    vec![shape, Item::Hover { x: x - 6.0, y: y - 6.0, w: 12.0, h: 12.0, title: m.title.clone() }]
}

/// A scale bar of a round length, about a fifth of the view, at its lower left.
fn scale_bar(v: &View) -> Vec<Item> {
    let metres = nice_step(v.w / v.scale / 5.0, 1);
    let len = metres * v.scale;
    let (x, y) = (v.left + 12.0, v.top + v.h - 14.0);
    let l =
        |from, to| Item::Line { from, to, stroke: INK, width: 2.0, opacity: 1.0, dashed: false };
    let label = if metres >= 1000.0 {
        format!("{} km", super::ticks::number(metres / 1000.0))
    } else {
        format!("{} m", super::ticks::number(metres))
    };
    let font = Font { size: 11.0, bold: false, fill: INK };
    vec![
        l((x, y), (x + len, y)),
        l((x, y - 4.0), (x, y + 4.0)),
        l((x + len, y - 4.0), (x + len, y + 4.0)),
        Item::text(font, (x + len / 2.0, y - 6.0), &label, (Anchor::Middle, Baseline::Alphabetic)),
    ]
}

/// A north arrow at the upper right of the view (north is up: `y` grows northward).
fn north_arrow(v: &View) -> Vec<Item> {
    let (x, y) = (v.left + v.w - 18.0, v.top + 14.0);
    let font = Font { size: 11.0, bold: true, fill: INK };
    vec![
        Item::Area {
            rings: vec![vec![(x, y), (x + 6.0, y + 18.0), (x, y + 13.0), (x - 6.0, y + 18.0)]],
            fill: INK,
            opacity: 1.0,
            stroke: None,
            title: Some("north".into()),
        },
        Item::text(font, (x, y + 30.0), "N", (Anchor::Middle, Baseline::Middle)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> MapChart {
        MapChart {
            states: vec!["a".into(), "b".into()],
            features: vec![
                MapFeature {
                    unit: "a".into(),
                    rings: vec![
                        vec![[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]],
                        vec![[40.0, 40.0], [60.0, 40.0], [60.0, 60.0], [40.0, 60.0]],
                    ],
                },
                MapFeature {
                    unit: "lake".into(),
                    rings: vec![vec![[40.0, 40.0], [60.0, 40.0], [50.0, 60.0]]],
                },
            ],
            points: (0..5)
                .map(|t| MapPoint {
                    x: 20.0 * t as f64,
                    y: 10.0,
                    state: t % 2,
                    entropy_bits: 0.5,
                    priority: (t == 2).then_some(1),
                    title: format!("image {t}"),
                    thumbnail: Some("data:image/png;base64,AAAA".into()),
                })
                .collect(),
            marks: vec![MapMark { x: 50.0, y: 10.0, posterior: true, title: "x".into() }],
            segment_starts: vec![3],
        }
    }

    #[test]
    fn one_scale_for_both_axes_and_north_up() {
        let c = chart();
        let v = c.view(720.0);
        let (ax, ay) = v.px(0.0, 10.0);
        let (bx, by) = v.px(80.0, 10.0);
        assert!((ay - by).abs() < 1e-9 && bx > ax);
        let (_, ny) = v.px(0.0, 20.0);
        assert!(ny < ay, "north is up");
        // The whole track is inside the view.
        for p in &c.points {
            let (x, y) = v.px(p.x, p.y);
            assert!(x > v.left && x < v.left + v.w && y > v.top && y < v.top + v.h);
        }
    }

    #[test]
    fn drawn_parts() {
        let svg = chart().scene(720.0).unwrap().inline_svg("map");
        // The hole makes two subpaths of one even-odd path.
        assert!(svg.contains("fill-rule=\"evenodd\""));
        assert_eq!(svg.matches("<g class=\"reveal\">").count(), 1);
        assert!(svg.contains("<image "));
        // The track skips into image 3, which starts a new traverse: 3 of 4 segments drawn.
        assert_eq!(svg.matches("stroke-opacity=\"0.8\"").count(), 3);
        // A unit that is no state is grey.
        assert!(svg.contains(&format!("fill=\"{OTHER_UNIT}\"")));
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut c = chart();
        c.points[1].x = f64::NAN;
        assert!(matches!(c.scene(720.0), Err(ChartError::InvalidValue { .. })));
        let mut c = chart();
        c.points[1].state = 2;
        assert!(matches!(c.scene(720.0), Err(ChartError::IndexOutOfRange { .. })));
        let c = MapChart { points: Vec::new(), ..chart() };
        assert!(matches!(c.scene(720.0), Err(ChartError::Empty { .. })));
    }
}
