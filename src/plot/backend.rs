//! One drawing backend for both outputs of a figure: the PNG's RGB buffer and the SVG's
//! document. Every figure is drawn once per output through the same code, so the two show the
//! same panels, curves and labels.
//!
//! Shapes go to plotters' own bitmap and SVG backends unchanged. Text is the exception: in the
//! bitmap it is laid out with the embedded font by [`super::canvas`] (plotters' own glyph
//! placement drops left bearings), and in the SVG it stays text, set in DejaVu Sans at the size
//! and place the bitmap uses, so that the vector file can be edited and searched.

use super::canvas::{self, Style};
use plotters::prelude::*;
use plotters_backend::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind, FontFamily,
    FontTransform,
};

/// A line of text as a figure drew it: the text and its box in pixels, left-top inclusive and
/// right-bottom exclusive (turned text has its turned box).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextBox {
    /// The text.
    pub text: String,
    /// Left, top, right and bottom edges.
    pub rect: (i32, i32, i32, i32),
    /// Whether the line reads upward (a quarter turn counter-clockwise).
    pub vertical: bool,
}

std::thread_local! {
    /// Where the bitmap pass records its text while [`record_text`] runs.
    static TEXT_LOG: std::cell::RefCell<Option<Vec<TextBox>>> =
        const { std::cell::RefCell::new(None) };
}

/// Runs `f` and returns, beside its result, every line of text the figures it drew put in their
/// PNGs (on this thread), in drawing order: what layout checks read (is any text outside the
/// canvas, has each panel its legend).
pub fn record_text<R>(f: impl FnOnce() -> R) -> (R, Vec<TextBox>) {
    let before = TEXT_LOG.with(|l| l.borrow_mut().replace(Vec::new()));
    let r = f();
    let log = TEXT_LOG.with(|l| std::mem::replace(&mut *l.borrow_mut(), before));
    (r, log.unwrap_or_default())
}

/// Where a figure is drawn.
pub(crate) enum Backend<'a> {
    /// An RGB8 buffer, encoded as PNG afterwards.
    Bitmap(BitMapBackend<'a>),
    /// An SVG document in a string.
    Svg(SVGBackend<'a>),
}

/// An error of either backend, as text.
#[derive(Debug)]
pub(crate) struct BackendError(String);

impl std::fmt::Display for BackendError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BackendError {}

fn lift<E: std::error::Error + Send + Sync>(
    e: DrawingErrorKind<E>,
) -> DrawingErrorKind<BackendError> {
    match e {
        DrawingErrorKind::DrawingError(e) => {
            DrawingErrorKind::DrawingError(BackendError(e.to_string()))
        }
        DrawingErrorKind::FontError(e) => DrawingErrorKind::FontError(e),
    }
}

/// Calls the same method on whichever backend this is.
macro_rules! both {
    ($self:ident, $b:ident => $call:expr) => {
        match $self {
            Backend::Bitmap($b) => $call.map_err(lift),
            Backend::Svg($b) => $call.map_err(lift),
        }
    };
}

/// The family SVG text asks for: the embedded font first, then close metric matches.
const SVG_FAMILY: &str = "DejaVu Sans, Verdana, sans-serif";

/// DejaVu Sans's ascent and descent, in ems (hhea: 1901 and 483 of 2048 units). Text sizes in
/// microsurf are ascent-to-descent heights, as ab_glyph's pixel scale is; SVG sizes are ems.
const ASCENT_EM: f64 = 1901.0 / 2048.0;
const HEIGHT_EM: f64 = (1901.0 + 483.0) / 2048.0;

/// plotters' SVG backend writes `font-size` as the size ÷ 1.24 and puts a top-anchored line's
/// baseline 0.76 em below the anchor.
const SVG_SIZE_DIVISOR: f64 = 1.24;
const SVG_TOP_DY_EM: f64 = 0.76;

/// A text style handed to plotters' SVG backend: our family, an em size, and the anchor.
struct SvgText {
    color: BackendColor,
    size: f64,
    anchor: Pos,
    transform: FontTransform,
}

impl BackendTextStyle for SvgText {
    type FontError = std::convert::Infallible;

    fn color(&self) -> BackendColor {
        self.color
    }

    fn size(&self) -> f64 {
        self.size
    }

    fn transform(&self) -> FontTransform {
        self.transform.clone()
    }

    fn anchor(&self) -> Pos {
        self.anchor
    }

    fn family(&self) -> FontFamily<'_> {
        FontFamily::Name(SVG_FAMILY)
    }

    fn layout_box(&self, text: &str) -> Result<((i32, i32), (i32, i32)), Self::FontError> {
        let (w, h) = canvas::measure(text, &style_of(self.size, self.color));
        Ok(((0, 0), (w, h)))
    }

    fn draw<E, F: FnMut(i32, i32, BackendColor) -> Result<(), E>>(
        &self,
        _text: &str,
        _pos: BackendCoord,
        _draw: F,
    ) -> Result<Result<(), E>, Self::FontError> {
        // The SVG backend writes text elements and never rasterises.
        Ok(Ok(()))
    }
}

fn style_of(size: f64, c: BackendColor) -> Style {
    Style {
        size: size as f32,
        color: RGBColor(c.rgb.0, c.rgb.1, c.rgb.2),
    }
}

/// Offsets of an anchor from a line's top-left corner, for a `w` × `h` line.
fn anchor_offset(anchor: Pos, (w, h): (i32, i32)) -> (i32, i32) {
    let dx = match anchor.h_pos {
        HPos::Left => 0,
        HPos::Center => w / 2,
        HPos::Right => w,
    };
    let dy = match anchor.v_pos {
        VPos::Top => 0,
        VPos::Center => h / 2,
        VPos::Bottom => h,
    };
    (dx, dy)
}

impl Backend<'_> {
    /// Text in the bitmap: laid out with the embedded font, anchored and turned as asked.
    fn bitmap_text<S: BackendTextStyle>(
        b: &mut BitMapBackend<'_>,
        text: &str,
        style: &S,
        (x0, y0): BackendCoord,
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        let color = style.color();
        let st = style_of(style.size(), color);
        let (dx, dy) = anchor_offset(style.anchor(), canvas::measure(text, &st));
        let rotated = matches!(style.transform(), FontTransform::Rotate270);
        let (w, h) = b.get_size();
        TEXT_LOG.with(|l| {
            if let Some(log) = l.borrow_mut().as_mut() {
                let (tw, th) = canvas::measure(text, &st);
                let (l, t) = (-dx, -dy);
                let rect = if rotated {
                    (x0 + t, y0 - l - tw, x0 + t + th, y0 - l)
                } else {
                    (x0 + l, y0 + t, x0 + l + tw, y0 + t + th)
                };
                log.push(TextBox {
                    text: text.to_string(),
                    rect,
                    vertical: rotated,
                });
            }
        });
        let mut result = Ok(());
        canvas::layout(text, &st, |x, y, cov| {
            if result.is_err() || cov <= 0.0 {
                return;
            }
            let (ax, ay) = (x - dx, y - dy);
            // A quarter turn counter-clockwise reads upward: the line's x runs up the page.
            let (px, py) = if rotated {
                (x0 + ay, y0 - ax)
            } else {
                (x0 + ax, y0 + ay)
            };
            if px < 0 || py < 0 || px >= w as i32 || py >= h as i32 {
                return;
            }
            let c = BackendColor {
                alpha: color.alpha * f64::from(cov.min(1.0)),
                rgb: color.rgb,
            };
            result = b.draw_pixel((px, py), c).map_err(lift);
        });
        result
    }

    /// Text in the SVG: a text element whose baseline and size match the bitmap's layout.
    fn svg_text<S: BackendTextStyle>(
        b: &mut SVGBackend<'_>,
        text: &str,
        style: &S,
        (x0, y0): BackendCoord,
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        let size = style.size();
        let em = size / HEIGHT_EM;
        let anchor = style.anchor();
        let transform = style.transform();
        let (w, h) = canvas::measure(text, &style_of(size, style.color()));
        // Vertical anchoring through the line's box, as in the bitmap; horizontal anchoring is
        // left to the SVG renderer (text-anchor), so centred text stays centred whatever font
        // the viewer substitutes.
        let (_, dy) = anchor_offset(anchor, (w, h));
        let down = ((ASCENT_EM - SVG_TOP_DY_EM) * em).round() as i32 - dy;
        let rotated = matches!(transform, FontTransform::Rotate270);
        let pos = if rotated {
            (x0 + down, y0)
        } else {
            (x0, y0 + down)
        };
        let svg = SvgText {
            color: style.color(),
            size: em * SVG_SIZE_DIVISOR,
            anchor: Pos::new(anchor.h_pos, VPos::Top),
            transform,
        };
        b.draw_text(text, &svg, pos).map_err(lift)
    }
}

impl DrawingBackend for Backend<'_> {
    type ErrorType = BackendError;

    fn get_size(&self) -> (u32, u32) {
        match self {
            Backend::Bitmap(b) => b.get_size(),
            Backend::Svg(b) => b.get_size(),
        }
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<BackendError>> {
        both!(self, b => b.ensure_prepared())
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<BackendError>> {
        both!(self, b => b.present())
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        both!(self, b => b.draw_pixel(point, color))
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        both!(self, b => b.draw_line(from, to, style))
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        both!(self, b => b.draw_rect(upper_left, bottom_right, style, fill))
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        both!(self, b => b.draw_path(path, style))
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        both!(self, b => b.draw_circle(center, radius, style, fill))
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        both!(self, b => b.fill_polygon(vert, style))
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        if style.color().alpha == 0.0 {
            return Ok(());
        }
        match self {
            Backend::Bitmap(b) => Self::bitmap_text(b, text, style, pos),
            Backend::Svg(b) => Self::svg_text(b, text, style, pos),
        }
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<BackendError>> {
        let (w, h) = canvas::measure(text, &style_of(style.size(), style.color()));
        Ok((w.max(0) as u32, h.max(0) as u32))
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<BackendError>> {
        both!(self, b => b.blit_bitmap(pos, size, src))
    }
}
