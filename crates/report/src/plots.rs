//! Box plots (the paper's Fig. 5, 6, 8 and 9), line plots and reliability diagrams as
//! deterministic SVG.
//!
//! A plot has categories along x (e.g. the times 20, 40, …, 140 s, or help locations) and, in
//! each category, one box per series (strategy), side by side in the series' colour: the box
//! spans the quartiles, the line is the median, the whiskers reach the most extreme values
//! within 1.5 IQR, and the values beyond are drawn as small circles.
//!
//! A reliability diagram ([`reliability_plot`]) puts each bin's mean predicted probability on
//! x and its realised frequency on y, with the bin's interval as whiskers, the number of runs
//! next to each point, and the diagonal of perfect calibration.

use person_search_core::stats::ReliabilityBin;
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

/// The common canvas of both plots: white background, title, plot area with a y grid and
/// ticks, axis labels, and a legend row at the bottom.
struct Frame {
    svg: Svg,
    left: f64,
    top: f64,
    pw: f64,
    ph: f64,
    y0: f64,
    y1: f64,
    legend_x: f64,
}

impl Frame {
    const LEFT: f64 = 62.0;
    const RIGHT: f64 = 16.0;
    const TOP: f64 = 40.0;
    const BOTTOM: f64 = 78.0;

    /// A canvas for `options` over its y range (or from 0 to just above `data_max`).
    fn new(options: &BoxPlotOptions, data_max: f64) -> Self {
        let (w, h) = (options.width, options.height);
        let (y0, y1) = options
            .y_range
            .unwrap_or((0.0, if data_max > 0.0 { data_max * 1.05 } else { 1.0 }));
        let mut svg = Svg::new(w, h);
        svg.rect(0.0, 0.0, w, h, "fill=\"white\"");
        svg.text(Self::LEFT, 22.0, 14.0, "start", &options.title);
        let mut f = Self {
            svg,
            left: Self::LEFT,
            top: Self::TOP,
            pw: w - Self::LEFT - Self::RIGHT,
            ph: h - Self::TOP - Self::BOTTOM,
            y0,
            y1,
            legend_x: Self::LEFT,
        };
        f.y_grid();
        f
    }

    fn span(&self) -> f64 {
        (self.y1 - self.y0).max(1e-12)
    }

    /// Pixel row of a y value (clamped to the range).
    fn y_px(&self, v: f64) -> f64 {
        self.top + self.ph - (v.clamp(self.y0, self.y1) - self.y0) / self.span() * self.ph
    }

    fn y_grid(&mut self) {
        let span = self.span();
        let step = tick_step(span);
        let mut t = (self.y0 / step).ceil() * step;
        while t <= self.y1 + 1e-9 * span {
            let y = self.y_px(t);
            self.svg.line(
                (self.left, y),
                (self.left + self.pw, y),
                "stroke=\"#dddddd\" stroke-width=\"1\"",
            );
            self.svg
                .text(self.left - 6.0, y + 4.0, 11.0, "end", &label(t, step));
            t += step;
        }
        self.svg.rect(
            self.left,
            self.top,
            self.pw,
            self.ph,
            "fill=\"none\" stroke=\"#555555\" stroke-width=\"1\"",
        );
    }

    /// Adds a legend entry; `swatch(svg, x, y)` draws its marker in a 22 × 12 box.
    fn legend(&mut self, text: &str, swatch: impl FnOnce(&mut Svg, f64, f64)) {
        let y = self.svg.height() - 18.0;
        swatch(&mut self.svg, self.legend_x, y);
        self.svg
            .text(self.legend_x + 26.0, y + 1.0, 12.0, "start", text);
        self.legend_x += 36.0 + 7.0 * text.chars().count() as f64;
    }

    /// Axis labels, then the document.
    fn finish(mut self, options: &BoxPlotOptions) -> String {
        let (l, t, pw, ph) = (self.left, self.top, self.pw, self.ph);
        self.svg.text(
            l + pw / 2.0,
            t + ph + 34.0,
            12.0,
            "middle",
            &options.x_label,
        );
        self.svg.raw(&format!(
            "<text x=\"16\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\" \
             transform=\"rotate(-90 16 {})\" font-family=\"sans-serif\">{}</text>",
            num(t + ph / 2.0),
            num(t + ph / 2.0),
            escape(&options.y_label)
        ));
        self.svg.finish()
    }
}

/// The SVG of a box plot.
pub fn box_plot(series: &[BoxSeries], options: &BoxPlotOptions) -> String {
    let data_max = series
        .iter()
        .flat_map(|s| s.samples.iter().flatten())
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let mut f = Frame::new(options, data_max);
    let nc = options.categories.len().max(1);
    let ns = series.len().max(1);
    let cw = f.pw / nc as f64;
    let bw = (cw * 0.8 / ns as f64).min(40.0);
    for (c, cat) in options.categories.iter().enumerate() {
        let cx = f.left + cw * (c as f64 + 0.5);
        f.svg.text(cx, f.top + f.ph + 16.0, 11.0, "middle", cat);
        for (k, s) in series.iter().enumerate() {
            let Some(values) = s.samples.get(c) else {
                continue;
            };
            let Some(st) = Summary::of(values) else {
                continue;
            };
            let x = cx + (k as f64 - (ns as f64 - 1.0) / 2.0) * bw;
            draw_box(&mut f, x, bw * 0.4, &st, &s.colour, values);
        }
    }
    for s in series {
        f.legend(&s.label, |svg, x, y| {
            svg.rect(
                x,
                y - 9.0,
                12.0,
                12.0,
                &format!(
                    "fill=\"{}\" fill-opacity=\"0.6\" stroke=\"{}\"",
                    s.colour, s.colour
                ),
            );
        });
    }
    f.finish(options)
}

/// One box (quartiles, median, whiskers, outliers) centred at `x`, `half` pixels wide each side.
fn draw_box(f: &mut Frame, x: f64, half: f64, st: &Summary, col: &str, values: &[f64]) {
    let line = format!("stroke=\"{col}\" stroke-width=\"1.2\"");
    let (lo, q1, med, q3, hi) = (
        f.y_px(st.whisker_low),
        f.y_px(st.q1),
        f.y_px(st.median),
        f.y_px(st.q3),
        f.y_px(st.whisker_high),
    );
    f.svg.line((x, lo), (x, q1), &line);
    f.svg.line((x, q3), (x, hi), &line);
    f.svg
        .line((x - half / 2.0, lo), (x + half / 2.0, lo), &line);
    f.svg
        .line((x - half / 2.0, hi), (x + half / 2.0, hi), &line);
    f.svg.rect(
        x - half,
        q3,
        2.0 * half,
        (q1 - q3).max(0.5),
        &format!("fill=\"{col}\" fill-opacity=\"0.35\" stroke=\"{col}\" stroke-width=\"1.2\""),
    );
    f.svg.line(
        (x - half, med),
        (x + half, med),
        &format!("stroke=\"{col}\" stroke-width=\"2.4\""),
    );
    for &o in values
        .iter()
        .filter(|&&o| o < st.whisker_low || o > st.whisker_high)
    {
        let y = f.y_px(o);
        f.svg.circle(
            x,
            y,
            1.8,
            &format!("fill=\"none\" stroke=\"{col}\" stroke-width=\"0.8\""),
        );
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

/// The SVG of a line plot with a legend (x from 0; `options.categories` is unused).
pub fn line_plot(series: &[LineSeries], options: &BoxPlotOptions) -> String {
    let finite_max =
        |it: &mut dyn Iterator<Item = f64>| it.filter(|x| x.is_finite()).fold(0.0, f64::max);
    let x_max = finite_max(&mut series.iter().flat_map(|s| s.x.iter().copied())).max(1e-9);
    let y_max = finite_max(&mut series.iter().flat_map(|s| s.y.iter().copied()));
    let mut f = Frame::new(options, y_max);
    let x_px = |f: &Frame, x: f64| f.left + x / x_max * f.pw;
    let xs = tick_step(x_max);
    let mut t = 0.0;
    while t <= x_max + 1e-9 * x_max {
        let (x, y) = (x_px(&f, t), f.top + f.ph);
        f.svg.line(
            (x, y),
            (x, y + 4.0),
            "stroke=\"#555555\" stroke-width=\"1\"",
        );
        f.svg.text(x, y + 16.0, 11.0, "middle", &label(t, xs));
        t += xs;
    }
    let style = |s: &LineSeries| {
        format!(
            "stroke=\"{}\" stroke-width=\"2\"{}",
            s.colour,
            if s.dashed {
                " stroke-dasharray=\"6 4\""
            } else {
                ""
            }
        )
    };
    for s in series {
        let pts: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .map(|(&a, &b)| (x_px(&f, a), f.y_px(b)))
                .collect();
        f.svg.polyline(&pts, &style(s));
    }
    for s in series {
        let st = style(s);
        f.legend(&s.label, |svg, x, y| {
            svg.line((x, y - 3.0), (x + 22.0, y - 3.0), &st);
        });
    }
    f.finish(options)
}

/// The SVG of a reliability diagram: x the bins' mean forecast, y their realised share, both
/// on [0, 1] (`options.y_range` and `options.categories` are ignored); each non-empty bin is a
/// point with 95 % interval whiskers and its number of runs written at the whisker; the diagonal
/// is perfect calibration; faint vertical lines mark the bin edges of `bins` equal bins.
pub fn reliability_plot(
    points: &[ReliabilityBin],
    bins: usize,
    options: &BoxPlotOptions,
) -> String {
    let options = BoxPlotOptions {
        y_range: Some((0.0, 1.0)),
        ..options.clone()
    };
    let mut f = Frame::new(&options, 1.0);
    let x_px = |f: &Frame, x: f64| f.left + x.clamp(0.0, 1.0) * f.pw;
    let bottom = f.top + f.ph;
    for k in 1..bins.max(1) {
        let x = x_px(&f, k as f64 / bins as f64);
        f.svg.line(
            (x, f.top),
            (x, bottom),
            "stroke=\"#eeeeee\" stroke-width=\"1\"",
        );
    }
    let step = tick_step(1.0);
    let mut t = 0.0;
    while t <= 1.0 + 1e-9 {
        let x = x_px(&f, t);
        f.svg.line(
            (x, bottom),
            (x, bottom + 4.0),
            "stroke=\"#555555\" stroke-width=\"1\"",
        );
        f.svg
            .text(x, bottom + 16.0, 11.0, "middle", &label(t, step));
        t += step;
    }
    let diagonal = "stroke=\"#888888\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"";
    f.svg.line(
        (x_px(&f, 0.0), f.y_px(0.0)),
        (x_px(&f, 1.0), f.y_px(1.0)),
        diagonal,
    );
    let colour = "#00509b";
    let whisker = format!("stroke=\"{colour}\" stroke-width=\"1.5\"");
    let dot = format!("fill=\"{colour}\" stroke=\"white\" stroke-width=\"1\"");
    for b in points {
        let x = x_px(&f, b.mean_forecast);
        let (lo, hi, y) = (f.y_px(b.ci95.lo), f.y_px(b.ci95.hi), f.y_px(b.share));
        f.svg.line((x, lo), (x, hi), &whisker);
        f.svg.line((x - 4.0, lo), (x + 4.0, lo), &whisker);
        f.svg.line((x - 4.0, hi), (x + 4.0, hi), &whisker);
        f.svg.circle(x, y, 4.5, &dot);
        // The count above the whisker (below it when the whisker reaches the top), so that
        // the labels of neighbouring bins do not run into each other.
        let ty = if hi - f.top < 16.0 {
            lo + 14.0
        } else {
            hi - 5.0
        };
        f.svg.text(x, ty, 11.0, "middle", &format!("n={}", b.runs));
    }
    f.legend("perfect calibration", |svg, x, y| {
        svg.line((x, y - 3.0), (x + 22.0, y - 3.0), diagonal);
    });
    f.legend("realised share per bin, 95 % interval", |svg, x, y| {
        svg.line((x + 11.0, y - 9.0), (x + 11.0, y + 3.0), &whisker);
        svg.circle(x + 11.0, y - 3.0, 4.5, &dot);
    });
    f.finish(&options)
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

    #[test]
    fn reliability_plot_shows_every_bin_with_its_count() {
        use person_search_core::stats::Interval;
        let bin = |index: usize, runs: usize, mean: f64, share: f64| ReliabilityBin {
            index,
            lo: index as f64 / 10.0,
            hi: (index + 1) as f64 / 10.0,
            runs,
            mean_forecast: mean,
            realised: (share * runs as f64).round() as usize,
            share,
            ci95: Interval {
                lo: (share - 0.1).max(0.0),
                hi: (share + 0.1).min(1.0),
            },
        };
        let points = [bin(2, 4, 0.25, 0.5), bin(9, 31, 0.97, 0.8)];
        let opts = BoxPlotOptions {
            title: "reliability <t_max>".into(),
            x_label: "mean predicted p_s,T(t_max)".into(),
            y_label: "realised share".into(),
            width: 640.0,
            height: 560.0,
            ..BoxPlotOptions::default()
        };
        let a = reliability_plot(&points, 10, &opts);
        assert_eq!(a, reliability_plot(&points, 10, &opts));
        assert!(a.starts_with("<svg") && a.trim_end().ends_with("</svg>"));
        // Two points and one legend dot; counts; labels escaped; the diagonal.
        assert_eq!(a.matches("<circle").count(), 3);
        assert!(a.contains(">n=4</text>") && a.contains(">n=31</text>"));
        assert!(a.contains("reliability &lt;t_max&gt;"));
        assert!(a.contains(">mean predicted p_s,T(t_max)</text>"));
        assert!(a.contains(">perfect calibration</text>"));
        // Nine bin edges.
        assert_eq!(a.matches("stroke=\"#eeeeee\"").count(), 9);
        let empty = reliability_plot(&[], 10, &opts);
        assert_eq!(empty.matches("<circle").count(), 1);
    }
}
