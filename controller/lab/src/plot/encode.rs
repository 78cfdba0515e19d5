//! One way from a figure to its file: plotters draws the SVG once ([`svg`]), at a layout that
//! fills the requested size's aspect ratio; a PNG is that SVG rasterised by resvg and a PDF is
//! the same parsed tree (usvg) converted by svg2pdf. Both load the shipped DejaVu Sans into
//! their font database and no system font, so a PNG or PDF is the same on every machine and
//! its text is spaced as plotters measured it.

use super::PlotError;
use super::SS;
use super::style::{FONT_BYTES, err, fonts};
use plotters::coord::Shift;
use plotters::prelude::*;
use resvg::{tiny_skia, usvg};
use std::sync::{Arc, OnceLock};

/// The family name of the shipped font (what usvg resolves `sans-serif` to).
const FAMILY: &str = "DejaVu Sans";

/// The smallest and largest side of a figure (pixels).
pub const MIN_SIDE: u32 = 100;
/// See [`MIN_SIDE`].
pub const MAX_SIDE: u32 = 10_000;

/// A figure's file format.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FigureFormat {
    /// SVG, as plotters draws it (text left to the viewer's fonts, DejaVu Sans named first).
    #[default]
    Svg,
    /// PNG, the SVG rasterised with the shipped DejaVu Sans.
    Png,
    /// PDF (vector, selectable text), the SVG converted with the shipped DejaVu Sans embedded.
    Pdf,
}

impl FigureFormat {
    /// The file extension, without the dot: `svg`, `png`, `pdf`.
    #[must_use]
    pub const fn extension(self) -> &'static str {
        match self {
            Self::Svg => "svg",
            Self::Png => "png",
            Self::Pdf => "pdf",
        }
    }
}

/// A figure's size in pixels (a PDF's page is this at 96 dpi).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size {
    /// Width (pixels).
    pub width: u32,
    /// Height (pixels).
    pub height: u32,
}

impl Size {
    /// A size; not checked against [`MIN_SIDE`] and [`MAX_SIDE`] ([`parse_size`] checks).
    #[must_use]
    pub const fn new(width: u32, height: u32) -> Self {
        Self { width, height }
    }
}

impl std::fmt::Display for Size {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

/// Why a figure size was refused; the message names the accepted form.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SizeError {
    /// Not two whole numbers joined by `x`.
    #[error(
        "figure size {given:?} is not WIDTHxHEIGHT: two whole numbers of pixels joined by x, \
         e.g. 1200x570"
    )]
    Malformed {
        /// The text given.
        given: String,
    },
    /// A side out of [`MIN_SIDE`]..=[`MAX_SIDE`].
    #[error(
        "figure size {given:?}: each side of WIDTHxHEIGHT must be from {MIN_SIDE} to {MAX_SIDE} \
         pixels, e.g. 1200x570"
    )]
    OutOfRange {
        /// The text given.
        given: String,
    },
}

/// Parses `WIDTHxHEIGHT` (pixels, each from [`MIN_SIDE`] to [`MAX_SIDE`]): the `--size` value.
///
/// # Errors
/// [`SizeError::Malformed`] for anything but two whole numbers joined by `x` (or `X`),
/// [`SizeError::OutOfRange`] for a side out of range.
pub fn parse_size(s: &str) -> Result<Size, SizeError> {
    let malformed = || SizeError::Malformed {
        given: s.to_string(),
    };
    let (w, h) = s.trim().split_once(['x', 'X']).ok_or_else(malformed)?;
    let side = |v: &str| -> Result<u64, SizeError> {
        if v.is_empty() || !v.bytes().all(|b| b.is_ascii_digit()) {
            return Err(malformed());
        }
        // All digits: only too many of them fail, and that is out of range.
        Ok(v.parse::<u64>().unwrap_or(u64::MAX))
    };
    let (w, h) = (side(w)?, side(h)?);
    let ok = |v: u64| (u64::from(MIN_SIDE)..=u64::from(MAX_SIDE)).contains(&v);
    if !(ok(w) && ok(h)) {
        return Err(SizeError::OutOfRange {
            given: s.to_string(),
        });
    }
    // In range, so they fit.
    Ok(Size::new(w as u32, h as u32))
}

impl std::str::FromStr for Size {
    type Err = SizeError;
    fn from_str(s: &str) -> Result<Self, SizeError> {
        parse_size(s)
    }
}

/// The figure options of a command (flatten them into its arguments).
#[derive(clap::Args, Clone, Debug, Default, PartialEq, Eq)]
pub struct FigureArgs {
    /// The figure's file format: svg, png or pdf (PNG and PDF are made from the SVG with the
    /// shipped DejaVu Sans, the same on every machine)
    #[arg(long, value_enum, default_value_t = FigureFormat::Svg)]
    pub format: FigureFormat,
    /// The figure's size in pixels, WIDTHxHEIGHT, each side 100 to 10000 (default: the
    /// figure's own, 1200 wide). Text and lines scale with the figure; the panels fill its
    /// aspect ratio
    #[arg(long, value_name = "WIDTHxHEIGHT", value_parser = parse_size)]
    pub size: Option<Size>,
}

/// A figure's file: its bytes, extension and size.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Figure {
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// Its extension (`svg`, `png`, `pdf`), without the dot.
    pub extension: &'static str,
    /// Its size (pixels).
    pub size: Size,
}

/// The drawing area a figure is drawn on (SVG, [`SS`] drawing units a layout pixel).
pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A figure that can be drawn at any layout size: a run, a comparison, a sweep.
pub trait Drawing {
    /// Its own size (layout pixels): the size of its file when none is asked for.
    fn natural_size(&self) -> Size;

    /// Draws it on `area`, `layout` layout pixels ([`SS`] times as many drawing units), at
    /// least [`Drawing::natural_size`] on both sides.
    ///
    /// # Errors
    /// [`PlotError::Draw`], plotters' error.
    fn draw(&self, area: &Area<'_>, layout: Size) -> Result<(), PlotError>;
}

/// The layout for a figure of `natural` size drawn into `out` pixels: the natural size
/// stretched along one side to `out`'s aspect ratio, so the figure is scaled by
/// min(out / natural) and its panels fill the rest.
#[must_use]
pub fn layout_size(natural: Size, out: Size) -> Size {
    let (nw, nh) = (f64::from(natural.width), f64::from(natural.height));
    let (w, h) = (f64::from(out.width), f64::from(out.height));
    let scale = (w / nw).min(h / nh);
    let side = |v: f64, n: u32| ((v / scale).round() as u32).max(n);
    Size::new(side(w, natural.width), side(h, natural.height))
}

/// The figure as an SVG document of `size` (default: its natural size).
///
/// # Errors
/// [`PlotError::Size`] for a side out of [`MIN_SIDE`]..=[`MAX_SIDE`]; [`PlotError::Draw`],
/// plotters' error (none is expected: the drawing is into a string).
pub fn svg(d: &dyn Drawing, size: Option<Size>) -> Result<String, PlotError> {
    fonts();
    let natural = d.natural_size();
    let out = size.unwrap_or(natural);
    let ok = |v: u32| (MIN_SIDE..=MAX_SIDE).contains(&v);
    if !(ok(out.width) && ok(out.height)) {
        return Err(PlotError::Size(SizeError::OutOfRange {
            given: out.to_string(),
        }));
    }
    let layout = layout_size(natural, out);
    let units = (
        layout.width * SS.unsigned_abs(),
        layout.height * SS.unsigned_abs(),
    );
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, units).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        d.draw(&root, layout)?;
        root.present().map_err(err)?;
    }
    // The document is drawn in drawing units; its width and height are the figure's pixels
    // (the viewBox keeps the units), and its text names the shipped font first.
    let header = format!("<svg width=\"{}\" height=\"{}\"", units.0, units.1);
    let sized = format!("<svg width=\"{}\" height=\"{}\"", out.width, out.height);
    if !s.starts_with(&header) {
        return Err(PlotError::Draw {
            message: "plotters' SVG header is not the one expected".into(),
        });
    }
    Ok(s.replacen(&header, &sized, 1).replace(
        "font-family=\"sans-serif\"",
        "font-family=\"DejaVu Sans, sans-serif\"",
    ))
}

/// The figure as a file in `args`' format and size: the one path of every figure.
///
/// # Errors
/// [`PlotError::Size`] (a side out of range), [`PlotError::Draw`] (plotters),
/// [`PlotError::Svg`], [`PlotError::Png`] or [`PlotError::Pdf`] (the conversion of the SVG;
/// none is expected).
pub fn encode(d: &dyn Drawing, args: &FigureArgs) -> Result<Figure, PlotError> {
    let size = args.size.unwrap_or_else(|| d.natural_size());
    let svg = svg(d, Some(size))?;
    let bytes = match args.format {
        FigureFormat::Svg => svg.into_bytes(),
        FigureFormat::Png => png(&svg)?,
        FigureFormat::Pdf => pdf(&svg)?,
    };
    Ok(Figure {
        bytes,
        extension: args.format.extension(),
        size,
    })
}

/// The font database of every conversion: the shipped font alone, `sans-serif` mapped to it.
fn fontdb() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(FONT_BYTES.to_vec());
        db.set_sans_serif_family(FAMILY);
        Arc::new(db)
    })
    .clone()
}

/// The SVG parsed by usvg with the shipped font.
fn tree(svg: &str) -> Result<usvg::Tree, PlotError> {
    let opt = usvg::Options {
        font_family: FAMILY.to_string(),
        fontdb: fontdb(),
        ..usvg::Options::default()
    };
    usvg::Tree::from_str(svg, &opt).map_err(|e| PlotError::Svg {
        message: e.to_string(),
    })
}

/// The SVG rasterised on white at its size.
pub(crate) fn pixmap(svg: &str) -> Result<tiny_skia::Pixmap, PlotError> {
    let tree = tree(svg)?;
    let size = tree.size().to_int_size();
    let mut pm = tiny_skia::Pixmap::new(size.width(), size.height()).ok_or(PlotError::Png {
        message: format!("cannot allocate {}x{} pixels", size.width(), size.height()),
    })?;
    pm.fill(tiny_skia::Color::WHITE);
    resvg::render(&tree, tiny_skia::Transform::identity(), &mut pm.as_mut());
    Ok(pm)
}

/// The SVG rasterised as RGB bytes (3 a pixel, rows top to bottom) and its size.
pub(crate) fn rgb(svg: &str) -> Result<(Vec<u8>, Size), PlotError> {
    let pm = pixmap(svg)?;
    // Opaque (drawn on white), so the premultiplied RGBA is plain RGB and alpha 255.
    let bytes = pm
        .data()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok((bytes, Size::new(pm.width(), pm.height())))
}

/// The SVG as PNG bytes.
pub(crate) fn png(svg: &str) -> Result<Vec<u8>, PlotError> {
    pixmap(svg)?.encode_png().map_err(|e| PlotError::Png {
        message: e.to_string(),
    })
}

/// The SVG as a one-page PDF (its size at 96 dpi, the font embedded as selectable text).
pub(crate) fn pdf(svg: &str) -> Result<Vec<u8>, PlotError> {
    let tree = tree(svg)?;
    svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions { dpi: 96.0 },
    )
    .map_err(|e| PlotError::Pdf {
        message: e.to_string(),
    })
}
