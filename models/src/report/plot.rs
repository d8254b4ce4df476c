//! Line plots of time series as SVG files, the figures of the README.
//!
//! This module owns [`plot_lines`]: the look of our figures (size, palette, fonts, mesh,
//! legend placement, labelled horizontal reference lines) and their rendering through
//! plotters' SVG backend.
//! It must not know what the series are (speeds, frequencies, the paper); callers pass names,
//! labels and values.
//!
//! plotters is built without its `ttf` feature, so it never reads font files: the SVG backend
//! writes `<text>` elements that the viewer renders with its own sans-serif font, and plotters
//! lays text out with a per-character width estimate (its `naive` font module).
//! Labels are therefore kept short and are never placed where a slightly wider rendering
//! would collide with data.

use std::ops::Range;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::io::{ReportError, write_text};
use super::series::Series;

/// The figure size in pixels.
const SIZE: (u32, u32) = (1000, 600);

/// The Okabe–Ito palette (Okabe & Ito, *Color Universal Design*, 2002), readable with every
/// common colour-vision deficiency; black comes last so that it is used only for an eighth
/// series.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(240, 228, 66),  // yellow
    RGBColor(0, 0, 0),       // black
];

/// The colour of the dashed reference lines and their labels: quieter than any series.
const REFERENCE_GREY: RGBColor = RGBColor(90, 90, 90);

const FONT: &str = "sans-serif";

/// The rendered size of the reference labels in pixels; plotters' SVG backend writes
/// `font-size` as the style's size divided by 1.24.
const LABEL_PX: f64 = 14.0;

/// The colour of series number `index` in a figure, cycling through the palette.
fn series_color(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// Draws `series` as lines on one pair of axes and writes the figure to `path` as SVG
/// (1000 × 600 px), atomically.
///
/// Every sample is drawn (nothing is downsampled); non-finite samples are left out.
/// The axes span the data and the reference lines with a 4 % margin.
/// `hlines` are horizontal reference lines, drawn dashed in grey across the plot with their
/// label right-aligned just above the line at the right edge.
/// The legend lists the series names in order and goes into the corner of the plot that
/// covers the fewest samples and no reference label.
pub fn plot_lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    hlines: &[(f64, String)],
) -> Result<(), ReportError> {
    let figure = Figure {
        title,
        x_label,
        y_label,
        series,
        hlines,
    };
    let svg = render_svg(&figure).map_err(|message| ReportError::Plot {
        path: path.to_path_buf(),
        message,
    })?;
    write_text(path, &svg)
}

/// What [`plot_lines`] draws, gathered so that the drawing functions take one argument.
struct Figure<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: &'a [Series],
    hlines: &'a [(f64, String)],
}

/// The figure as an SVG document, or the reason it cannot be drawn.
fn render_svg(figure: &Figure<'_>) -> Result<String, String> {
    for s in figure.series {
        if s.t.len() != s.y.len() {
            return Err(format!(
                "series `{}` has {} times but {} values",
                s.name,
                s.t.len(),
                s.y.len()
            ));
        }
    }
    let (x_range, y_range) = data_ranges(figure.series, figure.hlines)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw(&root, figure, x_range, y_range).map_err(|error| error.to_string())?;
        root.present().map_err(|error| error.to_string())?;
    }
    Ok(svg)
}

fn draw(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    figure: &Figure<'_>,
    x_range: Range<f64>,
    y_range: Range<f64>,
) -> Result<(), DrawingAreaErrorKind<<SVGBackend<'static> as DrawingBackend>::ErrorType>> {
    let Figure {
        title,
        x_label,
        y_label,
        series,
        hlines,
    } = *figure;
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 26))
        .margin_top(12)
        .margin_bottom(14)
        .margin_left(18)
        .margin_right(28)
        .x_label_area_size(56)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.clone(), y_range.clone())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(11)
        .y_labels(9)
        .x_label_formatter(&|value| tick_label(*value, x_range.end - x_range.start))
        .y_label_formatter(&|value| tick_label(*value, y_range.end - y_range.start))
        .max_light_lines(4)
        .label_style((FONT, 18))
        .axis_desc_style((FONT, 21))
        .bold_line_style(RGBColor(205, 205, 205))
        .light_line_style(RGBColor(238, 238, 238))
        .axis_style(RGBColor(60, 60, 60))
        .draw()?;

    let dash_style = REFERENCE_GREY.stroke_width(1);
    for (value, _) in hlines {
        chart.draw_series(DashedLineSeries::new(
            [(x_range.start, *value), (x_range.end, *value)],
            7,
            5,
            dash_style,
        ))?;
    }

    for (index, s) in series.iter().enumerate() {
        let color = series_color(index);
        let points =
            s.t.iter()
                .zip(&s.y)
                .filter(|(t, y)| t.is_finite() && y.is_finite())
                .map(|(&t, &y)| (t, y));
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)))?
            .label(s.name.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], color.stroke_width(3)));
    }

    // Reference labels go on top of the data so that a curve never hides them.
    let label_style = TextStyle::from((FONT, LABEL_PX * 1.24).into_font())
        .color(&REFERENCE_GREY)
        .pos(Pos::new(HPos::Right, VPos::Bottom));
    for (value, label) in hlines {
        // A translucent white box behind the label keeps it readable where a curve runs
        // through it; its width is an estimate (0.6 em per character) because the viewer
        // chooses the font.
        let width = (0.6 * LABEL_PX * label.chars().count() as f64).ceil() as i32;
        let height = (1.25 * LABEL_PX).ceil() as i32;
        let anchor = EmptyElement::at((x_range.end, *value));
        chart.draw_series(std::iter::once(
            anchor
                + Rectangle::new(
                    [(-width - 10, -height - 3), (-2, -2)],
                    WHITE.mix(0.8).filled(),
                )
                + Text::new(label.clone(), (-6, -5), label_style.clone()),
        ))?;
    }

    if !series.is_empty() {
        chart
            .configure_series_labels()
            .position(legend_corner(series, hlines, &x_range, &y_range))
            .margin(12)
            .legend_area_size(30)
            .label_font((FONT, 18))
            .background_style(WHITE.mix(0.92))
            .border_style(RGBColor(170, 170, 170))
            .draw()?;
    }
    Ok(())
}

/// A frequency response as a Bode plot: magnitude in dB (top panel) and phase in degrees
/// (bottom panel) against frequency on a logarithmic axis, written to `path` as SVG
/// (1000 × 700 px), atomically. `magnitude_unit` names the unit of |H| (output unit per input
/// unit), shown in the magnitude axis's label. Non-finite samples are left out.
pub fn plot_bode(
    path: &Path,
    title: &str,
    magnitude_unit: &str,
    frequencies_hz: &[f64],
    magnitude_db: &[f64],
    phase_deg: &[f64],
) -> Result<(), ReportError> {
    let svg = render_bode(
        title,
        magnitude_unit,
        frequencies_hz,
        magnitude_db,
        phase_deg,
    )
    .map_err(|message| ReportError::Plot {
        path: path.to_path_buf(),
        message,
    })?;
    write_text(path, &svg)
}

/// The Bode plot of [`plot_bode`] as an SVG document, or the reason it cannot be drawn.
fn render_bode(
    title: &str,
    magnitude_unit: &str,
    frequencies_hz: &[f64],
    magnitude_db: &[f64],
    phase_deg: &[f64],
) -> Result<String, String> {
    if frequencies_hz.len() != magnitude_db.len() || frequencies_hz.len() != phase_deg.len() {
        return Err("the frequencies, magnitudes and phases differ in number".to_owned());
    }
    let finite = |values: &[f64]| -> Option<(f64, f64)> {
        let mut range: Option<(f64, f64)> = None;
        for (&f, &v) in frequencies_hz.iter().zip(values) {
            if f.is_finite() && f > 0.0 && v.is_finite() {
                range = Some(range.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))));
            }
        }
        range
    };
    let positive: Vec<f64> = frequencies_hz
        .iter()
        .copied()
        .filter(|f| f.is_finite() && *f > 0.0)
        .collect();
    let (Some(&f_lo), Some(&f_hi)) = (
        positive.iter().min_by(|a, b| a.total_cmp(b)),
        positive.iter().max_by(|a, b| a.total_cmp(b)),
    ) else {
        return Err("no positive frequency to draw".to_owned());
    };
    let (Some(mag), Some(phase)) = (finite(magnitude_db), finite(phase_deg)) else {
        return Err("no finite magnitude or phase to draw".to_owned());
    };
    let mag_range = widen(
        if mag.1 - mag.0 < 1.0 {
            (mag.0 - 1.0, mag.1 + 1.0)
        } else {
            mag
        },
        0.06,
    );
    let phase_range = widen(
        if phase.1 - phase.0 < 10.0 {
            (phase.0 - 10.0, phase.1 + 10.0)
        } else {
            phase
        },
        0.06,
    );
    let f_range = if f_hi > f_lo {
        f_lo..f_hi
    } else {
        f_lo / 2.0..f_lo * 2.0
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 700)).into_drawing_area();
        draw_bode(
            &root,
            title,
            magnitude_unit,
            f_range,
            (mag_range, phase_range),
            (frequencies_hz, magnitude_db, phase_deg),
        )
        .map_err(|error| error.to_string())?;
        root.present().map_err(|error| error.to_string())?;
    }
    Ok(svg)
}

/// A tick label of a logarithmic frequency axis: `0.01`, `2`, `500`, `2e4`.
fn frequency_tick(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    let magnitude = value.abs().log10().floor();
    if (-3.0..4.0).contains(&magnitude) {
        let decimals = (-magnitude).max(0.0) as usize;
        let text = format!("{value:.decimals$}");
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            text
        }
    } else {
        format!("{value:.0e}")
    }
}

/// One curve of a Bode panel: the finite samples at positive frequencies.
fn bode_points<'a>(
    frequencies_hz: &'a [f64],
    values: &'a [f64],
) -> impl Iterator<Item = (f64, f64)> + 'a {
    frequencies_hz
        .iter()
        .zip(values)
        .filter(|(f, v)| f.is_finite() && **f > 0.0 && v.is_finite())
        .map(|(&f, &v)| (f, v))
}

fn draw_bode(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    magnitude_unit: &str,
    f_range: Range<f64>,
    (mag_range, phase_range): (Range<f64>, Range<f64>),
    (frequencies_hz, magnitude_db, phase_deg): (&[f64], &[f64], &[f64]),
) -> Result<(), DrawingAreaErrorKind<<SVGBackend<'static> as DrawingBackend>::ErrorType>> {
    root.fill(&WHITE)?;
    let root = root.titled(title, (FONT, 26))?;
    let (top, bottom) = root.split_vertically(310);
    let mag_label = if magnitude_unit.is_empty() {
        "magnitude [dB]".to_owned()
    } else {
        format!("magnitude [dB re 1 {magnitude_unit}]")
    };
    let panels = [
        (&top, mag_range, mag_label, magnitude_db, false),
        (
            &bottom,
            phase_range,
            "phase [deg]".to_owned(),
            phase_deg,
            true,
        ),
    ];
    for (area, y_range, y_label, values, last) in panels {
        let mut chart = ChartBuilder::on(area)
            .margin_top(8)
            .margin_bottom(8)
            .margin_left(18)
            .margin_right(28)
            .x_label_area_size(if last { 56 } else { 30 })
            .y_label_area_size(80)
            .build_cartesian_2d(f_range.clone().log_scale(), y_range.clone())?;
        let span = y_range.end - y_range.start;
        let y_format = move |value: &f64| tick_label(*value, span);
        let x_format = |value: &f64| frequency_tick(*value);
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(y_label.as_str())
            .y_labels(7)
            .y_label_formatter(&y_format)
            .x_label_formatter(&x_format)
            .label_style((FONT, 18))
            .axis_desc_style((FONT, 21))
            .bold_line_style(RGBColor(205, 205, 205))
            .light_line_style(RGBColor(238, 238, 238))
            .axis_style(RGBColor(60, 60, 60));
        if last {
            mesh.x_desc("frequency [Hz]");
        }
        mesh.draw()?;
        chart.draw_series(LineSeries::new(
            bode_points(frequencies_hz, values),
            series_color(0).stroke_width(2),
        ))?;
    }
    Ok(())
}

/// The x range of the finite samples and the y range of the samples and reference lines,
/// each widened by a margin so that no line runs along the frame.
fn data_ranges(
    series: &[Series],
    hlines: &[(f64, String)],
) -> Result<(Range<f64>, Range<f64>), String> {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for (&t, &v) in s.t.iter().zip(&s.y) {
            if t.is_finite() && v.is_finite() {
                x = (x.0.min(t), x.1.max(t));
                y = (y.0.min(v), y.1.max(v));
            }
        }
    }
    if x.0 > x.1 {
        return Err("no series has a finite sample to draw".to_string());
    }
    for (value, _) in hlines {
        if value.is_finite() {
            y = (y.0.min(*value), y.1.max(*value));
        }
    }
    // The time axis starts and ends with the data, as in the paper's figures; the value axis
    // gets room above and below.
    Ok((widen(x, 0.0), widen(y, 0.04)))
}

/// A tick value with as many decimals as an axis of this span needs, without trailing
/// zeros: `200` rather than `200.0`, `0.05` rather than `0.050`.
fn tick_label(value: f64, span: f64) -> String {
    // Ticks are about a tenth of the span apart, so three significant digits of the span
    // resolve them; plotters' own labels print `200.0` on an axis of integers.
    let decimals = if span > 0.0 && span.is_finite() {
        (3.0 - span.log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        6
    };
    let text = format!("{value:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        text.as_str()
    };
    // A tick at zero can arrive as −1e-17; print it as `0`, not `-0`. Negative ticks get the
    // typographic minus sign, as in print.
    match text.strip_prefix('-') {
        Some("0") => "0".to_string(),
        Some(magnitude) => format!("\u{2212}{magnitude}"),
        None => text.to_string(),
    }
}

/// `(lo, hi)` widened by `fraction` of its span on each side; a zero span becomes ±1 or ±5 %.
fn widen((lo, hi): (f64, f64), fraction: f64) -> Range<f64> {
    let span = hi - lo;
    if span > 0.0 {
        (lo - fraction * span)..(hi + fraction * span)
    } else {
        let half = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        (lo - half)..(hi + half)
    }
}

/// The corner of the plot whose legend-sized box holds the fewest samples, preferring the
/// upper right, then the lower right, upper left and lower left on ties.
/// A reference label (at the right edge, just above its line) inside a right-hand box counts
/// as much as a whole series, because the legend would hide it.
fn legend_corner(
    series: &[Series],
    hlines: &[(f64, String)],
    x_range: &Range<f64>,
    y_range: &Range<f64>,
) -> SeriesLabelPosition {
    // The legend box as a fraction of the plotting area: about 190 px of roughly 880 px
    // wide, and 32 px per entry of roughly 470 px high.
    let width = 0.22;
    let height = (0.03 + 0.068 * series.len() as f64).min(0.9);
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let x_span = x_range.end - x_range.start;
    let y_span = y_range.end - y_range.start;
    let mut best = (SeriesLabelPosition::UpperRight, usize::MAX);
    for (position, right, upper) in corners {
        let count = series
            .iter()
            .flat_map(|s| s.t.iter().zip(&s.y))
            .filter(|&(&t, &v)| {
                let fx = (t - x_range.start) / x_span;
                let fy = (v - y_range.start) / y_span;
                let in_x = if right {
                    fx >= 1.0 - width
                } else {
                    fx <= width
                };
                let in_y = if upper {
                    fy >= 1.0 - height
                } else {
                    fy <= height
                };
                in_x && in_y
            })
            .count();
        let label_weight = series.iter().map(|s| s.t.len()).max().unwrap_or(0).max(1);
        let hidden_labels = if right {
            hlines
                .iter()
                .filter(|(value, _)| {
                    // The label spans about 20 px, 4 % of the height, above its line.
                    let fy = (value - y_range.start) / y_span;
                    if upper {
                        fy + 0.04 >= 1.0 - height
                    } else {
                        fy <= height
                    }
                })
                .count()
        } else {
            0
        };
        let count = count + hidden_labels * label_weight;
        if count < best.1 {
            best = (position, count);
        }
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four step-like responses shaped like the paper's Fig. 3: a rise to an overshoot of
    /// about 50 % and a decaying oscillation around 60f/p.
    pub(crate) fn synthetic_speed_series() -> Vec<Series> {
        [20.0, 30.0, 40.0, 50.0]
            .iter()
            .map(|&f: &f64| {
                let sync = 60.0 * f / 4.0;
                let t: Vec<f64> = (0..5001).map(|i| i as f64 * 1e-4).collect();
                let y = t
                    .iter()
                    .map(|&t| {
                        let envelope = (-t / 0.04).exp();
                        sync * (1.0 - envelope * (2.0 * std::f64::consts::PI * 12.0 * t).cos())
                            + 8.0 * (2.0 * std::f64::consts::PI * 2.0 * f * t).sin()
                    })
                    .collect();
                Series::new(format!("f = {f} Hz"), t, y)
            })
            .collect()
    }

    fn render(
        title: &str,
        x_label: &str,
        y_label: &str,
        series: &[Series],
        hlines: &[(f64, String)],
    ) -> Result<String, String> {
        render_svg(&Figure {
            title,
            x_label,
            y_label,
            series,
            hlines,
        })
    }

    fn sync_lines() -> Vec<(f64, String)> {
        [300.0, 450.0, 600.0, 750.0]
            .iter()
            .map(|&v| (v, format!("60f/p = {v} r/min")))
            .collect()
    }

    fn texts(document: &roxmltree::Document<'_>) -> Vec<String> {
        document
            .descendants()
            .filter(|node| node.has_tag_name("text"))
            .map(|node| node.text().unwrap_or("").trim().to_string())
            .collect()
    }

    fn hex(color: RGBColor) -> String {
        format!("#{:02X}{:02X}{:02X}", color.0, color.1, color.2)
    }

    #[test]
    fn svg_is_xml_with_every_series_label_and_reference_line() {
        let series = synthetic_speed_series();
        let svg = render(
            "Rotor speed",
            "time [s]",
            "speed [r/min]",
            &series,
            &sync_lines(),
        )
        .expect("render");
        // Opt-in: REPORT_SAMPLE_DIR=/some/dir writes this figure and a Fig. 4-like one there,
        // for looking at them (`rsvg-convert sample.svg -o sample.png`).
        if let Some(dir) = std::env::var_os("REPORT_SAMPLE_DIR") {
            let dir = std::path::Path::new(&dir);
            std::fs::write(dir.join("sample.svg"), &svg).expect("sample");
            let fluctuation: Vec<Series> = series
                .iter()
                .map(|s| s.minus(s.name.clone(), s.step_metrics(0.0, (0.4, 0.5), 0.02).steady))
                .collect();
            let svg = render(
                "Speed fluctuation around the steady speed",
                "time [s]",
                "speed − steady speed [r/min]",
                &fluctuation,
                &[(0.0, "0".to_string())],
            )
            .expect("render");
            std::fs::write(dir.join("sample4.svg"), &svg).expect("sample");
        }
        let document = roxmltree::Document::parse(&svg).expect("the SVG is well-formed XML");
        let root = document.root_element();
        assert_eq!(root.attribute("width"), Some("1000"));
        assert_eq!(root.attribute("height"), Some("600"));

        let texts = texts(&document);
        for expected in [
            "Rotor speed",
            "time [s]",
            "speed [r/min]",
            "f = 20 Hz",
            "f = 30 Hz",
            "f = 40 Hz",
            "f = 50 Hz",
            "60f/p = 300 r/min",
            "60f/p = 450 r/min",
            "60f/p = 600 r/min",
            "60f/p = 750 r/min",
        ] {
            let count = texts.iter().filter(|text| *text == expected).count();
            assert_eq!(count, 1, "`{expected}` appears {count} times in {texts:?}");
        }
        // Tick labels exist on both axes.
        assert!(texts.iter().any(|text| text == "0.25"), "{texts:?}");
        assert!(texts.iter().any(|text| text == "600"), "{texts:?}");

        // One long polyline per series in its palette colour, carrying every sample (the
        // legend's sample line is a second, two-point polyline of the same colour).
        for (index, s) in series.iter().enumerate() {
            let color = hex(series_color(index));
            let lines: Vec<usize> = document
                .descendants()
                .filter(|node| node.has_tag_name("polyline"))
                .filter(|node| node.attribute("stroke") == Some(color.as_str()))
                .map(|node| {
                    node.attribute("points")
                        .unwrap_or("")
                        .split_whitespace()
                        .count()
                })
                .collect();
            assert_eq!(lines.len(), 2, "{}: {lines:?}", s.name);
            assert!(lines.contains(&s.t.len()), "{}: {lines:?}", s.name);
        }
        // The reference lines are dashed: many short grey segments.
        let grey = hex(REFERENCE_GREY);
        let dashes = document
            .descendants()
            .filter(|node| node.attribute("stroke") == Some(grey.as_str()))
            .count();
        assert!(dashes > 4 * 40, "{dashes} dash segments");
    }

    #[test]
    fn legend_avoids_the_data() {
        let series = synthetic_speed_series();
        let t: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let rising = vec![Series::new("rising", t.clone(), t.clone())];
        let x = 0.0..99.0;
        assert!(matches!(
            legend_corner(&rising, &[], &x, &(0.0..99.0)),
            SeriesLabelPosition::LowerRight
        ));
        let falling = vec![Series::new(
            "falling",
            t.clone(),
            t.iter().map(|v| -v).collect(),
        )];
        assert!(matches!(
            legend_corner(&falling, &[], &x, &(-99.0..0.0)),
            SeriesLabelPosition::UpperRight
        ));
        // Fig. 3's shape: the upper right holds the highest steady line, the lower right only
        // the first instants of the rise.
        let (x, y) = data_ranges(&series, &sync_lines()).expect("ranges");
        assert!(matches!(
            legend_corner(&series, &sync_lines(), &x, &y),
            SeriesLabelPosition::LowerRight
        ));
    }

    #[test]
    fn legend_keeps_clear_of_reference_labels() {
        // A falling line leaves the upper right and lower left free; a reference label near
        // the top takes the upper right.
        let t: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let falling = vec![Series::new(
            "falling",
            t.clone(),
            t.iter().map(|v| -v).collect(),
        )];
        let (x, y) = (0.0..99.0, -99.0..0.0);
        let label = [(-2.0, "top".to_string())];
        assert!(matches!(
            legend_corner(&falling, &label, &x, &y),
            SeriesLabelPosition::LowerLeft
        ));
    }

    #[test]
    fn plot_lines_writes_the_file() {
        let dir = std::env::temp_dir().join(format!("lmc-report-plot-{}", std::process::id()));
        let path = dir.join("fig3-speed.svg");
        let series = synthetic_speed_series();
        plot_lines(
            &path,
            "Rotor speed",
            "time [s]",
            "speed [r/min]",
            &series,
            &sync_lines(),
        )
        .expect("plot_lines");
        let svg = std::fs::read_to_string(&path).expect("read");
        let _ = std::fs::remove_dir_all(&dir);
        roxmltree::Document::parse(&svg).expect("well-formed");
        assert!(svg.ends_with("</svg>\n"), "{}", &svg[svg.len() - 20..]);
    }

    #[test]
    fn nothing_to_draw_is_a_plot_error_naming_the_file() {
        let series = vec![Series::new("empty", vec![], vec![])];
        let error = plot_lines(Path::new("out/none.svg"), "t", "x", "y", &series, &[])
            .expect_err("no data");
        assert_eq!(
            error.to_string(),
            "cannot draw the plot `out/none.svg`: no series has a finite sample to draw"
        );
        // The fields are public, so a series can be uneven despite `Series::new`'s check.
        let uneven = vec![Series {
            name: "uneven".to_string(),
            t: vec![0.0, 1.0],
            y: vec![1.0],
        }];
        let error = render("t", "x", "y", &uneven, &[]).expect_err("uneven");
        assert_eq!(error, "series `uneven` has 2 times but 1 values");
    }

    #[test]
    fn tick_labels_have_no_useless_zeros() {
        assert_eq!(tick_label(200.0, 1200.0), "200");
        assert_eq!(tick_label(-600.0, 1000.0), "\u{2212}600");
        assert_eq!(tick_label(0.05, 0.5), "0.05");
        assert_eq!(tick_label(0.15000000000000002, 0.5), "0.15");
        assert_eq!(tick_label(-1e-17, 0.5), "0");
        assert_eq!(tick_label(2.5e-6, 1e-5), "0.0000025");
    }

    #[test]
    fn ranges_cover_data_and_reference_lines() {
        let series = vec![Series::new("s", vec![0.0, 0.5], vec![0.0, 100.0])];
        let (x, y) = data_ranges(&series, &[(200.0, "top".to_string())]).expect("ranges");
        assert_eq!(x, 0.0..0.5);
        assert!(
            (y.start + 8.0).abs() < 1e-12 && (y.end - 208.0).abs() < 1e-12,
            "{y:?}"
        );
        let flat = vec![Series::new("flat", vec![1.0, 1.0], vec![3.0, 3.0])];
        let (x, y) = data_ranges(&flat, &[]).expect("ranges");
        assert_eq!((x, y), (0.95..1.05, 2.85..3.15));
    }
}
