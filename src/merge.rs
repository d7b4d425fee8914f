//! `irrcache merge`: the tiles of `render --crop` (EXRs whose data window is their place in the frame) assembled
//! into the full frame. They must come from one frame (the same size and settings) and cover it exactly once;
//! each tile's pixels are copied as they are, so the merge is the full render bit for bit.
use anyhow::{bail, Result};
use irrcache_reference::image::{Image, TileInfo};
use std::path::{Path, PathBuf};

pub struct Merged {
    pub image: Image,
    pub tiles: usize,
    /// the settings the tiles share (JSON)
    pub settings: String,
}

/// The merged frame (RGB f32), its owner map and the PNG's bytes, per pixel.
const MERGE_BYTES_PER_PIXEL: u64 = 12 + 4 + 4;

fn first_path<'a>(tiles: &[(&'a Path, Image, TileInfo)]) -> &'a Path {
    tiles[0].0
}

pub fn merge(paths: &[PathBuf]) -> Result<Merged> {
    let mut tiles: Vec<(&Path, Image, TileInfo)> = Vec::with_capacity(paths.len());
    for p in paths {
        let (img, info) = Image::read_exr_tile(p)?;
        let Some(info) = info else {
            bail!("{} is not a tile of `irrcache render --crop` (no irrcache.settings attribute)", p.display());
        };
        if let Some((q, _, first)) = tiles.first() {
            if (info.frame_width, info.frame_height) != (first.frame_width, first.frame_height) {
                bail!(
                    "{} is a tile of a {}x{} frame, {} of a {}x{} one",
                    p.display(),
                    info.frame_width,
                    info.frame_height,
                    q.display(),
                    first.frame_width,
                    first.frame_height
                );
            }
            if info.settings != first.settings {
                bail!(
                    "{} was rendered with other settings than {}:\n  {}\n  {}",
                    p.display(),
                    q.display(),
                    info.settings,
                    first.settings
                );
            }
        }
        tiles.push((p, img, info));
    }
    let Some((_, _, first)) = tiles.first() else { bail!("no tiles to merge") };
    let (fw, fh) = (first.frame_width, first.frame_height);
    // the frame a tile claims is checked before it is allocated (the merged image, its owners and the PNG)
    let side = irrcache_reference::image::MAX_SIDE;
    if fw == 0 || fh == 0 || fw > side || fh > side {
        bail!("{} claims a {fw}x{fh} frame; a frame is 1 to {side} pixels per side", first_path(&tiles).display());
    }
    let need = fw as u64 * fh as u64 * MERGE_BYTES_PER_PIXEL;
    let limit = irrcache_reference::files::memory_limit();
    if need > limit {
        bail!(
            "{} claims a {fw}x{fh} frame, which needs about {}, over the memory limit of {} (--max-memory)",
            first_path(&tiles).display(),
            irrcache_reference::files::human_bytes(need),
            irrcache_reference::files::human_bytes(limit)
        );
    }
    let settings = first.settings.clone();
    // who wrote each pixel: an overlap or a hole names the tiles involved
    let mut owner: Vec<u32> = vec![u32::MAX; fw as usize * fh as usize];
    let mut out = Image::new(fw, fh);
    for (k, (p, img, t)) in tiles.iter().enumerate() {
        for y in 0..img.height {
            for x in 0..img.width {
                let i = ((t.y0 + y) * fw + t.x0 + x) as usize;
                if owner[i] != u32::MAX {
                    bail!(
                        "{} and {} both cover pixel ({}, {}): tiles must not overlap",
                        tiles[owner[i] as usize].0.display(),
                        p.display(),
                        t.x0 + x,
                        t.y0 + y
                    );
                }
                owner[i] = k as u32;
                out.data[i] = img.data[(y * img.width + x) as usize];
            }
        }
    }
    if let Some(i) = owner.iter().position(|&o| o == u32::MAX) {
        let missing = owner.iter().filter(|&&o| o == u32::MAX).count();
        bail!(
            "the tiles leave {missing} pixels of the {fw}x{fh} frame uncovered, the first at ({}, {})",
            i as u32 % fw,
            i as u32 / fw
        );
    }
    Ok(Merged { image: out, tiles: tiles.len(), settings })
}
