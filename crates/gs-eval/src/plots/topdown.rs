//! Top-down plots with equal axis scales: an estimated trajectory against ground truth, and
//! 3D people tracks against ground-truth tracks.

use super::{padded_range, plot_err, CAPTION_FONT, LABEL_AREA, LABEL_FONT, MARGIN};
use crate::Result;
use nalgebra::{Point3, Vector3};
use plotters::prelude::*;
use std::path::Path;

/// Image size, pixels (square, so equal ranges give equal scales).
const SIZE: (u32, u32) = (1000, 1000);

/// Which two coordinates are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plane {
    /// x right, y up (TUM/mocap worlds with z up).
    XY,
    /// x right, z up the page (camera frames: x right, y down, z forward).
    XZ,
    /// y right, z up the page.
    YZ,
}

impl Plane {
    /// The plane that drops the coordinate with the smallest extent over `points`.
    pub fn auto(points: &[Vector3<f64>]) -> Self {
        let extent = |k: usize| {
            let (lo, hi) = padded_range(points.iter().map(|p| p[k]));
            hi - lo
        };
        let e = [extent(0), extent(1), extent(2)];
        if e[2] <= e[0] && e[2] <= e[1] {
            Plane::XY
        } else if e[1] <= e[0] {
            Plane::XZ
        } else {
            Plane::YZ
        }
    }

    fn axes(self) -> (usize, usize, &'static str, &'static str) {
        match self {
            Plane::XY => (0, 1, "x [m]", "y [m]"),
            Plane::XZ => (0, 2, "x [m]", "z [m]"),
            Plane::YZ => (1, 2, "y [m]", "z [m]"),
        }
    }
}

/// A 3D track for plotting: id and head positions in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct Track3d {
    /// Track or person id.
    pub id: i64,
    /// Positions, metres.
    pub points: Vec<Point3<f64>>,
}

/// Series to draw: legend label (none: not listed), colour, dashed (ground truth) or solid, points.
type Series = (Option<String>, RGBAColor, bool, Vec<(f64, f64)>);

/// Tracks listed by id in the legend; more would cover the plot.
const MAX_LEGEND_TRACKS: usize = 12;

fn draw(path: &Path, title: &str, plane: Plane, series: &[Series]) -> Result<()> {
    let (_, _, xl, yl) = plane.axes();
    let xr = padded_range(series.iter().flat_map(|s| s.3.iter().map(|p| p.0)));
    let yr = padded_range(series.iter().flat_map(|s| s.3.iter().map(|p| p.1)));
    // Equal scales: widen the narrower range around its centre.
    let span = (xr.1 - xr.0).max(yr.1 - yr.0) / 2.0;
    let (xc, yc) = ((xr.0 + xr.1) / 2.0, (yr.0 + yr.1) / 2.0);
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", CAPTION_FONT))
        .margin(MARGIN)
        .x_label_area_size(LABEL_AREA)
        .y_label_area_size(LABEL_AREA + 10)
        .build_cartesian_2d(xc - span..xc + span, yc - span..yc + span)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc(xl)
        .y_desc(yl)
        .label_style(("sans-serif", LABEL_FONT))
        .draw()
        .map_err(|e| plot_err(path, e))?;
    for (label, color, dashed, pts) in series {
        let style = color.stroke_width(if *dashed { 2 } else { 3 });
        let drawn = if *dashed {
            chart.draw_series(DashedLineSeries::new(pts.iter().copied(), 8, 5, style))
        } else {
            chart.draw_series(LineSeries::new(pts.iter().copied(), style))
        }
        .map_err(|e| plot_err(path, e))?;
        if let Some(label) = label {
            let legend_style = *color;
            drawn.label(label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], legend_style.stroke_width(3))
            });
        }
    }
    if series.iter().any(|s| s.0.is_some()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", LABEL_FONT))
            .draw()
            .map_err(|e| plot_err(path, e))?;
    }
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}

fn project(plane: Plane, p: &Vector3<f64>) -> (f64, f64) {
    let (a, b, _, _) = plane.axes();
    (p[a], p[b])
}

/// Writes a top-down PNG of an estimated trajectory (solid red) against ground truth (dashed
/// black); positions in metres, `plane` picks the drawn coordinates (see [`Plane::auto`]).
pub fn plot_trajectory_topdown(
    path: &Path,
    gt: &[Vector3<f64>],
    est: &[Vector3<f64>],
    plane: Plane,
    title: &str,
) -> Result<()> {
    let series = vec![
        (
            Some("ground truth".to_string()),
            BLACK.to_rgba(),
            true,
            gt.iter().map(|p| project(plane, p)).collect(),
        ),
        (
            Some("estimate".to_string()),
            RED.to_rgba(),
            false,
            est.iter().map(|p| project(plane, p)).collect(),
        ),
    ];
    draw(path, title, plane, &series)
}

/// Writes a top-down PNG of 3D tracks (solid, one colour each) against ground-truth tracks
/// (dashed grey); the legend names the first tracks.
pub fn plot_tracks3d_topdown(
    path: &Path,
    gt: &[Track3d],
    tracks: &[Track3d],
    plane: Plane,
    title: &str,
) -> Result<()> {
    let grey = RGBColor(120, 120, 120).to_rgba();
    let mut series: Vec<Series> = gt
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let pts = t.points.iter().map(|p| project(plane, &p.coords)).collect();
            // One legend entry stands for all ground-truth tracks.
            let label = (k == 0).then(|| "ground truth".to_string());
            (label, grey, true, pts)
        })
        .collect();
    series.extend(tracks.iter().enumerate().map(|(k, t)| {
        let pts = t.points.iter().map(|p| project(plane, &p.coords)).collect();
        let label = (k < MAX_LEGEND_TRACKS).then(|| format!("track {}", t.id));
        (label, Palette99::pick(k).to_rgba(), false, pts)
    }));
    draw(path, title, plane, &series)
}
