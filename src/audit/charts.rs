//! The audit's charts: PSNR and FLIP against time, one curve per method and scene (and per progressive rung: its
//! images along time), time on a log axis; SVG always, and PNG; both need a font for text layout (DejaVu Sans from
//! fonts-dejavu-core, which scripts/setup.sh installs).
use super::types::{AuditReport, Run};
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

/// The legend's column to the right of the plot, in pixels (charts are 1000 × 520).
const LEGEND_WIDTH: i32 = 260;

const FONTS: &[&str] = &["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/dejavu/DejaVuSans.ttf"];

fn register_font() -> bool {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ONCE.get_or_init(|| {
        for f in FONTS {
            if let Ok(b) = std::fs::read(f) {
                let b: &'static [u8] = Box::leak(b.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, b).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

pub(super) type Series = (String, Vec<(f64, f64)>);

fn series(r: &AuditReport, flip: bool) -> Vec<Series> {
    r.scenes.iter().flat_map(|sc| scene_series(&sc.scene, &sc.runs, flip)).collect()
}

/// One scene's curves: a line per method over its rungs, and a line per progressive rung (`--ic pT`) and method
/// over that one render's images; each in time order, (seconds, PSNR or FLIP).
pub(super) fn scene_series(scene: &str, runs: &[Run], flip: bool) -> Vec<Series> {
    let line = |name: String, pick: &dyn Fn(&Run) -> bool| -> Option<Series> {
        let mut pts: Vec<(f64, f64)> = runs
            .iter()
            .filter(|x| pick(x))
            .map(|x| (x.seconds.max(1e-4), if flip { x.flip } else { x.psnr_linear }))
            .filter(|p| p.1.is_finite())
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        (!pts.is_empty()).then_some((name, pts))
    };
    let mut out = Vec::new();
    for m in ["pt", "pt+oidn", "ic", "ic+oidn"] {
        out.extend(line(format!("{scene} {}", m.to_uppercase()), &|x| x.method == m && x.progressive.is_none()));
    }
    let mut progressive: Vec<usize> = runs.iter().filter_map(|x| x.progressive.map(|p| p.run)).collect();
    progressive.sort_unstable();
    progressive.dedup();
    for k in progressive {
        // (numbered from the second: most audits have one)
        let n = if k > 1 { format!(" {k}") } else { String::new() };
        for m in ["ic", "ic+oidn"] {
            let name = format!("{scene} {} progressive{n}", m.to_uppercase());
            out.extend(line(name, &|x| x.method == m && x.progressive.is_some_and(|p| p.run == k)));
        }
    }
    out
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    ylabel: &str,
    s: &[Series],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    // the legend beside the plot, never over its data
    let (plot, legend) = root.split_horizontally(root.dim_in_pixel().0 as i32 - LEGEND_WIDTH);
    let (mut t0, mut t1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (_, p) in s {
        for &(t, y) in p {
            t0 = t0.min(t);
            t1 = t1.max(t);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if t0 > t1 {
        (t0, t1, y0, y1) = (0.01, 1.0, 0.0, 1.0);
    }
    let pad = ((y1 - y0) * 0.08).max(1e-3);
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((t0 * 0.8..t1 * 1.25).log_scale(), (y0 - pad)..(y1 + pad))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    chart
        .configure_mesh()
        .x_desc("time [s] (log)")
        .y_desc(ylabel)
        .x_label_formatter(&|v| log_tick(*v))
        .y_label_formatter(&|v| short_number(*v))
        .draw()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    for (i, (name, pts)) in s.iter().enumerate() {
        let c = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    }
    for (i, (name, _)) in s.iter().enumerate() {
        let c = Palette99::pick(i).to_rgba();
        let y = 48 + 18 * i as i32;
        legend
            .draw(&PathElement::new(vec![(4, y), (24, y)], c.stroke_width(2)))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        legend.draw(&Text::new(name.clone(), (30, y - 7), ("sans-serif", 13))).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    }
    root.present().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    Ok(())
}

/// A log axis's tick label: only at 1, 2 and 5 × 10^k (plotters puts a tick at every integer multiple, whose labels
/// ran into each other), in the fewest digits.
pub fn log_tick(v: f64) -> String {
    if !(v > 0.0) || !v.is_finite() {
        return String::new();
    }
    let m = v / 10f64.powf(v.log10().floor());
    if [1.0, 2.0, 5.0, 10.0].iter().any(|k| (m - k).abs() < 1e-6 * k) {
        short_number(v)
    } else {
        String::new()
    }
}

/// A number in at most four significant digits, without float noise or trailing zeros (0.30000000000000004 → 0.3).
pub fn short_number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{}", if v.is_finite() { 0.0 } else { v });
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 8) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

pub fn write_charts(r: &AuditReport, out: &Path) -> Result<()> {
    // plotters lays text out with real font metrics, in SVG too
    if !register_font() {
        eprintln!("warning: no DejaVu Sans font found (apt-get install fonts-dejavu-core); charts not written");
        return Ok(());
    }
    for (name, flip, title, ylabel) in [
        ("psnr-vs-time", false, "PSNR against time", "PSNR (linear, [0,1]) [dB]"),
        ("flip-vs-time", true, "mean FLIP against time (lower is better)", "mean FLIP"),
    ] {
        let s = series(r, flip);
        // through the one temporary-then-rename writer: a file planted in the folder cannot redirect it
        let svg = out.join(format!("{name}.svg"));
        irrcache_reference::image::atomic_write(&svg, |tmp| {
            draw(SVGBackend::new(tmp, (1000, 520)).into_drawing_area(), title, ylabel, &s).map_err(|e| e.to_string())
        })
        .map_err(anyhow::Error::msg)?;
        {
            let (w, h) = (1000u32, 520u32);
            let mut buf = vec![0u8; (w * h * 3) as usize];
            draw(BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area(), title, ylabel, &s)?;
            let png = out.join(format!("{name}.png"));
            irrcache_reference::image::atomic_write(&png, |tmp| {
                image::save_buffer_with_format(tmp, &buf, w, h, image::ColorType::Rgb8, image::ImageFormat::Png)
                    .map_err(|e| e.to_string())
            })
            .map_err(anyhow::Error::msg)?;
        }
    }
    Ok(())
}
