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
    /// y range; `None` fits the data (from 0, or on a log axis from the decade below the
    /// smallest positive value).
    pub y_range: Option<(f64, f64)>,
    /// A logarithmic y axis (for times with long tails); values ≤ 0 sit on the bottom edge.
    pub log_y: bool,
    /// What a box plot writes in place of a box whose group has no values (e.g. "no
    /// successes").
    pub empty_note: String,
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
            log_y: false,
            empty_note: "no values".into(),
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
    // `+ 0.0` turns -0 into 0.
    format!("{:.decimals$}", v + 0.0)
}

/// Ticks of a log axis over `[y0, y1]` (both > 0): 1, 2, 5 × 10^k, or only the powers of ten
/// when the range spans more than three decades.
fn log_ticks(y0: f64, y1: f64) -> Vec<f64> {
    let (k0, k1) = (y0.log10().floor() as i32, y1.log10().ceil() as i32);
    let mantissas: &[f64] = if k1 - k0 > 3 {
        &[1.0]
    } else {
        &[1.0, 2.0, 5.0]
    };
    let mut out = Vec::new();
    for k in k0..=k1 {
        for &m in mantissas {
            let v = m * 10f64.powi(k);
            if v >= y0 * (1.0 - 1e-9) && v <= y1 * (1.0 + 1e-9) {
                out.push(v);
            }
        }
    }
    out
}

/// A tick label of a log axis: no decimals from 1 up, thousands separated by a thin space.
fn log_label(v: f64) -> String {
    if v >= 1.0 {
        let digits = format!("{v:.0}");
        let mut out = String::new();
        for (k, c) in digits.chars().enumerate() {
            if k > 0 && (digits.len() - k) % 3 == 0 {
                out.push('\u{2009}');
            }
            out.push(c);
        }
        out
    } else {
        let decimals = (-v.log10().floor()) as usize;
        format!("{v:.decimals$}")
    }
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
    log: bool,
    legend_x: f64,
}

impl Frame {
    const LEFT: f64 = 62.0;
    const RIGHT: f64 = 16.0;
    const TOP: f64 = 40.0;
    const BOTTOM: f64 = 78.0;

    /// A canvas for `options` over its y range (or from 0 to just above `data_max`; on a log
    /// axis from the decade at or below `data_min`, the smallest positive value, to the decade
    /// at or above `data_max`).
    fn new(options: &BoxPlotOptions, data_min: f64, data_max: f64) -> Self {
        let (w, h) = (options.width, options.height);
        let (y0, y1) = options.y_range.unwrap_or_else(|| {
            if options.log_y {
                let lo = if data_min.is_finite() && data_min > 0.0 {
                    10f64.powf(data_min.log10().floor())
                } else {
                    1.0
                };
                let hi = if data_max > lo {
                    10f64.powf(data_max.log10().ceil())
                } else {
                    lo * 10.0
                };
                (lo, hi)
            } else {
                (0.0, if data_max > 0.0 { data_max * 1.05 } else { 1.0 })
            }
        });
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
            log: options.log_y && y0 > 0.0 && y1 > y0,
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
        let v = v.clamp(self.y0, self.y1);
        let f = if self.log {
            (v.log10() - self.y0.log10()) / (self.y1.log10() - self.y0.log10())
        } else {
            (v - self.y0) / self.span()
        };
        self.top + self.ph - f * self.ph
    }

    fn y_grid(&mut self) {
        let ticks: Vec<(f64, String)> = if self.log {
            log_ticks(self.y0, self.y1)
                .into_iter()
                .map(|t| (t, log_label(t)))
                .collect()
        } else {
            let span = self.span();
            let step = tick_step(span);
            let mut t = (self.y0 / step).ceil() * step;
            let mut out = Vec::new();
            while t <= self.y1 + 1e-9 * span {
                out.push((t, label(t, step)));
                t += step;
            }
            out
        };
        for (t, text) in ticks {
            let y = self.y_px(t);
            self.svg.line(
                (self.left, y),
                (self.left + self.pw, y),
                "stroke=\"#dddddd\" stroke-width=\"1\"",
            );
            self.svg.text(self.left - 6.0, y + 4.0, 11.0, "end", &text);
        }
        self.svg.rect(
            self.left,
            self.top,
            self.pw,
            self.ph,
            "fill=\"none\" stroke=\"#555555\" stroke-width=\"1\"",
        );
    }

    /// Adds a legend entry; `swatch(svg, x, y)` draws its marker in a 22 × 12 box. The entries
    /// form one group `class="legend"`.
    ///
    /// `swatch_width` is the marker's width: the text starts just after it, and the next entry
    /// a clear gap after the text, so that each marker sits by its own label.
    fn legend(&mut self, text: &str, swatch_width: f64, swatch: impl FnOnce(&mut Svg, f64, f64)) {
        let y = self.svg.height() - 18.0;
        self.svg.open_group("class=\"legend\"");
        swatch(&mut self.svg, self.legend_x, y);
        let tx = self.legend_x + swatch_width + 5.0;
        self.svg.text(tx, y + 1.0, 12.0, "start", text);
        self.svg.close_group();
        self.legend_x = tx + 7.0 * text.chars().count() as f64 + 22.0;
    }

    /// Axis labels (`class="x-label"`, `class="y-label"`), then the document.
    fn finish(mut self, options: &BoxPlotOptions) -> String {
        let (l, t, pw, ph) = (self.left, self.top, self.pw, self.ph);
        self.svg.raw(&format!(
            "<text class=\"x-label\" x=\"{}\" y=\"{}\" font-size=\"12\" \
             text-anchor=\"middle\" font-family=\"sans-serif\">{}</text>",
            num(l + pw / 2.0),
            num(t + ph + 34.0),
            escape(&options.x_label)
        ));
        self.svg.raw(&format!(
            "<text class=\"y-label\" x=\"16\" y=\"{}\" font-size=\"12\" \
             text-anchor=\"middle\" transform=\"rotate(-90 16 {})\" \
             font-family=\"sans-serif\">{}</text>",
            num(t + ph / 2.0),
            num(t + ph / 2.0),
            escape(&options.y_label)
        ));
        self.svg.finish()
    }
}

/// The SVG of a box plot. A group without values gets `options.empty_note` written upwards
/// from the bottom of its column instead of a box.
pub fn box_plot(series: &[BoxSeries], options: &BoxPlotOptions) -> String {
    let values = || {
        series
            .iter()
            .flat_map(|s| s.samples.iter().flatten())
            .copied()
            .filter(|v| v.is_finite())
    };
    let data_max = values().fold(0.0, f64::max);
    let data_min = values().filter(|&v| v > 0.0).fold(f64::INFINITY, f64::min);
    let mut f = Frame::new(options, data_min, data_max);
    let nc = options.categories.len().max(1);
    let ns = series.len().max(1);
    let cw = f.pw / nc as f64;
    let bw = (cw * 0.8 / ns as f64).min(40.0);
    for (c, cat) in options.categories.iter().enumerate() {
        let cx = f.left + cw * (c as f64 + 0.5);
        f.svg.text(cx, f.top + f.ph + 16.0, 11.0, "middle", cat);
        for (k, s) in series.iter().enumerate() {
            let x = cx + (k as f64 - (ns as f64 - 1.0) / 2.0) * bw;
            let values = s.samples.get(c).map_or(&[][..], Vec::as_slice);
            let Some(st) = Summary::of(values) else {
                let (bx, by) = (x + 4.0, f.top + f.ph - 6.0);
                f.svg.raw(&format!(
                    "<text class=\"empty-note\" x=\"{}\" y=\"{}\" font-size=\"10\" \
                     text-anchor=\"start\" transform=\"rotate(-90 {} {})\" fill=\"{}\" \
                     font-family=\"sans-serif\">{}: {}</text>",
                    num(bx),
                    num(by),
                    num(bx),
                    num(by),
                    s.colour,
                    escape(&s.label),
                    escape(&options.empty_note)
                ));
                continue;
            };
            draw_box(&mut f, x, bw * 0.4, &st, &s.colour, values);
        }
    }
    for s in series {
        f.legend(&s.label, 12.0, |svg, x, y| {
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
    let note = "box: quartiles; bar: median; whiskers: 1.5 IQR; circles: beyond";
    let (w, h) = (f.svg.width(), f.svg.height());
    f.svg.text(w - Frame::RIGHT, h - 4.0, 10.0, "end", note);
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
    let mut f = Frame::new(options, 0.0, y_max);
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
        f.legend(&s.label, 22.0, |svg, x, y| {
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
    let mut f = Frame::new(&options, 0.0, 1.0);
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
    f.legend("perfect calibration", 22.0, |svg, x, y| {
        svg.line((x, y - 3.0), (x + 22.0, y - 3.0), diagonal);
    });
    f.legend(
        "realised share per bin, 95 % interval",
        22.0,
        |svg, x, y| {
            svg.line((x + 11.0, y - 9.0), (x + 11.0, y + 3.0), &whisker);
            svg.circle(x + 11.0, y - 3.0, 4.5, &dot);
        },
    );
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
    fn log_axis_spreads_long_tails_and_empty_groups_are_marked() {
        let series = vec![
            BoxSeries {
                label: "PSBT".into(),
                colour: "#00509b".into(),
                samples: vec![vec![30.0, 40.0, 50.0, 60.0, 4600.0]],
            },
            BoxSeries {
                label: "W".into(),
                colour: "#77ac30".into(),
                samples: vec![vec![]],
            },
        ];
        let opts = BoxPlotOptions {
            categories: vec!["stor".into()],
            x_label: "help location".into(),
            y_label: "t_r (s), log scale".into(),
            log_y: true,
            empty_note: "no successes".into(),
            ..BoxPlotOptions::default()
        };
        let a = box_plot(&series, &opts);
        // Decades from 10 to 10 000 s; the quartiles 40–60 s span a visible height.
        for tick in [">10<", ">100<", ">1\u{2009}000<", ">10\u{2009}000<"] {
            assert!(a.contains(tick), "{tick}: {a}");
        }
        let f = Frame::new(&opts, 30.0, 4600.0);
        assert!((f.y1, f.y0) == (10_000.0, 10.0));
        assert!(f.y_px(40.0) - f.y_px(60.0) > 0.05 * f.ph);
        assert!(a.contains(">W: no successes</text>"));
        assert_eq!(a.matches("class=\"legend\"").count(), 2);
        assert!(a.contains("class=\"x-label\"") && a.contains("class=\"y-label\""));
        assert_eq!(log_ticks(1.0, 1000.0).len(), 10);
        assert_eq!(
            log_ticks(1.0, 1e5),
            vec![1.0, 10.0, 100.0, 1000.0, 10_000.0, 100_000.0]
        );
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
