//! The picture of a plan (`plan.svg`): the map, the rate heat map of the plan's time bin, the
//! sampled places, the searched route, the waits (crossed circles of the detection radius) and
//! the help location, in the style of the paper's Fig. 7.

use person_search_core::grid::OccupancyGrid;
use person_search_core::model::RateField;
use person_search_core::planner::{Plan, Step};

use crate::heatmap::{View, draw_legend, draw_map, draw_map_key, draw_rates, draw_scale_bar};
use crate::svg::{Svg, num};

/// Colour of a strategy in every figure (the paper's palette order).
pub fn strategy_colour(id: &str) -> &'static str {
    match id {
        "psbt" => "#00509b",
        "psbt-exact" => "#4dbeee",
        "gm" => "#e77b29",
        "gc" => "#8c564b",
        "rnd" => "#7e2f8e",
        "w" => "#77ac30",
        "nw" => "#c82820",
        "psbt-opt" => "#1a1a1a",
        _ => "#555555",
    }
}

/// Options of [`plan_picture`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlanPictureOptions {
    /// Title line.
    pub title: String,
    /// Pixels of the larger side (default: 900).
    pub max_px: f64,
    /// Detection radius drawn around waits, in metres (default: 2).
    pub detection_radius: f64,
    /// The strategy's name as the other figures write it (default: its id).
    pub label: String,
}

impl Default for PlanPictureOptions {
    fn default() -> Self {
        Self {
            title: String::new(),
            max_px: 900.0,
            detection_radius: 2.0,
            label: String::new(),
        }
    }
}

/// The SVG picture of `plan` over `map`, with the heat map of `rates` (cells with `observed`
/// true are drawn).
pub fn plan_picture(
    map: &OccupancyGrid,
    rates: &RateField,
    observed: &[bool],
    plan: &Plan,
    options: &PlanPictureOptions,
) -> String {
    let (min, max) = map.geometry().world_bounds();
    let (left, top) = (10.0, 34.0);
    let view = View::fit(min, max, options.max_px, left, top);
    let mut svg = Svg::new(view.width_px() + 2.0 * left, view.height_px() + top + 100.0);
    svg.rect(0.0, 0.0, svg.width(), svg.height(), "fill=\"white\"");
    svg.text(left, 22.0, 14.0, "start", &options.title);
    let largest = rates.rates().iter().copied().fold(0.0, f64::max);
    let colour = strategy_colour(plan.strategy.id());
    let px_m = 1.0 / view.scale;

    svg.open_group(&view.world_transform());
    draw_map(&mut svg, map);
    draw_rates(&mut svg, rates.geometry(), rates.rates(), observed, largest);
    // The route: every search's path, in order.
    for step in &plan.tree.steps {
        if let Step::Search { from, to } = *step {
            let pts: Vec<(f64, f64)> = plan
                .actions
                .path(from, to)
                .iter()
                .map(|p| (p.x, p.y))
                .collect();
            svg.polyline(
                &pts,
                &format!(
                    "stroke=\"{colour}\" stroke-width=\"{}\" \
                     stroke-linejoin=\"round\" stroke-linecap=\"round\"",
                    num(3.0 * px_m)
                ),
            );
        }
    }
    // Waits: the detection disc, crossed.
    for step in &plan.tree.steps {
        if let Step::Wait { place } = *step {
            let p = plan.actions.places[place].point;
            let r = options.detection_radius;
            svg.circle(
                p.x,
                p.y,
                r,
                &format!(
                    "fill=\"{colour}\" fill-opacity=\"0.12\" stroke=\"{colour}\" \
                     stroke-width=\"{}\"",
                    num(2.0 * px_m)
                ),
            );
            let d = r * std::f64::consts::FRAC_1_SQRT_2;
            let style = format!("stroke=\"{colour}\" stroke-width=\"{}\"", num(2.0 * px_m));
            svg.line((p.x - d, p.y - d), (p.x + d, p.y + d), &style);
            svg.line((p.x - d, p.y + d), (p.x + d, p.y - d), &style);
        }
    }
    svg.close_group();

    // Places and labels in picture coordinates (text must not be mirrored). Places the tree
    // visits (searched to or waited at) are filled; sampled places it does not use are hollow
    // grey.
    let used: Vec<bool> = (0..plan.actions.places.len())
        .map(|k| {
            plan.tree.steps.iter().any(|s| match *s {
                Step::Wait { place } => place == k,
                Step::Search { from, to } => from == k || to == k,
            })
        })
        .collect();
    let points: Vec<(f64, f64)> = plan
        .actions
        .places
        .iter()
        .map(|p| view.px(p.point))
        .collect();
    let names: Vec<&str> = plan.actions.places.iter().map(|p| p.id.as_str()).collect();
    let labels = label_positions(&points, &names);
    for (k, place) in plan.actions.places.iter().enumerate() {
        let (x, y) = points[k];
        let (tx, ty, anchor) = labels[k];
        if k == 0 {
            help_marker(&mut svg, x, y);
        } else if used[k] {
            svg.circle(
                x,
                y,
                5.0,
                &format!("fill=\"{colour}\" stroke=\"white\" stroke-width=\"1.5\""),
            );
        } else {
            svg.circle(x, y, 4.0, UNUSED_STYLE);
        }
        svg.raw(&format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"12\" text-anchor=\"{anchor}\" \
             font-family=\"sans-serif\" fill=\"{}\" stroke=\"white\" stroke-width=\"3\" \
             paint-order=\"stroke\">{}</text>",
            num(tx),
            num(ty),
            if k == 0 || used[k] {
                "black"
            } else {
                "#777777"
            },
            crate::svg::escape(&place.id)
        ));
    }
    let y = top + view.height_px() + 12.0;
    draw_legend(
        &mut svg,
        left,
        y,
        240.0_f64.min(view.width_px() * 0.45),
        largest,
    );
    draw_scale_bar(&mut svg, &view, left + view.width_px(), y + 12.0);
    let order: Vec<&str> = plan
        .tree
        .steps
        .iter()
        .map(|s| match *s {
            Step::Wait { .. } => "wait",
            Step::Search { .. } => "search",
        })
        .collect();
    svg.text(
        left + view.width_px(),
        y + 34.0,
        11.0,
        "end",
        &format!(
            "{}: {} ({} steps), then return",
            if options.label.is_empty() {
                plan.strategy.id()
            } else {
                &options.label
            },
            order.join(", "),
            order.len()
        ),
    );
    // What the marks mean.
    let ly = y + 50.0;
    svg.open_group("class=\"legend\"");
    let mut x = left;
    let entry = |svg: &mut Svg, x: &mut f64, text: &str, swatch: &dyn Fn(&mut Svg, f64)| {
        swatch(svg, *x);
        svg.text(*x + 26.0, ly + 4.0, 11.0, "start", text);
        *x += 36.0 + 6.0 * text.chars().count() as f64;
    };
    entry(&mut svg, &mut x, "help location", &|svg, x| {
        help_marker(svg, x + 10.0, ly);
    });
    entry(&mut svg, &mut x, "search path", &|svg, x| {
        svg.line(
            (x, ly),
            (x + 22.0, ly),
            &format!("stroke=\"{colour}\" stroke-width=\"3\" stroke-linecap=\"round\""),
        );
    });
    let wait_text = format!(
        "wait: crossed disc of the detection radius r = {} m",
        options.detection_radius
    );
    entry(&mut svg, &mut x, &wait_text, &|svg, x| {
        let (cx, r) = (x + 10.0, 8.0);
        svg.circle(
            cx,
            ly,
            r,
            &format!(
                "fill=\"{colour}\" fill-opacity=\"0.12\" stroke=\"{colour}\" stroke-width=\"1.5\""
            ),
        );
        let d = r * std::f64::consts::FRAC_1_SQRT_2;
        let st = format!("stroke=\"{colour}\" stroke-width=\"1.5\"");
        svg.line((cx - d, ly - d), (cx + d, ly + d), &st);
        svg.line((cx - d, ly + d), (cx + d, ly - d), &st);
    });
    entry(&mut svg, &mut x, "place visited", &|svg, x| {
        svg.circle(
            x + 10.0,
            ly,
            5.0,
            &format!("fill=\"{colour}\" stroke=\"white\" stroke-width=\"1.5\""),
        );
    });
    entry(&mut svg, &mut x, "sampled, not used", &|svg, x| {
        svg.circle(x + 10.0, ly, 4.0, UNUSED_STYLE);
    });
    svg.close_group();
    draw_map_key(&mut svg, left, ly + 18.0, "free, not observed");
    svg.finish()
}

const UNUSED_STYLE: &str = "fill=\"white\" stroke=\"#777777\" stroke-width=\"1.5\"";

/// The help location's black square centred at `(x, y)` pixels.
fn help_marker(svg: &mut Svg, x: f64, y: f64) {
    svg.rect(
        x - 6.0,
        y - 6.0,
        12.0,
        12.0,
        "fill=\"black\" stroke=\"white\" stroke-width=\"1.5\"",
    );
}

/// Where the labels of markers at `points` (picture coordinates, 6 px markers) go: each to the
/// first of four corners beside its marker whose text box (12 px text, 7 px per character)
/// covers no marker and no label placed before it, else to the first corner. Returns
/// `(x, y, text-anchor)` per point.
fn label_positions(points: &[(f64, f64)], names: &[&str]) -> Vec<(f64, f64, &'static str)> {
    type Box4 = (f64, f64, f64, f64);
    let overlaps = |a: &Box4, b: &Box4| a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3;
    let markers: Vec<Box4> = points
        .iter()
        .map(|&(x, y)| (x - 6.0, y - 6.0, x + 6.0, y + 6.0))
        .collect();
    let mut placed: Vec<Box4> = Vec::new();
    let mut out = Vec::with_capacity(points.len());
    for (&(x, y), name) in points.iter().zip(names) {
        let w = 7.0 * name.chars().count() as f64;
        let corners = [
            (x + 8.0, y - 8.0, "start"),
            (x + 8.0, y + 16.0, "start"),
            (x - 8.0, y - 8.0, "end"),
            (x - 8.0, y + 16.0, "end"),
        ];
        let bbox = |&(tx, ty, anchor): &(f64, f64, &str)| {
            let x0 = if anchor == "end" { tx - w } else { tx };
            (x0, ty - 11.0, x0 + w, ty + 2.0)
        };
        let chosen = corners
            .iter()
            .find(|c| {
                let b = bbox(c);
                markers.iter().chain(&placed).all(|m| !overlaps(&b, m))
            })
            .copied()
            .unwrap_or(corners[0]);
        placed.push(bbox(&chosen));
        out.push(chosen);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::label_positions;

    #[test]
    fn labels_of_close_markers_do_not_overlap() {
        // P0 and P6 12 px apart on one row (as on the ATC map), P4 alone far away.
        let l = label_positions(
            &[(100.0, 100.0), (112.0, 100.0), (300.0, 50.0)],
            &["P0", "P6", "P4"],
        );
        assert_eq!(l[0], (108.0, 92.0, "start"));
        // P6's first corner would cover P0's label: the one below it is free.
        assert_eq!(l[1], (120.0, 116.0, "start"));
        assert_eq!(l[2], (308.0, 42.0, "start"));
        // Boxed in on every side, a label keeps the first corner.
        let ring: Vec<(f64, f64)> = [
            (0.0, 0.0),
            (14.0, -8.0),
            (14.0, 16.0),
            (-14.0, -8.0),
            (-14.0, 16.0),
        ]
        .iter()
        .map(|&(dx, dy)| (200.0 + dx, 200.0 + dy))
        .collect();
        let l = label_positions(&ring, &["A", "B", "C", "D", "E"]);
        assert_eq!(l[0], (208.0, 192.0, "start"));
    }
}
