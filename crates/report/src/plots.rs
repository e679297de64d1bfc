//! Box plots (the paper's Fig. 5, 6, 8 and 9) as deterministic SVG.
//!
//! A plot has categories along x (e.g. the times 20, 40, …, 140 s, or help locations) and, in
//! each category, one box per series (strategy), side by side in the series' colour: the box
//! spans the quartiles, the line is the median, the whiskers reach the most extreme values
//! within 1.5 IQR, and the values beyond are drawn as small circles.

use person_search_core::stats::Summary;

use crate::svg::{Svg, escape, num};

/// One series: a label, a colour and one sample per category (may be empty).
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSeries {
    /// Legend label.
    pub label: String,
    /// CSS colour.
    pub colour: String,
    /// Samples, one per category.
    pub samples: Vec<Vec<f64>>,
}

/// Options of [`box_plot`].
#[derive(Debug, Clone, PartialEq)]
pub struct BoxPlotOptions {
    /// Title line.
    pub title: String,
    /// Category labels along x.
    pub categories: Vec<String>,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// y range; `None` fits the data (from 0).
    pub y_range: Option<(f64, f64)>,
    /// Picture width in pixels (default: 900).
    pub width: f64,
    /// Picture height in pixels (default: 420).
    pub height: f64,
}

impl Default for BoxPlotOptions {
    fn default() -> Self {
        Self {
            title: String::new(),
            categories: Vec::new(),
            x_label: String::new(),
            y_label: String::new(),
            y_range: None,
            width: 900.0,
            height: 420.0,
        }
    }
}

/// "Nice" tick spacing for a range.
fn tick_step(span: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let nice = if f < 1.5 {
        1.0
    } else if f < 3.0 {
        2.0
    } else if f < 7.0 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

fn label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.decimals$}")
}

/// The SVG of a box plot.
pub fn box_plot(series: &[BoxSeries], options: &BoxPlotOptions) -> String {
    let (w, h) = (options.width, options.height);
    let (left, right, top, bottom) = (62.0, 16.0, 40.0, 78.0);
    let pw = w - left - right;
    let ph = h - top - bottom;
    let (y0, y1) = options.y_range.unwrap_or_else(|| {
        let max = series
            .iter()
            .flat_map(|s| s.samples.iter().flatten())
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        (0.0, if max > 0.0 { max * 1.05 } else { 1.0 })
    });
    let span = (y1 - y0).max(1e-12);
    let y_px = |v: f64| top + ph - (v.clamp(y0, y1) - y0) / span * ph;
    let mut svg = Svg::new(w, h);
    svg.rect(0.0, 0.0, w, h, "fill=\"white\"");
    svg.text(left, 22.0, 14.0, "start", &options.title);
    // Grid and y ticks.
    let step = tick_step(span);
    let mut t = (y0 / step).ceil() * step;
    while t <= y1 + 1e-9 * span {
        let y = y_px(t);
        svg.line(
            (left, y),
            (left + pw, y),
            "stroke=\"#dddddd\" stroke-width=\"1\"",
        );
        svg.text(left - 6.0, y + 4.0, 11.0, "end", &label(t, step));
        t += step;
    }
    svg.rect(
        left,
        top,
        pw,
        ph,
        "fill=\"none\" stroke=\"#555555\" stroke-width=\"1\"",
    );
    // Boxes.
    let nc = options.categories.len().max(1);
    let ns = series.len().max(1);
    let cw = pw / nc as f64;
    let bw = (cw * 0.8 / ns as f64).min(40.0);
    for (c, cat) in options.categories.iter().enumerate() {
        let cx = left + cw * (c as f64 + 0.5);
        svg.text(cx, top + ph + 16.0, 11.0, "middle", cat);
        for (k, s) in series.iter().enumerate() {
            let Some(st) = s.samples.get(c).and_then(|v| Summary::of(v)) else {
                continue;
            };
            let x = cx + (k as f64 - (ns as f64 - 1.0) / 2.0) * bw;
            let half = bw * 0.4;
            let col = &s.colour;
            let line = format!("stroke=\"{col}\" stroke-width=\"1.2\"");
            svg.line((x, y_px(st.whisker_low)), (x, y_px(st.q1)), &line);
            svg.line((x, y_px(st.q3)), (x, y_px(st.whisker_high)), &line);
            svg.line(
                (x - half / 2.0, y_px(st.whisker_low)),
                (x + half / 2.0, y_px(st.whisker_low)),
                &line,
            );
            svg.line(
                (x - half / 2.0, y_px(st.whisker_high)),
                (x + half / 2.0, y_px(st.whisker_high)),
                &line,
            );
            let (ya, yb) = (y_px(st.q3), y_px(st.q1));
            svg.rect(
                x - half,
                ya,
                2.0 * half,
                (yb - ya).max(0.5),
                &format!(
                    "fill=\"{col}\" fill-opacity=\"0.35\" stroke=\"{col}\" stroke-width=\"1.2\""
                ),
            );
            svg.line(
                (x - half, y_px(st.median)),
                (x + half, y_px(st.median)),
                &format!("stroke=\"{col}\" stroke-width=\"2.4\""),
            );
            if let Some(v) = s.samples.get(c) {
                for &o in v
                    .iter()
                    .filter(|&&o| o < st.whisker_low || o > st.whisker_high)
                {
                    svg.circle(
                        x,
                        y_px(o),
                        1.8,
                        &format!("fill=\"none\" stroke=\"{col}\" stroke-width=\"0.8\""),
                    );
                }
            }
        }
    }
    // Axis labels and legend.
    svg.text(
        left + pw / 2.0,
        top + ph + 34.0,
        12.0,
        "middle",
        &options.x_label,
    );
    svg.raw(&format!(
        "<text x=\"16\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\" \
         transform=\"rotate(-90 16 {})\" font-family=\"sans-serif\">{}</text>",
        num(top + ph / 2.0),
        num(top + ph / 2.0),
        escape(&options.y_label)
    ));
    let mut lx = left;
    let ly = h - 18.0;
    for s in series {
        svg.rect(
            lx,
            ly - 9.0,
            12.0,
            12.0,
            &format!(
                "fill=\"{}\" fill-opacity=\"0.6\" stroke=\"{}\"",
                s.colour, s.colour
            ),
        );
        svg.text(lx + 16.0, ly + 1.0, 12.0, "start", &s.label);
        lx += 24.0 + 7.5 * s.label.chars().count() as f64;
    }
    svg.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_plot_is_deterministic_and_well_formed() {
        let series = vec![
            BoxSeries {
                label: "psbt".into(),
                colour: "#00509b".into(),
                samples: vec![vec![0.1, 0.2, 0.3, 0.9], vec![0.5; 3]],
            },
            BoxSeries {
                label: "w <&>".into(),
                colour: "#77ac30".into(),
                samples: vec![vec![], vec![0.2, 0.4]],
            },
        ];
        let opts = BoxPlotOptions {
            title: "p_s".into(),
            categories: vec!["20 s".into(), "40 s".into()],
            y_range: Some((0.0, 1.0)),
            ..BoxPlotOptions::default()
        };
        let a = box_plot(&series, &opts);
        assert_eq!(a, box_plot(&series, &opts));
        assert!(a.starts_with("<svg") && a.trim_end().ends_with("</svg>"));
        assert!(a.contains("w &lt;&amp;&gt;"));
        // Three non-empty boxes → three filled rectangles with the box style.
        assert_eq!(a.matches("fill-opacity=\"0.35\"").count(), 3);
        assert_eq!(tick_step(1.0), 0.2);
        let l = line_plot(
            &[LineSeries {
                label: "dtmc".into(),
                colour: "#00509b".into(),
                dashed: true,
                x: vec![0.0, 100.0, 200.0],
                y: vec![0.0, 0.5, 0.9],
            }],
            &opts,
        );
        assert!(l.contains("stroke-dasharray") && l.trim_end().ends_with("</svg>"));
        assert_eq!(
            l,
            line_plot(
                &[LineSeries {
                    label: "dtmc".into(),
                    colour: "#00509b".into(),
                    dashed: true,
                    x: vec![0.0, 100.0, 200.0],
                    y: vec![0.0, 0.5, 0.9],
                }],
                &opts
            )
        );
        assert_eq!(tick_step(300.0), 50.0);
    }
}

/// One curve of a line plot.
#[derive(Debug, Clone, PartialEq)]
pub struct LineSeries {
    /// Legend label.
    pub label: String,
    /// CSS colour.
    pub colour: String,
    /// Dashed line (e.g. the exact curve next to the prediction).
    pub dashed: bool,
    /// x values.
    pub x: Vec<f64>,
    /// y values.
    pub y: Vec<f64>,
}

/// The SVG of a line plot with a legend (axes from 0; `options.categories` is unused).
pub fn line_plot(series: &[LineSeries], options: &BoxPlotOptions) -> String {
    let (w, h) = (options.width, options.height);
    let (left, right, top, bottom) = (62.0, 16.0, 40.0, 78.0);
    let pw = w - left - right;
    let ph = h - top - bottom;
    let x_max = series
        .iter()
        .flat_map(|s| s.x.iter())
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        .max(1e-9);
    let (y0, y1) = options.y_range.unwrap_or_else(|| {
        let m = series
            .iter()
            .flat_map(|s| s.y.iter())
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        (0.0, if m > 0.0 { m * 1.05 } else { 1.0 })
    });
    let span = (y1 - y0).max(1e-12);
    let px = |x: f64, y: f64| {
        (
            left + x / x_max * pw,
            top + ph - (y.clamp(y0, y1) - y0) / span * ph,
        )
    };
    let mut svg = Svg::new(w, h);
    svg.rect(0.0, 0.0, w, h, "fill=\"white\"");
    svg.text(left, 22.0, 14.0, "start", &options.title);
    let ys = tick_step(span);
    let mut t = (y0 / ys).ceil() * ys;
    while t <= y1 + 1e-9 * span {
        let (_, y) = px(0.0, t);
        svg.line(
            (left, y),
            (left + pw, y),
            "stroke=\"#dddddd\" stroke-width=\"1\"",
        );
        svg.text(left - 6.0, y + 4.0, 11.0, "end", &label(t, ys));
        t += ys;
    }
    let xs = tick_step(x_max);
    let mut t = 0.0;
    while t <= x_max + 1e-9 * x_max {
        let (x, _) = px(t, y0);
        svg.line(
            (x, top + ph),
            (x, top + ph + 4.0),
            "stroke=\"#555555\" stroke-width=\"1\"",
        );
        svg.text(x, top + ph + 16.0, 11.0, "middle", &label(t, xs));
        t += xs;
    }
    svg.rect(
        left,
        top,
        pw,
        ph,
        "fill=\"none\" stroke=\"#555555\" stroke-width=\"1\"",
    );
    for s in series {
        let pts: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .map(|(&a, &b)| px(a, b))
                .collect();
        let dash = if s.dashed {
            " stroke-dasharray=\"6 4\""
        } else {
            ""
        };
        svg.polyline(
            &pts,
            &format!("stroke=\"{}\" stroke-width=\"2\"{dash}", s.colour),
        );
    }
    svg.text(
        left + pw / 2.0,
        top + ph + 34.0,
        12.0,
        "middle",
        &options.x_label,
    );
    svg.raw(&format!(
        "<text x=\"16\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\" \
         transform=\"rotate(-90 16 {})\" font-family=\"sans-serif\">{}</text>",
        num(top + ph / 2.0),
        num(top + ph / 2.0),
        escape(&options.y_label)
    ));
    let mut lx = left;
    let ly = h - 18.0;
    for s in series {
        let dash = if s.dashed {
            " stroke-dasharray=\"6 4\""
        } else {
            ""
        };
        svg.line(
            (lx, ly - 3.0),
            (lx + 22.0, ly - 3.0),
            &format!("stroke=\"{}\" stroke-width=\"2\"{dash}", s.colour),
        );
        svg.text(lx + 26.0, ly + 1.0, 12.0, "start", &s.label);
        lx += 36.0 + 7.0 * s.label.chars().count() as f64;
    }
    svg.finish()
}
