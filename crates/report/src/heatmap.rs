//! Heat maps of people rates over an occupancy map, as SVG.
//!
//! The picture is drawn in world coordinates through one transform ([`View`]): the map is an
//! embedded greyscale PNG placed in the map's grid frame (so rotated origins are honoured),
//! and every *observed* model cell is a rectangle in the model's grid frame, coloured by its rate
//! on a linear scale from 0 to the largest rate (pale yellow → dark red). Unobserved cells are
//! not drawn (the map shows through). The output bytes depend only on the inputs.

use std::fmt::Write as _;

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::model::PeopleModel;

use crate::svg::{Svg, num, rgb};

/// The mapping from world coordinates (metres, y up) to picture pixels (y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Pixels per metre.
    pub scale: f64,
    /// World point at the picture's left/bottom edge of the drawing area.
    pub min: Point,
    /// World point at the right/top edge of the drawing area.
    pub max: Point,
    /// Left margin in pixels.
    pub left: f64,
    /// Top margin in pixels.
    pub top: f64,
}

impl View {
    /// A view of the world box `(min, max)` whose larger side is `max_px` pixels, with margins.
    pub fn fit(min: Point, max: Point, max_px: f64, left: f64, top: f64) -> Self {
        let side = (max.x - min.x).max(max.y - min.y).max(1e-9);
        Self {
            scale: max_px / side,
            min,
            max,
            left,
            top,
        }
    }

    /// Width of the drawing area in pixels.
    pub fn width_px(&self) -> f64 {
        (self.max.x - self.min.x) * self.scale
    }

    /// Height of the drawing area in pixels.
    pub fn height_px(&self) -> f64 {
        (self.max.y - self.min.y) * self.scale
    }

    /// Pixel coordinates of a world point.
    pub fn px(&self, p: Point) -> (f64, f64) {
        (
            self.left + (p.x - self.min.x) * self.scale,
            self.top + (self.max.y - p.y) * self.scale,
        )
    }

    /// `transform` attribute that lets a group draw in world coordinates.
    pub fn world_transform(&self) -> String {
        format!(
            "transform=\"matrix({} 0 0 {} {} {})\"",
            num(self.scale),
            num(-self.scale),
            num(self.left - self.min.x * self.scale),
            num(self.top + self.max.y * self.scale)
        )
    }
}

/// `transform` attribute that lets a group (inside a world group) draw in a grid's frame, in
/// metres from the grid's lower-left corner.
pub fn frame_transform(geometry: &GridGeometry) -> String {
    let [x, y, yaw] = geometry.origin();
    let (s, c) = yaw.sin_cos();
    format!(
        "transform=\"matrix({} {} {} {} {} {})\"",
        fmt6(c),
        fmt6(s),
        fmt6(-s),
        fmt6(c),
        fmt6(x),
        fmt6(y)
    )
}

fn fmt6(v: f64) -> String {
    let mut s = format!("{v:.6}");
    while s.ends_with('0') {
        s.pop();
    }
    if s.ends_with('.') {
        s.pop();
    }
    if s == "-0" { "0".into() } else { s }
}

/// The map as an 8-bit greyscale PNG, first row at the top: free white, occupied dark grey,
/// unknown light grey.
pub fn map_png(map: &OccupancyGrid) -> Vec<u8> {
    let g = map.geometry();
    let (w, h) = (g.width(), g.height());
    let grey = map.image_pixels(|c| match c {
        Occupancy::Free => 255,
        Occupancy::Occupied => 60,
        Occupancy::Unknown => 200,
    });
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        // Writing to a Vec cannot fail for a well-formed buffer.
        if let Ok(mut writer) = enc.write_header() {
            let _ = writer.write_image_data(&grey);
        }
    }
    out
}

/// Draws the map (inside a world-coordinate group).
pub fn draw_map(svg: &mut Svg, map: &OccupancyGrid) {
    let g = map.geometry();
    let (w, h) = (g.width_m(), g.height_m());
    svg.open_group(&frame_transform(g));
    // The image's first row is the top: flip it into the y-up frame.
    svg.png_image(
        0.0,
        0.0,
        w,
        h,
        &map_png(map),
        &format!("transform=\"matrix(1 0 0 -1 0 {})\"", num(h)),
    );
    svg.close_group();
}

/// The heat colour of `f` in [0, 1]: pale yellow (0) → orange → dark red (1).
pub fn heat_colour(f: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [255.0, 255.0, 178.0],
        [254.0, 204.0, 92.0],
        [253.0, 141.0, 60.0],
        [240.0, 59.0, 32.0],
        [189.0, 0.0, 38.0],
    ];
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = f * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let u = x - k as f64;
    let mut c = [0u8; 3];
    for (ch, out) in c.iter_mut().enumerate() {
        *out = (STOPS[k][ch] + (STOPS[k + 1][ch] - STOPS[k][ch]) * u).round() as u8;
    }
    c
}

/// Draws one rectangle per observed cell (inside a world-coordinate group), coloured by
/// `rates[cell] / scale_max`.
pub fn draw_rates(
    svg: &mut Svg,
    geometry: &GridGeometry,
    rates: &[f64],
    observed: &[bool],
    scale_max: f64,
) {
    let cs = geometry.resolution();
    svg.open_group(&format!("{} opacity=\"0.8\"", frame_transform(geometry)));
    for k in 0..geometry.len() {
        if !observed[k] {
            continue;
        }
        let (i, j) = geometry.coords(k);
        let f = if scale_max > 0.0 {
            rates[k] / scale_max
        } else {
            0.0
        };
        svg.rect(
            i as f64 * cs,
            j as f64 * cs,
            cs,
            cs,
            &format!("fill=\"{}\"", rgb(heat_colour(f))),
        );
    }
    svg.close_group();
}

/// Draws a horizontal colour bar at `(x, y)` (pixels) labelled from 0 to `scale_max` events per
/// second (and per hour), inside a group `class="legend"`.
pub fn draw_legend(svg: &mut Svg, x: f64, y: f64, width: f64, scale_max: f64) {
    svg.open_group("class=\"legend\"");
    draw_colour_bar(svg, x, y, width, scale_max);
    svg.close_group();
}

fn draw_colour_bar(svg: &mut Svg, x: f64, y: f64, width: f64, scale_max: f64) {
    let steps = 20;
    let w = width / f64::from(steps);
    for k in 0..steps {
        let f = (f64::from(k) + 0.5) / f64::from(steps);
        svg.rect(
            x + f64::from(k) * w,
            y,
            w + 0.5,
            12.0,
            &format!("fill=\"{}\"", rgb(heat_colour(f))),
        );
    }
    svg.rect(
        x,
        y,
        width,
        12.0,
        "fill=\"none\" stroke=\"black\" stroke-width=\"0.5\"",
    );
    svg.text(x, y + 26.0, 11.0, "start", "0");
    svg.text(
        x + width,
        y + 26.0,
        11.0,
        "end",
        &format!("{} /s ({} /h)", sig(scale_max), sig(scale_max * 3600.0)),
    );
}

/// What the map's greys and the empty cells mean: swatches for "free, not observed" (white),
/// "occupied" and "unknown" from `(x, y)` (pixels) rightwards, inside a group
/// `class="legend"`. Returns the x after the last entry.
pub fn draw_map_key(svg: &mut Svg, x: f64, y: f64, unobserved: &str) -> f64 {
    svg.open_group("class=\"legend\"");
    let mut x = x;
    for (fill, text) in [
        ("white", unobserved),
        ("rgb(60,60,60)", "wall / occupied"),
        ("rgb(200,200,200)", "unknown"),
    ] {
        svg.rect(
            x,
            y,
            12.0,
            12.0,
            &format!("fill=\"{fill}\" stroke=\"black\" stroke-width=\"0.5\""),
        );
        svg.text(x + 16.0, y + 10.0, 11.0, "start", text);
        x += 28.0 + 6.0 * text.chars().count() as f64;
    }
    svg.close_group();
    x
}

/// Draws a scale bar (a round number of metres, about a sixth of the picture's width) whose
/// right end is at `right` and lower edge at `y` (pixels), inside a group `class="scale-bar"`.
pub fn draw_scale_bar(svg: &mut Svg, view: &View, right: f64, y: f64) {
    let target = view.width_px() / 6.0 / view.scale;
    let mag = 10f64.powf(target.log10().floor());
    let metres = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .rfind(|&m| m <= target)
        .unwrap_or(mag);
    let w = metres * view.scale;
    let x = right - w;
    svg.open_group("class=\"scale-bar\"");
    svg.rect(x, y - 5.0, w / 2.0, 5.0, "fill=\"black\"");
    svg.rect(
        x + w / 2.0,
        y - 5.0,
        w / 2.0,
        5.0,
        "fill=\"white\" stroke=\"black\" stroke-width=\"1\"",
    );
    svg.text(x, y - 8.0, 11.0, "middle", "0");
    svg.text(x + w, y - 8.0, 11.0, "end", &format!("{} m", num(metres)));
    svg.close_group();
}

/// A named point drawn on a map picture (a help location or a room).
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// The name written beside it.
    pub name: String,
    /// Where, in world coordinates.
    pub at: Point,
}

/// Draws `marks` as black diamonds with their names (picture coordinates), inside a group
/// `class="marks"`.
pub fn draw_marks(svg: &mut Svg, view: &View, marks: &[Mark]) {
    if marks.is_empty() {
        return;
    }
    svg.open_group("class=\"marks\"");
    for m in marks {
        let (x, y) = view.px(m.at);
        svg.raw(&format!(
            "<path d=\"M {} {} L {} {} L {} {} L {} {} Z\" fill=\"black\" stroke=\"white\" \
             stroke-width=\"1.5\"/>",
            num(x),
            num(y - 6.0),
            num(x + 6.0),
            num(y),
            num(x),
            num(y + 6.0),
            num(x - 6.0),
            num(y)
        ));
        let (tx, anchor) = mark_label(view, m);
        svg.raw(&format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"12\" font-weight=\"bold\" \
             text-anchor=\"{anchor}\" font-family=\"sans-serif\" stroke=\"white\" \
             stroke-width=\"3\" paint-order=\"stroke\">{}</text>",
            num(tx),
            num(y - 6.0),
            crate::svg::escape(&m.name)
        ));
    }
    svg.close_group();
}

/// Width in pixels of a mark's name (12 px bold).
fn mark_label_width(m: &Mark) -> f64 {
    7.5 * m.name.chars().count() as f64
}

/// Where a mark's name starts and its text anchor: right of the diamond, or left of it near the
/// right edge, so that it stays in the picture.
fn mark_label(view: &View, m: &Mark) -> (f64, &'static str) {
    let (x, _) = view.px(m.at);
    if x + 8.0 + mark_label_width(m) > view.left + view.width_px() {
        (x - 8.0, "end")
    } else {
        (x + 8.0, "start")
    }
}

/// The picture-space boxes `(x0, y0, x1, y1)` a mark's diamond and name cover (as
/// [`draw_marks`] writes them).
fn mark_boxes(view: &View, m: &Mark) -> [(f64, f64, f64, f64); 2] {
    let (x, y) = view.px(m.at);
    let w = mark_label_width(m);
    let (tx, anchor) = mark_label(view, m);
    let x0 = if anchor == "end" { tx - w } else { tx };
    [
        (x - 6.0, y - 6.0, x + 6.0, y + 6.0),
        (x0, y - 18.0, x0 + w, y - 2.0),
    ]
}

/// Writes room names centred on their points, in grey (picture coordinates), inside a group
/// `class="rooms"`. A name that would cover a mark of `avoid` (its diamond or its name) moves
/// down, or else up, by a line at a time (at most three).
pub fn draw_room_names(svg: &mut Svg, view: &View, rooms: &[Mark], avoid: &[Mark]) {
    if rooms.is_empty() {
        return;
    }
    let taken: Vec<(f64, f64, f64, f64)> = avoid.iter().flat_map(|m| mark_boxes(view, m)).collect();
    let clear = |x: f64, y: f64, w: f64| {
        let b = (x - w / 2.0, y - 9.0, x + w / 2.0, y + 2.0);
        taken
            .iter()
            .all(|t| b.2 < t.0 || t.2 < b.0 || b.3 < t.1 || t.3 < b.1)
    };
    svg.open_group("class=\"rooms\"");
    for m in rooms {
        let (x, y) = view.px(m.at);
        let w = 6.2 * m.name.chars().count() as f64;
        let base = y + 4.0;
        let y = [0.0, 13.0, -13.0, 26.0, -26.0, 39.0, -39.0]
            .iter()
            .map(|dy| base + dy)
            .find(|&ty| clear(x, ty, w))
            .unwrap_or(base);
        svg.raw(&format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"11\" font-style=\"italic\" \
             text-anchor=\"middle\" fill=\"#444444\" font-family=\"sans-serif\">{}</text>",
            num(x),
            num(y),
            crate::svg::escape(&m.name)
        ));
    }
    svg.close_group();
}

/// Three significant digits.
fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

/// Options of [`rate_heatmap`].
#[derive(Debug, Clone, PartialEq)]
pub struct HeatmapOptions {
    /// Title line above the picture.
    pub title: String,
    /// Pixels of the picture's larger side (default: 900).
    pub max_px: f64,
    /// Rate at the top of the colour scale; `None` uses the largest observed rate. Give the
    /// same value to every map of a set that is to be compared.
    pub scale_max: Option<f64>,
    /// Written under the colour bar's end (e.g. "one scale for the three hours").
    pub scale_note: String,
    /// Named points to mark on the map.
    pub marks: Vec<Mark>,
    /// Room names written (grey, unmarked) at the given points.
    pub rooms: Vec<Mark>,
}

impl Default for HeatmapOptions {
    fn default() -> Self {
        Self {
            title: String::new(),
            max_px: 900.0,
            scale_max: None,
            scale_note: String::new(),
            marks: Vec::new(),
            rooms: Vec::new(),
        }
    }
}

/// The largest rate of `bin` over the observed cells (what [`rate_heatmap`] puts at the top of
/// its scale when no `scale_max` is given).
pub fn largest_rate(model: &PeopleModel, bin: usize) -> f64 {
    let field = model.rate_field(bin);
    field
        .rates()
        .iter()
        .enumerate()
        .filter(|&(c, _)| model.is_observed(c, bin))
        .map(|(_, &r)| r)
        .fold(0.0, f64::max)
}

/// An SVG heat map of the rates of `bin` over `map` (or over the model's grid alone).
///
/// # Panics
/// If `bin` is out of range.
pub fn rate_heatmap(
    map: Option<&OccupancyGrid>,
    model: &PeopleModel,
    bin: usize,
    options: &HeatmapOptions,
) -> String {
    let g = model.geometry();
    let (mut min, mut max) = g.world_bounds();
    if let Some(m) = map {
        let (a, b) = m.geometry().world_bounds();
        min = Point::new(min.x.min(a.x), min.y.min(a.y));
        max = Point::new(max.x.max(b.x), max.y.max(b.y));
    }
    let (left, top) = (10.0, 34.0);
    let view = View::fit(min, max, options.max_px, left, top);
    let mut svg = Svg::new(view.width_px() + 2.0 * left, view.height_px() + top + 78.0);
    svg.rect(0.0, 0.0, svg.width(), svg.height(), "fill=\"white\"");
    svg.text(left, 22.0, 14.0, "start", &options.title);
    let observed: Vec<bool> = (0..g.len()).map(|c| model.is_observed(c, bin)).collect();
    let field = model.rate_field(bin);
    let scale_max = options
        .scale_max
        .unwrap_or_else(|| largest_rate(model, bin));
    svg.open_group(&view.world_transform());
    if let Some(m) = map {
        draw_map(&mut svg, m);
    }
    draw_rates(&mut svg, g, field.rates(), &observed, scale_max);
    // The model grid's outline.
    let corners: Vec<(f64, f64)> = g
        .corners()
        .iter()
        .chain(std::iter::once(&g.corners()[0]))
        .map(|p| (p.x, p.y))
        .collect();
    let mut style = String::new();
    let _ = write!(
        style,
        "stroke=\"rgb(70,70,200)\" stroke-width=\"{}\"",
        num(1.0 / view.scale)
    );
    svg.polyline(&corners, &style);
    svg.close_group();
    draw_room_names(&mut svg, &view, &options.rooms, &options.marks);
    draw_marks(&mut svg, &view, &options.marks);
    let n_obs = observed.iter().filter(|&&o| o).count();
    let y = top + view.height_px() + 12.0;
    let bar = 240.0_f64.min(view.width_px() * 0.45);
    svg.open_group("class=\"legend\"");
    draw_colour_bar(&mut svg, left, y, bar, scale_max);
    if !options.scale_note.is_empty() {
        svg.text(left, y + 40.0, 11.0, "start", &options.scale_note);
    }
    svg.close_group();
    draw_scale_bar(&mut svg, &view, left + view.width_px(), y + 12.0);
    svg.text(
        left + view.width_px(),
        y + 40.0,
        11.0,
        "end",
        &format!(
            "{n_obs} of {} cells observed; blue line: model grid",
            g.len()
        ),
    );
    draw_map_key(&mut svg, left, y + 50.0, "free, not observed");
    svg.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use person_search_core::model::ModelParams;

    #[test]
    fn colours_and_sig() {
        assert_eq!(heat_colour(0.0), [255, 255, 178]);
        assert_eq!(heat_colour(1.0), [189, 0, 38]);
        assert_eq!(heat_colour(f64::NAN), [255, 255, 178]);
        assert_eq!(sig(0.012_345), "0.0123");
        assert_eq!(sig(44.44), "44.4");
        assert_eq!(sig(0.0), "0");
    }

    #[test]
    fn heatmap_draws_observed_cells_only_and_is_deterministic() {
        let mg = GridGeometry::new(40, 20, 0.25, [1.0, 2.0, 0.3]).unwrap();
        let mut cells = vec![Occupancy::Free; 800];
        cells[0] = Occupancy::Occupied;
        let map = OccupancyGrid::from_cells(mg, cells).unwrap();
        let mut model = PeopleModel::over_map(&map, &ModelParams::default()).unwrap();
        model.observe(3, 5, 600.0, 20.0);
        model.observe(7, 5, 600.0, 0.0);
        let opts = HeatmapOptions {
            title: "bin 5".into(),
            ..HeatmapOptions::default()
        };
        let a = rate_heatmap(Some(&map), &model, 5, &opts);
        let b = rate_heatmap(Some(&map), &model, 5, &opts);
        assert_eq!(a, b);
        // Two cells + the white background + 20 legend steps + the legend frame + the scale
        // bar's two halves + the map key's three swatches.
        assert_eq!(a.matches("<rect").count(), 2 + 1 + 20 + 1 + 2 + 3);
        assert!(a.contains("data:image/png;base64,iVBORw0KGgo"));
        assert!(a.contains(&rgb(heat_colour(1.0))));
        assert!(a.contains(">2 of 50 cells observed; blue line: model grid<"));
        assert!(a.contains("class=\"scale-bar\"") && a.contains(">free, not observed<"));
        // The 10 m × 5 m map: a scale bar of 1 m (about a sixth of the width, rounded down).
        assert!(a.contains(">1 m<"), "{a}");
        // A given scale maximum is used as is (shared between maps), marks are drawn.
        let shared = rate_heatmap(
            Some(&map),
            &model,
            5,
            &HeatmapOptions {
                scale_max: Some(1.0),
                marks: vec![Mark {
                    name: "stor".into(),
                    at: Point::new(3.0, 3.0),
                }],
                ..HeatmapOptions::default()
            },
        );
        assert!(shared.contains(">1.00 /s (3600 /h)<"), "{shared}");
        assert!(shared.contains(">stor</text>"));
        let none = rate_heatmap(None, &model, 0, &HeatmapOptions::default());
        assert!(!none.contains("<image"));
    }
}
