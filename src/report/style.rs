//! Shared plotting helpers: the embedded font, colours, font sizes, data checks, axis ranges and
//! legend placement.

use std::path::Path;
use std::sync::OnceLock;

use plotters::chart::MeshStyle;
use plotters::element::ComposedElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::ReportError;

/// Registers DejaVu Sans (compiled into the binary) as the `sans-serif` family, once per process.
pub(crate) fn ensure_fonts() -> Result<(), ReportError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        let normal = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let bold =
            plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
        normal.is_ok() && bold.is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ReportError::Font)
    }
}

/// The font family used everywhere (registered by [`ensure_fonts`]).
pub(crate) const FONT: &str = "sans-serif";
/// Figure title.
pub(crate) const TITLE_SIZE: u32 = 34;
/// Subtitle under the figure title.
pub(crate) const SUBTITLE_SIZE: u32 = 20;
/// Panel captions, e.g. "(a) path".
pub(crate) const CAPTION_SIZE: u32 = 23;
/// Axis descriptions, e.g. "t \[s\]".
pub(crate) const AXIS_DESC_SIZE: u32 = 19;
/// Tick labels.
pub(crate) const TICK_SIZE: u32 = 16;
/// Legend entries.
pub(crate) const LEGEND_SIZE: u32 = 16;

/// Colour-blind-friendly qualitative palette (Okabe–Ito) and greys.
pub(crate) mod pal {
    use plotters::style::RGBColor;

    /// Blue.
    pub(crate) const BLUE: RGBColor = RGBColor(0, 114, 178);
    /// Orange.
    pub(crate) const ORANGE: RGBColor = RGBColor(230, 159, 0);
    /// Bluish green.
    pub(crate) const GREEN: RGBColor = RGBColor(0, 158, 115);
    /// Vermillion.
    pub(crate) const RED: RGBColor = RGBColor(213, 94, 0);
    /// Reddish purple.
    pub(crate) const PURPLE: RGBColor = RGBColor(204, 121, 167);
    /// Sky blue.
    pub(crate) const SKY: RGBColor = RGBColor(86, 180, 233);
    /// Dark grey for annotations.
    pub(crate) const DARK: RGBColor = RGBColor(60, 60, 60);
    /// Grey for the brake.
    pub(crate) const GREY: RGBColor = RGBColor(120, 120, 120);

    /// The series colours in order, for plots with an open number of series.
    pub(crate) const CYCLE: [RGBColor; 6] = [BLUE, RED, GREEN, ORANGE, PURPLE, SKY];
}

/// Text style helper.
pub(crate) fn text(size: u32) -> TextStyle<'static> {
    (FONT, size).into_font().color(&BLACK)
}

/// Bold text style helper. (`FontDesc::style` would keep the regular glyphs: the font data is
/// chosen when the description is created.)
pub(crate) fn bold(size: u32) -> TextStyle<'static> {
    FontDesc::new(FontFamily::Name(FONT), f64::from(size), FontStyle::Bold).color(&BLACK)
}

/// Turns a drawing error into a [`ReportError::Plot`] for `path`.
pub(crate) fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> ReportError + '_ {
    move |e| ReportError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Checks of input data, producing [`ReportError::InvalidData`] that name the figure.
pub(crate) struct Check<'a> {
    /// The figure the data is for.
    pub path: &'a Path,
}

impl Check<'_> {
    /// An invalid-data error with `reason`.
    pub fn fail(&self, reason: impl Into<String>) -> ReportError {
        ReportError::InvalidData {
            path: self.path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// `values` has `len` entries.
    pub fn len<T>(&self, name: &str, values: &[T], len: usize) -> Result<(), ReportError> {
        if values.len() != len {
            return Err(self.fail(format!(
                "series `{name}` has {} samples, expected {len} (one per time sample)",
                values.len()
            )));
        }
        Ok(())
    }

    /// Every entry of `values` is finite.
    pub fn finite(&self, name: &str, values: &[f64]) -> Result<(), ReportError> {
        match values.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(self.fail(format!(
                "series `{name}` has a non-finite value ({}) at sample {i}",
                values[i]
            ))),
            None => Ok(()),
        }
    }

    /// `values` has `len` entries, all finite.
    pub fn series(&self, name: &str, values: &[f64], len: usize) -> Result<(), ReportError> {
        self.len(name, values, len)?;
        self.finite(name, values)
    }

    /// `t` has at least two samples, is finite, non-decreasing and spans a positive duration.
    pub fn time(&self, name: &str, t: &[f64]) -> Result<(), ReportError> {
        if t.len() < 2 {
            return Err(self.fail(format!(
                "time series `{name}` has {} samples, at least 2 are needed",
                t.len()
            )));
        }
        self.finite(name, t)?;
        if let Some(i) = t.windows(2).position(|w| w[1] < w[0]) {
            return Err(self.fail(format!(
                "time series `{name}` decreases at sample {} ({} after {})",
                i + 1,
                t[i + 1],
                t[i]
            )));
        }
        if t[t.len() - 1] <= t[0] {
            return Err(self.fail(format!("time series `{name}` spans no time")));
        }
        Ok(())
    }
}

/// `(min, max)` of the finite values, `None` when there are none.
pub(crate) fn min_max<'a>(values: impl IntoIterator<Item = &'a f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Pads `(lo, hi)` by `frac` of its span on each side; a degenerate span gets a sensible width.
pub(crate) fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let span = hi - lo;
    if span <= 1e-12 * (1.0 + lo.abs().max(hi.abs())) {
        let half = if lo.abs() > 1e-9 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - half, hi + half);
    }
    (lo - frac * span, hi + frac * span)
}

/// Where a legend goes: the corner of the plot that the data crowd least.
///
/// `points` are data coordinates; the ranges are the plotted axis ranges.
pub(crate) fn legend_corner(
    points: impl IntoIterator<Item = (f64, f64)>,
    x: (f64, f64),
    y: (f64, f64),
) -> SeriesLabelPosition {
    // Corner boxes in normalised coordinates: [upper-left, upper-right, lower-left, lower-right].
    let mut count = [0usize; 4];
    let (wx, wy) = ((x.1 - x.0).max(1e-300), (y.1 - y.0).max(1e-300));
    for (px, py) in points {
        let u = (px - x.0) / wx;
        let v = (py - y.0) / wy;
        let left = u < 0.38;
        let right = u > 0.62;
        let top = v > 0.55;
        let bottom = v < 0.45;
        if top && left {
            count[0] += 1;
        }
        if top && right {
            count[1] += 1;
        }
        if bottom && left {
            count[2] += 1;
        }
        if bottom && right {
            count[3] += 1;
        }
    }
    // Ties go to the upper right, the conventional place.
    let order = [1usize, 0, 3, 2];
    let best = order.iter().copied().min_by_key(|&i| count[i]).unwrap_or(1);
    match best {
        0 => SeriesLabelPosition::UpperLeft,
        2 => SeriesLabelPosition::LowerLeft,
        3 => SeriesLabelPosition::LowerRight,
        _ => SeriesLabelPosition::UpperRight,
    }
}

/// A "nice" step (1, 2 or 5 times a power of ten) at least `raw`.
pub(crate) fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= raw * (1.0 - 1e-9) {
            return m * p;
        }
    }
    10.0 * p
}

/// Tick label for a linear axis: no trailing noise like `0.30000000000000004`.
pub(crate) fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-12 { 0.0 } else { *v };
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// Tick label for a log axis: `1e-3`, `0.01`, `1`, `100`, `1e4`.
pub(crate) fn log_tick(v: &f64) -> String {
    let v = *v;
    if v.is_nan() || v <= 0.0 {
        return String::new();
    }
    let e = v.log10();
    if (e - e.round()).abs() < 1e-6 {
        let e = e.round() as i32;
        return match e {
            -2..=3 => tick(&10f64.powi(e)),
            _ => format!("1e{e}"),
        };
    }
    format!("{v:.1e}")
}

/// Splits a polyline so that a thick stroke of it renders cleanly.
///
/// The bitmap backend turns a thick polyline into one polygon; consecutive points on the same pixel
/// and sharp reversals (a brake pulse shorter than a pixel, a cusp of the path) then produce spikes
/// that shoot across the chart. This drops points that land on the pixel of their predecessor and
/// starts a new piece (sharing the turning point) wherever the direction turns by more than about
/// 100°. `px` maps a point to its pixel.
pub(crate) fn stroke_pieces<P: Clone>(pts: &[P], px: impl Fn(&P) -> (i32, i32)) -> Vec<Vec<P>> {
    let mut pieces: Vec<Vec<P>> = Vec::new();
    let mut cur: Vec<P> = Vec::new();
    let mut cur_px: Vec<(i32, i32)> = Vec::new();
    for p in pts {
        let q = px(p);
        if cur_px.last() == Some(&q) {
            continue;
        }
        if cur_px.len() >= 2 {
            let (a, b) = (cur_px[cur_px.len() - 2], cur_px[cur_px.len() - 1]);
            let u = (f64::from(b.0 - a.0), f64::from(b.1 - a.1));
            let v = (f64::from(q.0 - b.0), f64::from(q.1 - b.1));
            let cos = (u.0 * v.0 + u.1 * v.1) / ((u.0.hypot(u.1)) * (v.0.hypot(v.1)));
            if cos < -0.17 {
                let last = cur.last().cloned();
                pieces.push(std::mem::take(&mut cur));
                cur_px = vec![b];
                cur.extend(last);
            }
        }
        cur.push(p.clone());
        cur_px.push(q);
    }
    if cur.len() >= 2 {
        pieces.push(cur);
    }
    pieces
}

/// Draws `pts` as a thick line that renders cleanly (see [`stroke_pieces`]); no legend entry.
pub(crate) fn draw_line<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    pts: &[(X::ValueType, Y::ValueType)],
    style: ShapeStyle,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend,
    X: Ranged,
    Y: Ranged,
    X::ValueType: Clone + 'static,
    Y::ValueType: Clone + 'static,
{
    let pieces = stroke_pieces(pts, |p| chart.backend_coord(p));
    for piece in pieces {
        chart.draw_series(LineSeries::new(piece, style))?;
    }
    Ok(())
}

/// The house style of a chart's mesh: tick labels in `tick`-px text, axis descriptions in
/// `desc`-px text, light grey grid lines (the caller adds the axes' descriptions and formatters
/// and draws it).
pub(crate) fn house_mesh<'m, 'a, 'b, X, Y, DB>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    tick: u32,
    desc: u32,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB>
where
    X: Ranged,
    Y: Ranged,
    DB: DrawingBackend,
{
    mesh.label_style(text(tick))
        .axis_desc_style(text(desc))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(RGBColor(244, 244, 244))
}

/// Draws a chart's legend box in the house style: at `position`, `margin` px from its corner,
/// labels in `size`-px text on translucent white with a grey border.
pub(crate) fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    margin: u32,
    size: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(position)
        .margin(margin)
        .label_font(text(size))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(190, 190, 190))
        .draw()
}

/// Adds a legend entry drawn by `legend` without drawing anything in the chart.
pub(crate) fn legend_entry<'a, DB, X, Y, E, F>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    label: impl Into<String>,
    legend: F,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    X: Ranged,
    Y: Ranged,
    X::ValueType: Clone + 'static,
    Y::ValueType: Clone + 'static,
    E: plotters::element::IntoDynElement<'a, DB, (i32, i32)>,
    F: Fn((i32, i32)) -> E + 'a,
{
    chart
        .draw_series(std::iter::empty::<PathElement<(X::ValueType, Y::ValueType)>>())?
        .label(label)
        .legend(legend);
    Ok(())
}

/// A line legend symbol.
pub(crate) fn legend_line(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style)
}

/// Marker shapes, cycled per series.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Shape {
    /// Filled circle.
    Circle,
    /// Filled triangle.
    Triangle,
    /// Filled square.
    Square,
    /// Cross.
    Cross,
    /// Hollow circle.
    Ring,
}

impl Shape {
    /// The `i`-th shape of the cycle.
    pub fn nth(i: usize) -> Self {
        [
            Self::Circle,
            Self::Triangle,
            Self::Square,
            Self::Cross,
            Self::Ring,
        ][i % 5]
    }
}

/// A marker element: a circle, a filled polygon and an outline, placed at a data (or pixel)
/// coordinate. Unused parts are transparent, so every shape has this one type.
pub(crate) type Marker<C, DB> = ComposedElement<
    C,
    DB,
    Circle<(i32, i32), i32>,
    ComposedElement<(i32, i32), DB, Polygon<(i32, i32)>, PathElement<(i32, i32)>>,
>;

/// A marker of `shape` at `at` (data or pixel coordinates), `size` pixels across.
pub(crate) fn marker<DB: DrawingBackend, C>(
    shape: Shape,
    at: C,
    size: i32,
    color: RGBColor,
) -> Marker<C, DB> {
    let r = f64::from(size) / 2.0;
    let px = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    let none = TRANSPARENT.filled();
    let fill = color.filled();
    let line = color.stroke_width(2);
    let ri = (r.round() as i32).max(1);
    let (circle, poly, poly_style, path, path_style) = match shape {
        Shape::Circle => (Circle::new((0, 0), ri, fill), vec![], none, vec![], none),
        Shape::Ring => (Circle::new((0, 0), ri, line), vec![], none, vec![], none),
        Shape::Triangle => {
            let v = vec![
                px(0.0, -1.2 * r),
                px(1.1 * r, 0.8 * r),
                px(-1.1 * r, 0.8 * r),
            ];
            let mut outline = v.clone();
            outline.push(v[0]);
            (Circle::new((0, 0), 0, none), v, fill, outline, line)
        }
        Shape::Square => {
            let q = 0.85 * r;
            let v = vec![px(-q, -q), px(q, -q), px(q, q), px(-q, q)];
            let mut outline = v.clone();
            outline.push(v[0]);
            (Circle::new((0, 0), 0, none), v, fill, outline, line)
        }
        Shape::Cross => (
            Circle::new((0, 0), 0, none),
            vec![],
            none,
            vec![px(-r, -r), px(r, r), px(0.0, 0.0), px(-r, r), px(r, -r)],
            color.stroke_width(3),
        ),
    };
    EmptyElement::at(at)
        + circle
        + Polygon::new(poly, poly_style)
        + PathElement::new(path, path_style)
}

/// The error type of drawing on a bitmap.
pub(crate) type BitMapError =
    DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

/// Writes a PNG of `size` pixels drawn by `draw` to `path`, atomically (via `<stem>.tmp.png`),
/// with the fonts registered first.
pub(crate) fn write_png<F>(path: &Path, size: (u32, u32), draw: F) -> Result<(), ReportError>
where
    F: for<'a> FnOnce(
        &DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>,
    ) -> Result<(), BitMapError>,
{
    ensure_fonts()?;
    let tmp = super::io::tmp_path_keep_ext(path);
    super::io::write_via_tmp_path(path, &tmp, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        draw(&root).map_err(plot_err(path))?;
        root.present().map_err(plot_err(path))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(0.3), 0.5);
        assert_eq!(nice_step(0.5), 0.5);
        assert_eq!(nice_step(1.2), 2.0);
        assert_eq!(nice_step(7.0), 10.0);
        assert_eq!(nice_step(f64::NAN), 1.0);
    }

    #[test]
    fn ticks() {
        assert_eq!(tick(&0.30000000000000004), "0.3");
        assert_eq!(tick(&-0.0), "0");
        assert_eq!(tick(&2.0), "2");
        assert_eq!(log_tick(&0.001), "1e-3");
        assert_eq!(log_tick(&0.01), "0.01");
        assert_eq!(log_tick(&1000.0), "1000");
        assert_eq!(log_tick(&1e5), "1e5");
    }

    #[test]
    fn legend_avoids_data() {
        // Data in the upper right: the legend goes elsewhere.
        let pts = (0..50).map(|i| (0.9 + 0.001 * i as f64, 0.9));
        let pos = legend_corner(pts, (0.0, 1.0), (0.0, 1.0));
        assert!(matches!(pos, SeriesLabelPosition::UpperLeft));
    }

    #[test]
    fn stroke_pieces_split_reversals_and_drop_duplicates() {
        // A pulse up and straight back down within one pixel column, then on.
        let pts = [(0, 0), (1, 0), (1, 0), (2, 0), (2, 10), (2, 0), (3, 0)];
        let pieces = stroke_pieces(&pts, |p| *p);
        assert_eq!(
            pieces,
            vec![
                vec![(0, 0), (1, 0), (2, 0), (2, 10)],
                vec![(2, 10), (2, 0), (3, 0)]
            ]
        );
        // Right angles stay in one piece.
        let steps = [(0, 0), (5, 0), (5, 5), (10, 5)];
        assert_eq!(stroke_pieces(&steps, |p| *p).len(), 1);
        assert!(stroke_pieces(&[(1, 1), (1, 1)], |p| *p).is_empty());
    }

    #[test]
    fn padding_of_flat_ranges() {
        assert_eq!(padded(0.0, 0.0, 0.1), (-1.0, 1.0));
        let (lo, hi) = padded(0.0, 10.0, 0.1);
        assert!((lo + 1.0).abs() < 1e-12 && (hi - 11.0).abs() < 1e-12);
    }
}
