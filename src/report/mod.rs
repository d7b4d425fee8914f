//! `report.html`: the audit as one self-contained page — the charts, the tables and, per scene, an image viewer
//! (reference, PT, PT + OIDN, IC, IC + OIDN at equal time; their ×16 differences and ꟻLIP maps) switched by keys and
//! buttons, with a split slider, synchronised zoom and pan over two panes, an exposure control, and every table row
//! linked to its image. The page is a function of the audit's output folder: `report.json` plus the image files
//! beside it (`view/<scene>/…`, written by [`write_views`] during the audit), so `irrcache report DIR` rebuilds it
//! without rendering. Its script and style are inline and its images relative: it works opened straight from disk,
//! with no server and no network. Pixel maths happens here, in Rust (diff and ꟻLIP maps as PNGs); the browser only
//! shows images (a canvas would be tainted by `file://` images) and applies exposure through an SVG filter in
//! linear RGB. Audits written before the viewer images existed still get a page: it shows what their folder holds
//! (the reference, the best IC run and its ×16 difference) and greys out the rest.
//!
//! The module by concern: `views` (the viewer's image files, written during the audit), `escape` (report.json's
//! values as page text), `scene` (a scene as the viewer shows it: its runs' images, equal time), `page` (the page
//! and its template) and `section` (one scene's part of the page).
mod escape;
mod page;
mod scene;
mod section;
#[cfg(test)]
mod tests;
mod views;

pub use escape::METHODS;
pub use page::{page, script_hash};
pub use views::{reference_file, scene_slug, view_file, write_reference_view, write_rgb8_png, write_views, ViewKind};

use anyhow::{Context, Result};
use irrcache_reference::image::write_file_atomic;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Write `dir/report.html` for the audit `report` (the value `report.json` holds) whose files are in `dir`.
pub fn write_html_for(report: &Value, dir: &Path) -> Result<PathBuf> {
    let html = page(report, dir)?;
    let p = dir.join("report.html");
    write_file_atomic(&p, html.as_bytes())?;
    Ok(p)
}

/// The largest report.json `irrcache report` reads (an audit of many scenes writes well under 1 MB).
const MAX_REPORT_BYTES: u64 = 64 << 20;

/// Rebuild `dir/report.html` from `dir/report.json` and the images beside it (`irrcache report DIR`).
pub fn write_html(dir: &Path) -> Result<PathBuf> {
    let j = dir.join("report.json");
    // a regular file of bounded size: a FIFO or /dev/zero named report.json is refused, not read forever
    let bytes = irrcache_reference::files::read_regular(&j, MAX_REPORT_BYTES)
        .map_err(|e| anyhow::anyhow!("{}: {e}", j.display()))?;
    let v: Value = serde_json::from_slice(&bytes).with_context(|| format!("{}: not JSON", j.display()))?;
    write_html_for(&v, dir)
}
