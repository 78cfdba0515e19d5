//! Figures of closed-loop runs in the layout of the paper's Figs. 2–4, drawn with plotters: on
//! the left the state plane (the x–y plane, with heading arrows, for the Dubins car) with the
//! start x0, the target set and its centre, the FRS holding the intermediate target at a few
//! replans and the intermediate targets; on the right the control against time (zero-order
//! hold). [`compare_figure`] draws every policy of a scenario: their paths in one state plane,
//! each in its colour, width and dash, and one small control panel per policy on a shared time
//! axis. Every figure has one legend, under its panels, with an entry for each thing drawn and
//! nothing else; axes are labelled like trajectory.csv's columns (`x0 = position (m)`).
//!
//! Every figure is drawn once, as SVG ([`svg`]); [`encode`] makes the file in the format and
//! size asked for ([`FigureArgs`], `--format svg|png|pdf --size WIDTHxHEIGHT`): a PNG is the
//! SVG rasterised by resvg, a PDF the SVG converted by svg2pdf, both with DejaVu Sans, which
//! ships with the crate (`controller/lab/assets/`, Bitstream Vera licence), and no system font,
//! so they are the same on every machine. The sweep's figure ([`crate::sweep::figure`]) takes
//! the same path.

mod compare;
mod control;
mod encode;
mod plane;
mod run;
pub(crate) mod style;
#[cfg(test)]
pub(crate) mod tests;

use crate::experiment::Experiment;
pub use compare::CompareFigure;
pub use encode::{
    Area, Drawing, Figure, FigureArgs, FigureFormat, MAX_SIDE, MIN_SIDE, Size, SizeError, encode,
    layout_size, parse_size, svg,
};
pub(crate) use encode::{png, rgb};
pub use run::RunFigure;
pub use style::SS;

/// The natural size of a run's figure (pixels); a comparison is as wide and taller for more
/// than three policies.
pub const SIZE: (u32, u32) = (1200, 570);

/// Why a figure could not be drawn or encoded (the figures of runs, [`crate::sweep::figure`]).
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters could not draw (its error is generic over the backend: kept as its text); a
    /// bug, or an output the backend cannot write.
    #[error("cannot draw the figure: {message}")]
    Draw {
        /// plotters' error (its `Debug` text).
        message: String,
    },
    /// usvg could not read the drawn SVG (a bug).
    #[error("cannot read the drawn SVG: {message}")]
    Svg {
        /// usvg's error.
        message: String,
    },
    /// The PNG could not be made (its pixels allocated or encoded).
    #[error("cannot make the PNG: {message}")]
    Png {
        /// The reason.
        message: String,
    },
    /// svg2pdf could not convert the SVG.
    #[error("cannot make the PDF: {message}")]
    Pdf {
        /// svg2pdf's error.
        message: String,
    },
    /// The size asked for is refused.
    #[error(transparent)]
    Size(#[from] SizeError),
}

/// The run's figure as a file in `args`' format and size.
///
/// # Errors
/// As [`encode`].
pub fn figure(e: &Experiment, args: &FigureArgs) -> Result<Figure, PlotError> {
    encode(&RunFigure(e), args)
}

/// Several runs of one scenario (one per policy) as a file in `args`' format and size, as in
/// the paper's Figs. 2 and 3.
///
/// # Errors
/// As [`encode`].
pub fn compare_figure(runs: &[&Experiment], args: &FigureArgs) -> Result<Figure, PlotError> {
    encode(&CompareFigure(runs), args)
}

/// The run's figure as an SVG document of [`SIZE`].
///
/// # Errors
/// [`PlotError::Draw`], plotters' error (none is expected: the drawing is into a string).
pub fn render(e: &Experiment) -> Result<String, PlotError> {
    svg(&RunFigure(e), None)
}

/// The run's figure as RGB pixels of [`SIZE`] (3 bytes a pixel, rows top to bottom).
///
/// # Errors
/// [`PlotError::Draw`], [`PlotError::Svg`] or [`PlotError::Png`] (none is expected).
pub fn render_pixels(e: &Experiment) -> Result<Vec<u8>, PlotError> {
    Ok(rgb(&render(e)?)?.0)
}

/// The run's figure as PNG bytes of [`SIZE`].
///
/// # Errors
/// [`PlotError::Draw`], [`PlotError::Svg`] or [`PlotError::Png`] (none is expected).
pub fn render_png(e: &Experiment) -> Result<Vec<u8>, PlotError> {
    png(&render(e)?)
}

/// Several runs of one scenario (one per policy) as an SVG document at its natural size.
///
/// # Errors
/// [`PlotError::Draw`], plotters' error.
pub fn render_compare(runs: &[&Experiment]) -> Result<String, PlotError> {
    svg(&CompareFigure(runs), None)
}

/// [`render_compare`] as RGB pixels (3 bytes a pixel) and the figure's size.
///
/// # Errors
/// [`PlotError::Draw`], [`PlotError::Svg`] or [`PlotError::Png`] (none is expected).
pub fn render_compare_pixels(runs: &[&Experiment]) -> Result<(Vec<u8>, Size), PlotError> {
    rgb(&render_compare(runs)?)
}

/// [`render_compare`] as PNG bytes.
///
/// # Errors
/// [`PlotError::Draw`], [`PlotError::Svg`] or [`PlotError::Png`] (none is expected).
pub fn render_compare_png(runs: &[&Experiment]) -> Result<Vec<u8>, PlotError> {
    png(&render_compare(runs)?)
}
