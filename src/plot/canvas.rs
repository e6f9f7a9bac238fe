//! What every picture shares: the embedded font and its text layout, an RGB canvas drawn with
//! plotters, the PNG encoder (written atomically by [`crate::io::atomic`]), the colour map and value scales, and number formatting for tick labels.

use crate::{Error, Result};
use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

pub(crate) use super::backend::Backend;
use std::sync::LazyLock;

/// DejaVu Sans (Bitstream Vera licence, see assets/fonts/DejaVuSans-LICENSE.txt), embedded so
/// that text never depends on the fonts installed on the machine.
static FONT_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// A drawing area over a figure's RGB buffer or its SVG document.
pub(crate) type Area<'a> = DrawingArea<Backend<'a>, Shift>;

/// Errors while drawing; plotters' error types are turned into [`Error::Encode`].
pub(crate) type DrawResult<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Renders a `w` × `h` picture through `draw` onto a white canvas twice: as a PNG written to
/// `path` and as an SVG written beside it (`path` with the extension `svg`), both atomically.
/// The same drawing code makes both, so they hold the same panels, curves and labels; in the
/// SVG, lines and text are vectors and per-pixel maps are embedded PNG images.
pub(crate) fn render_png(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl Fn(&Area) -> DrawResult,
) -> Result<()> {
    let what = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    );
    let fail = |e: Box<dyn std::error::Error>| Error::Encode {
        what: what.clone(),
        message: e.to_string(),
    };
    let paint = |backend: Backend| -> DrawResult {
        let root = backend.into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
        Ok(())
    };
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    paint(Backend::Bitmap(BitMapBackend::with_buffer(
        &mut buf,
        (w, h),
    )))
    .map_err(fail)?;
    let mut svg = String::new();
    paint(Backend::Svg(SVGBackend::with_string(&mut svg, (w, h)))).map_err(fail)?;
    let png = encode_png(&buf, w, h, &what)?;
    // Both files are complete before either replaces an old one.
    crate::io::atomic::write_file_atomic(path, &png)?;
    crate::io::atomic::write_file_atomic(&svg_path(path), svg.as_bytes())
}

/// The files a figure rendered to `path` ([`render_png`]) makes: the PNG, then its SVG twin.
pub(crate) fn png_and_svg(path: std::path::PathBuf) -> [std::path::PathBuf; 2] {
    let svg = svg_path(&path);
    [path, svg]
}

/// Where the SVG twin of the PNG at `path` goes.
pub(crate) fn svg_path(path: &Path) -> std::path::PathBuf {
    path.with_extension("svg")
}

/// PNG bytes of an RGB8 buffer.
pub(crate) fn encode_png(rgb: &[u8], w: u32, h: u32, what: &str) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgb, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::Encode {
            what: what.into(),
            message: e.to_string(),
        })?;
    Ok(out)
}

/// A text style: pixel size (the font's ascent-to-descent height) and colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Style {
    pub size: f32,
    pub color: RGBColor,
}

impl Style {
    /// The same style in another colour.
    pub fn color(self, c: &RGBColor) -> Self {
        Self { color: *c, ..self }
    }
}

/// Black text of the embedded font, `size` pixels high.
pub(crate) fn font(size: f64) -> Style {
    Style {
        size: size as f32,
        color: BLACK,
    }
}

static GLYPHS: LazyLock<FontRef<'static>> = LazyLock::new(|| {
    FontRef::try_from_slice(FONT_TTF).expect("the embedded font is a valid TrueType font")
});

/// Lays `s` out on one line with its top-left at (0, 0): calls `plot(x, y, coverage)` for every
/// covered pixel and returns the (width, height) of the line.
///
/// Glyphs are placed at their advance widths plus kerning, each with its own bearings, from
/// the font's ascent; plotters' own ab_glyph text drops the left bearings (letters after a
/// stem drift apart) and rounds glyph tops, so all text is drawn here instead.
pub(crate) fn layout(s: &str, st: &Style, mut plot: impl FnMut(i32, i32, f32)) -> (i32, i32) {
    let font = &*GLYPHS;
    let scaled = font.as_scaled(PxScale::from(st.size));
    let ascent = scaled.ascent();
    let mut pen = 0.0f32;
    let mut prev = None;
    for c in s.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            pen += scaled.kern(p, id);
        }
        let glyph = id.with_scale_and_position(st.size, point(pen, ascent));
        if let Some(o) = font.outline_glyph(glyph) {
            let b = o.px_bounds();
            o.draw(|x, y, cov| plot(b.min.x as i32 + x as i32, b.min.y as i32 + y as i32, cov));
        }
        pen += scaled.h_advance(id);
        prev = Some(id);
    }
    (pen.ceil() as i32, (ascent - scaled.descent()).ceil() as i32)
}

/// (width, height) of `s` in `st`, pixels.
pub(crate) fn measure(s: &str, st: &Style) -> (i32, i32) {
    layout(s, st, |_, _, _| {})
}

/// `label` broken at spaces into lines at most `width` pixels wide in `style`, so that no label
/// runs into its neighbours; a word wider than a line breaks after its hyphens, and a piece still
/// too wide wherever it must. Nothing is dropped.
pub(crate) fn wrap(label: &str, width: i32, style: &Style) -> Vec<String> {
    let fits = |s: &str| measure(s, style).0 <= width;
    let mut lines: Vec<String> = Vec::new();
    for word in label.split_whitespace() {
        for (k, piece) in split_to_fit(word, &fits).into_iter().enumerate() {
            if let Some(l) = lines.last_mut() {
                let joined = if k == 0 {
                    format!("{l} {piece}")
                } else {
                    format!("{l}{piece}")
                };
                if fits(&joined) {
                    *l = joined;
                    continue;
                }
            }
            lines.push(piece);
        }
    }
    lines
}

/// `word` in pieces that each fit: the word itself, else its parts after each hyphen, a part
/// still too wide cut into the longest runs of characters that fit (at least one each).
fn split_to_fit(word: &str, fits: &dyn Fn(&str) -> bool) -> Vec<String> {
    if fits(word) {
        return vec![word.to_string()];
    }
    let mut parts = Vec::new();
    let mut cur = String::new();
    for c in word.chars() {
        cur.push(c);
        if c == '-' {
            parts.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        parts.push(cur);
    }
    let mut out = Vec::new();
    for p in parts {
        let mut cur = String::new();
        for c in p.chars() {
            cur.push(c);
            if !fits(&cur) && cur.chars().count() > 1 {
                cur.pop();
                out.push(std::mem::take(&mut cur));
                cur.push(c);
            }
        }
        if !cur.is_empty() {
            out.push(cur);
        }
    }
    out
}

/// Draws `s` at `pos` (pixels of `area`) anchored as `anchor` says; `rotated` turns it a
/// quarter turn counter-clockwise (reading upward) about the anchor. The backend lays the
/// text out with the embedded font (bitmap) or writes it as text (SVG).
fn draw(
    area: &Area,
    s: &str,
    pos: (i32, i32),
    st: &Style,
    anchor: (HPos, VPos),
    rotated: bool,
) -> DrawResult {
    let mut style = TextStyle::from(("DejaVu Sans", f64::from(st.size)).into_font())
        .color(&st.color)
        .pos(Pos::new(anchor.0, anchor.1));
    if rotated {
        style = style.transform(FontTransform::Rotate270);
    }
    area.draw_text(s, &style, pos)?;
    Ok(())
}

/// Draws `s` with its top-left corner at `pos`.
pub(crate) fn text(area: &Area, s: &str, pos: (i32, i32), st: &Style) -> DrawResult {
    draw(area, s, pos, st, (HPos::Left, VPos::Top), false)
}

/// Draws `s` centred horizontally on `x`, top at `y`.
pub(crate) fn text_centred(area: &Area, s: &str, pos: (i32, i32), st: &Style) -> DrawResult {
    draw(area, s, pos, st, (HPos::Center, VPos::Top), false)
}

/// Draws `s` ending at `x` (right-aligned), top at `y`.
pub(crate) fn text_right(area: &Area, s: &str, pos: (i32, i32), st: &Style) -> DrawResult {
    draw(area, s, pos, st, (HPos::Right, VPos::Top), false)
}

/// Colours of overlay curves, in order (Okabe–Ito, readable by colour-blind viewers).
pub(crate) const PALETTE: [RGBColor; 7] = [
    RGBColor(213, 94, 0),
    RGBColor(0, 114, 178),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(120, 120, 120),
];

/// The colour of overlay `i`.
pub(crate) fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The viridis colour map at t ∈ [0, 1] (van der Walt and Smith's perceptually uniform map,
/// as the `colorous` crate tabulates it from matplotlib's data); t outside [0, 1] is clamped
/// and NaN maps to the bottom.
pub(crate) fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let c = colorous::VIRIDIS.eval_continuous(t);
    RGBColor(c.r, c.g, c.b)
}

/// A map from BRDF values to [0, 1]: linear over [0, max] or logarithmic over
/// [max / 10^decades, max] (values below the range map to 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Scale {
    pub log: bool,
    pub lo: f64,
    pub hi: f64,
}

impl Scale {
    /// A scale whose top is `max` rounded up to a readable value: a decade for log scales
    /// (spanning `decades` decades), a "nice" number for linear ones.
    pub fn new(max: f64, log: bool, decades: f64) -> Self {
        let max = if max.is_finite() && max > 0.0 {
            max
        } else {
            1.0
        };
        if log {
            let hi = 10f64.powf(max.log10().ceil());
            Self {
                log,
                lo: hi / 10f64.powf(decades.max(0.5)),
                hi,
            }
        } else {
            Self {
                log,
                lo: 0.0,
                hi: nice_ceil(max),
            }
        }
    }

    /// Position of `v` in [0, 1] (clamped).
    pub fn unit(&self, v: f64) -> f64 {
        let t = if self.log {
            if v <= self.lo || !v.is_finite() {
                0.0
            } else {
                (v / self.lo).log10() / (self.hi / self.lo).log10()
            }
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        t.clamp(0.0, 1.0)
    }

    /// Tick values: every decade (log) or 4 to 6 round steps (linear).
    pub fn ticks(&self) -> Vec<f64> {
        if self.log {
            let (a, b) = (
                self.lo.log10().round() as i32,
                self.hi.log10().round() as i32,
            );
            let step = ((b - a) as f64 / 6.0).ceil().max(1.0) as i32;
            (a..=b)
                .rev()
                .step_by(step as usize)
                .map(|k| 10f64.powi(k))
                .collect()
        } else {
            let step = nice_step(self.hi - self.lo, 5);
            let n = ((self.hi - self.lo) / step + 1e-9).floor() as usize;
            (0..=n).map(|i| self.lo + i as f64 * step).collect()
        }
    }
}

/// The smallest of 1, 2, 2.5, 5 × 10^k that is ≥ x.
pub(crate) fn nice_ceil(x: f64) -> f64 {
    let e = 10f64.powf(x.log10().floor());
    for m in [1.0, 2.0, 2.5, 5.0, 10.0] {
        if m * e >= x * (1.0 - 1e-12) {
            return m * e;
        }
    }
    10.0 * e
}

/// A round step (1, 2 or 5 × 10^k) that divides `span` into about `n` parts.
pub(crate) fn nice_step(span: f64, n: usize) -> f64 {
    let raw = span / n as f64;
    let e = 10f64.powf(raw.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * e >= raw * (1.0 - 1e-12) {
            return m * e;
        }
    }
    10.0 * e
}

/// A short label for a tick value: `0.25`, `40`, `0.001`, `10000`, and `1e-4`, `1e5` beyond
/// (a log axis of four decades reads in one notation from 0.001 to 10).
pub(crate) fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        let k = a.log10();
        if (k - k.round()).abs() < 1e-9 {
            format!("{}1e{}", if v < 0.0 { "-" } else { "" }, k.round() as i32)
        } else {
            format!("{v:.1e}")
        }
    } else {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// A number as a short label with the given significant digits (`0.3`, `1e-4`).
pub(crate) fn short(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e5).contains(&v.abs()) {
        let s = format!("{v:.2e}");
        // 1.00e-4 -> 1e-4
        match s.split_once('e') {
            Some((m, e)) => {
                let m = m.trim_end_matches('0').trim_end_matches('.');
                format!("{m}e{e}")
            }
            None => s,
        }
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_font_parses_and_lays_out_text() {
        let style = font(20.0);
        let (w, h) = measure("BRDF (1/sr)", &style);
        assert!(w > 60 && w < 200 && (18..=26).contains(&h), "{w} x {h}");
        // Bearings and kerning are honoured: "ii" is twice as wide as "i" and no pixel of a
        // glyph lies left of the origin.
        let (wi, _) = measure("i", &style);
        assert_eq!(measure("ii", &style).0, 2 * wi);
        let mut min_x = i32::MAX;
        layout("θi", &style, |x, _, _| min_x = min_x.min(x));
        assert!(min_x >= 0, "{min_x}");
        let mut buf = vec![255u8; 200 * 50 * 3];
        {
            let root = Backend::Bitmap(BitMapBackend::with_buffer(&mut buf, (200, 50)))
                .into_drawing_area();
            text(&root, "θo 90°", (5, 10), &style).unwrap();
            draw(
                &root,
                "up",
                (150, 25),
                &style,
                (HPos::Center, VPos::Top),
                true,
            )
            .unwrap();
            root.present().unwrap();
        }
        assert!(buf.iter().any(|&b| b < 100), "text drew no dark pixel");
    }

    #[test]
    fn scales_map_and_tick_readably() {
        let s = Scale::new(3.7, false, 0.0);
        assert_eq!(s.hi, 5.0);
        assert_eq!(s.ticks(), [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(s.unit(2.5), 0.5);
        let l = Scale::new(37.0, true, 4.0);
        assert_eq!((l.lo, l.hi), (0.01, 100.0));
        assert!((l.unit(1.0) - 0.5).abs() < 1e-12);
        assert_eq!(l.unit(0.0), 0.0);
        assert_eq!(l.ticks().len(), 5);
        assert_eq!(tick_label(0.001), "0.001");
        assert_eq!(tick_label(0.0025), "0.0025");
        assert_eq!(tick_label(0.1 + 0.2), "0.3");
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(10000.0), "10000");
        assert_eq!(tick_label(1e-4), "1e-4");
        assert_eq!(tick_label(1e5), "1e5");
        assert_eq!(short(1e-4), "1e-4");
        assert_eq!(short(0.3), "0.3");
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
    }
}
