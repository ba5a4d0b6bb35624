//! The thesis's "plot positions" figure: each track's box centre (x and y, pixels) over frames.

use super::{padded_range, plot_err, CAPTION_FONT, LABEL_AREA, LABEL_FONT, MARGIN};
use crate::Result;
use plotters::prelude::*;
use std::path::Path;

/// Radius of the dot that marks where a track starts, pixels.
const START_DOT: i32 = 4;
/// Image size, pixels.
const SIZE: (u32, u32) = (1200, 900);

/// Picks one coordinate of a (frame, x, y) sample.
type Coord = fn(&(f64, f64, f64)) -> f64;

/// One track's box centres over time: (frame, centre x, centre y) in pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackSeries {
    /// Track id.
    pub id: i64,
    /// (frame, x, y) samples in frame order.
    pub points: Vec<(f64, f64, f64)>,
}

/// Writes a PNG with two panels (centre x and centre y against frame), one colour per track,
/// each line labelled with its id where it starts.
pub fn plot_track_positions(path: &Path, tracks: &[TrackSeries], title: &str) -> Result<()> {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let root = root
        .titled(title, ("sans-serif", CAPTION_FONT))
        .map_err(|e| plot_err(path, e))?;
    let panels = root.split_evenly((2, 1));
    let frames = padded_range(tracks.iter().flat_map(|t| t.points.iter().map(|p| p.0)));
    let axes: [(&str, Coord); 2] = [
        ("box centre x [px]", |p| p.1),
        ("box centre y [px]", |p| p.2),
    ];
    for (panel, (label, get)) in panels.iter().zip(axes) {
        let values = padded_range(tracks.iter().flat_map(|t| t.points.iter().map(get)));
        let mut chart = ChartBuilder::on(panel)
            .margin(MARGIN)
            .x_label_area_size(LABEL_AREA)
            .y_label_area_size(LABEL_AREA + 10)
            .build_cartesian_2d(frames.0..frames.1, values.0..values.1)
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("frame")
            .y_desc(label)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", LABEL_FONT))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        for (k, t) in tracks.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    t.points.iter().map(|p| (p.0, get(p))),
                    color.stroke_width(2),
                ))
                .map_err(|e| plot_err(path, e))?;
        }
        // Ids in black at each line's start, after all lines so none is covered; a legend of
        // many tracks would cover the data instead.
        for (k, t) in tracks.iter().enumerate() {
            let Some(first) = t.points.first() else {
                continue;
            };
            let at = (first.0, get(first));
            let color = Palette99::pick(k).to_rgba();
            let label = EmptyElement::at(at)
                + Circle::new((0, 0), START_DOT, color.filled())
                + Text::new(
                    t.id.to_string(),
                    (START_DOT + 2, -(LABEL_FONT as i32)),
                    ("sans-serif", LABEL_FONT),
                );
            chart
                .draw_series(std::iter::once(label))
                .map_err(|e| plot_err(path, e))?;
        }
    }
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}

/// Box-centre series per track id from MOTChallenge rows (ids in ascending order, samples in
/// frame order), ready for [`plot_track_positions`].
pub fn series_from_mot(rows: &[crate::readers::MotRow]) -> Vec<TrackSeries> {
    let mut by_id: std::collections::BTreeMap<i64, Vec<(f64, f64, f64)>> = Default::default();
    for r in rows {
        let (cx, cy) = r.bbox.center();
        by_id
            .entry(r.id)
            .or_default()
            .push((r.frame as f64, cx, cy));
    }
    by_id
        .into_iter()
        .map(|(id, mut points)| {
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            TrackSeries { id, points }
        })
        .collect()
}
