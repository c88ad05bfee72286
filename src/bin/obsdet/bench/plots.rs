//! Fig. 12 (mean time per backend, bars) and Fig. 14 (time against np,
//! log–log), drawn with plotters into an RGB buffer and written as PNG by
//! obsdet's own writer.
use super::record::Record;
use obsdet::render::Rgb;
use obsdet::{Error, Result};
use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const SIZE: (u32, u32) = (960, 540);

/// Fonts tried in order after `OBSDET_FONT` (Debian's fonts-dejavu-core first).
const FONTS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Registers a TrueType font for plotters once; the reason when none loads.
pub fn font() -> std::result::Result<(), String> {
    static FONT: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let candidates: Vec<PathBuf> = std::env::var_os("OBSDET_FONT")
            .map(PathBuf::from)
            .into_iter()
            .chain(FONTS.iter().map(PathBuf::from))
            .collect();
        for path in &candidates {
            if let Ok(bytes) = std::fs::read(path) {
                // plotters keeps the font for the life of the process.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err("no TrueType font found (install fonts-dejavu-core or set OBSDET_FONT=FILE.ttf)".into())
    })
    .clone()
}

fn failed<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> Error + '_ {
    move |e| Error::format(path.display().to_string(), format!("drawing the plot failed: {e:?}"))
}

fn draw(
    path: &Path,
    paint: impl FnOnce(DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    let (w, h) = SIZE;
    let mut data = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut data, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(failed(path))?;
        paint(root.clone())?;
        root.present().map_err(failed(path))?;
    }
    obsdet::io::png::write_rgb(path, &Rgb { width: w, height: h, data })
}

/// A log axis range that holds every value, in whole decades.
fn decades(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.filter(|v| *v > 0.0).fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return 0.1..10.0;
    }
    10f64.powf(lo.log10().floor())..10f64.powf(hi.log10().ceil().max(lo.log10().floor() + 1.0))
}

/// A tick label without needless decimals.
fn tick(v: f64) -> String {
    if v >= 1.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

/// Fig. 12: mean ms per frame of each backend over every log, log scale.
pub fn times(path: &Path, r: &Record) -> Result<()> {
    let rows: Vec<(String, f64)> = r
        .backends
        .iter()
        .filter_map(|b| {
            let ms: Vec<f64> = r.runs.iter().filter(|run| &run.backend == b).flat_map(|run| run.ms.clone()).collect();
            (!ms.is_empty()).then(|| (b.clone(), ms.iter().sum::<f64>() / ms.len() as f64))
        })
        .collect();
    draw(path, |root| {
        if rows.is_empty() {
            return Ok(());
        }
        // The axis starts a decade below the smallest bar's decade, so the
        // shortest bar is still a decade tall (a bar at its axis's floor
        // would be invisible).
        let y = decades(rows.iter().map(|r| r.1));
        let y = y.start / 10.0..y.end;
        let floor = y.start;
        let mut chart = ChartBuilder::on(&root)
            .caption("Mean time per frame", ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(70)
            // A segmented 0..n has n + 1 slots: one per backend is 0..n-1.
            .build_cartesian_2d((0..rows.len() - 1).into_segmented(), y.log_scale())
            .map_err(failed(path))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_desc("ms per frame")
            .y_label_formatter(&|v| tick(*v))
            .x_label_formatter(&|x| match x {
                SegmentValue::CenterOf(i) => rows.get(*i).map_or(String::new(), |r| r.0.clone()),
                _ => String::new(),
            })
            .draw()
            .map_err(failed(path))?;
        chart
            .draw_series(rows.iter().enumerate().map(|(i, (_, ms))| {
                let colour = Palette99::pick(i).filled();
                let mut bar =
                    Rectangle::new([(SegmentValue::Exact(i), floor), (SegmentValue::Exact(i + 1), *ms)], colour);
                bar.set_margin(0, 0, 12, 12);
                bar
            }))
            .map_err(failed(path))?;
        Ok(())
    })
}

/// Fig. 14: ms of every frame against its np, one series per backend.
pub fn points(path: &Path, r: &Record) -> Result<()> {
    let series: Vec<(String, Vec<(f64, f64)>)> = r
        .backends
        .iter()
        .map(|b| {
            let mut pts: Vec<(f64, f64)> = r
                .runs
                .iter()
                .filter(|run| &run.backend == b)
                .map(|run| (r.frames[run.frame].np as f64, run.ms.iter().sum::<f64>() / run.ms.len().max(1) as f64))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            (b.clone(), pts)
        })
        .filter(|(_, pts)| !pts.is_empty())
        .collect();
    log_log(path, "Time per frame against the work np (Eq. 7)", "np (points)", &series)
}

/// ms against `x_desc`, log–log, one line per named series.
pub fn log_log(path: &Path, caption: &str, x_desc: &str, series: &[(String, Vec<(f64, f64)>)]) -> Result<()> {
    draw(path, |root| {
        // The legend has its own column right of the plot: it never hides data.
        let (root, side) = root.split_horizontally(SIZE.0 - 170);
        let all = || series.iter().flat_map(|(_, p)| p.iter());
        let x = decades(all().map(|p| p.0));
        let y = decades(all().map(|p| p.1));
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x.log_scale(), y.log_scale())
            .map_err(failed(path))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc("ms per frame")
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| tick(*v))
            .draw()
            .map_err(failed(path))?;
        for (i, (name, pts)) in series.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            chart.draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2))).map_err(failed(path))?;
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, 4, colour.filled()))).map_err(failed(path))?;
            let y = 60 + 24 * i as i32;
            side.draw(&PathElement::new([(8, y), (32, y)], colour.stroke_width(3))).map_err(failed(path))?;
            side.draw(&Text::new(name.clone(), (40, y - 8), ("sans-serif", 16).into_font())).map_err(failed(path))?;
        }
        Ok(())
    })
}
