//! The render driver: an image of camera paths in 16×16 tiles over rayon, under a [`Budget`] (samples, time or
//! accuracy), each pixel's samples summed in sample order; the mean, its variance and the statistics.
use super::integrator::{Counters, PtContext};
use crate::accel::Ray;
use crate::image::Image;
use crate::rng::{dims, qmc, Rng};
use crate::scene::Camera;
use glam::DVec3;
use rayon::prelude::*;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Budget {
    /// exactly N samples per pixel
    Spp(u32),
    /// progressive passes over the image until the time is spent (or max_spp reached)
    Time { seconds: f64, max_spp: u32 },
    /// per pixel: stop once the relative standard error of the luminance mean is below `accuracy`
    Accuracy { accuracy: f32, min_spp: u32, max_spp: u32 },
}

/// Receives progress (the CLI wraps an indicatif bar); `()` ignores it.
pub trait Progress: Sync {
    fn start(&self, _total: u64, _what: &str) {}
    fn advance(&self, _n: u64) {}
    fn finish(&self) {}
    /// A long job of several stages (the audit): step `done` of `total` is starting, named `what`.
    fn step(&self, _done: u64, _total: u64, _what: &str) {}
}
impl Progress for () {}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PtStats {
    pub width: u32,
    pub height: u32,
    pub rays_closest: u64,
    pub rays_shadow: u64,
    pub rays_total: u64,
    pub seconds_render: f64,
    pub rays_per_second: f64,
    pub samples_per_second: f64,
    pub spp_mean: f64,
    pub spp_min: u32,
    pub spp_max: u32,
    pub nonfinite_samples: u64,
    pub threads: usize,
    pub ic_lookups: u64,
    pub ic_misses: u64,
    /// cached vertices served by the pixel's `ic/primary` interpolation
    pub ic_reused: u64,
    /// the IC final render's `ic/primary` stage, included in `seconds_render`
    pub seconds_primary: f64,
}

pub struct RenderOutput {
    pub image: Image,
    /// per-pixel variance of the mean estimate (per channel): the Z-test's denominator
    pub variance: Image,
    pub spp: Vec<u32>,
    pub stats: PtStats,
}

/// One pixel's sums over its samples, added in sample order; and the part of them that is linear in the pixel's
/// `ic/primary` interpolation (`Deferred`): Σ k and, per channel c, Σ k_c · offset, so that the IC final render's
/// samples can be brought to a refined cache (`ic::progressive`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Accum {
    pub sum: DVec3,
    pub sum2: DVec3,
    pub n: u32,
    pub k: DVec3,
    pub kd: [DVec3; 3],
    /// the octree lookups its samples made: their cached light keeps the values it was traced with
    pub lookups: u32,
}

impl Accum {
    fn add(&mut self, o: &Accum) {
        self.sum += o.sum;
        self.sum2 += o.sum2;
        self.n += o.n;
        self.lookups += o.lookups;
        self.k += o.k;
        for c in 0..3 {
            self.kd[c] += o.kd[c];
        }
    }
}

/// A render's per-pixel sums over a window of a `width` × `height` frame, which passes of samples add to
/// ([`Sums::add_pass`]) and an image is read from at any time ([`Sums::output`]).
pub struct Sums {
    pub acc: Vec<Accum>,
    pub counters: Counters,
    /// seconds spent adding passes
    pub seconds: f64,
    pub width: u32,
    pub height: u32,
    pub win: Window,
}

const TILE: u32 = 16;

/// A pixel window of a frame, x0 <= x < x1, y0 <= y < y1 (`render --crop`). Its pixels keep their frame index
/// in the random streams, so a window renders the same pixels, sample for sample, as the whole frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Window {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Window {
    pub fn full(width: u32, height: u32) -> Window {
        Window { x0: 0, y0: 0, x1: width, y1: height }
    }
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
    /// Non-empty and inside a `width` × `height` frame.
    pub fn fits(&self, width: u32, height: u32) -> bool {
        self.x0 < self.x1 && self.y0 < self.y1 && self.x1 <= width && self.y1 <= height
    }
    /// The index, in a window-sized buffer, of frame pixel `pix` of a frame `frame_width` wide (None outside).
    pub fn local(&self, pix: u32, frame_width: u32) -> Option<usize> {
        let (x, y) = (pix % frame_width, pix / frame_width);
        (x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1)
            .then(|| ((y - self.y0) * self.width() + (x - self.x0)) as usize)
    }
}

/// Render an image with the given budget. Work is split in 16×16 tiles over rayon; every pixel's samples are
/// summed in sample order, so the result does not depend on the thread count.
pub fn render(
    ctx: &PtContext,
    camera: &Camera,
    width: u32,
    height: u32,
    budget: Budget,
    progress: &dyn Progress,
) -> RenderOutput {
    render_window(ctx, camera, width, height, Window::full(width, height), budget, progress)
}

/// [`render`] restricted to a window of the `width` × `height` frame: the output images are the window's size.
pub fn render_window(
    ctx: &PtContext,
    camera: &Camera,
    width: u32,
    height: u32,
    win: Window,
    budget: Budget,
    progress: &dyn Progress,
) -> RenderOutput {
    let t0 = Instant::now();
    let mut sums = Sums::new(width, height, win);
    // the IC final render is this loop reading the cache: named as such in progress lines
    let name = if ctx.cache.is_some() { "ic final render" } else { "pt" };
    match budget {
        Budget::Spp(n) => {
            progress.start(sums.tiles().len() as u64, name);
            sums.add_tiles(ctx, camera, 0, n.max(1), None, progress);
        }
        Budget::Accuracy { accuracy, min_spp, max_spp } => {
            progress.start(sums.tiles().len() as u64, &format!("{name} (adaptive)"));
            sums.add_tiles(ctx, camera, 0, max_spp.max(1), Some((accuracy, min_spp.max(2))), progress);
        }
        Budget::Time { seconds, max_spp } => {
            progress.start((seconds * 1000.0) as u64, &format!("{name} (time)"));
            let mut s = 0u32;
            let mut k = 1u32;
            loop {
                let tp = Instant::now();
                let s1 = (s + k).min(max_spp.max(1));
                sums.add_pass(ctx, camera, s, s1);
                s = s1;
                let pass = tp.elapsed().as_secs_f64();
                let el = t0.elapsed().as_secs_f64();
                progress.advance(
                    ((el * 1000.0) as u64).min((seconds * 1000.0) as u64).saturating_sub(((el - pass) * 1000.0) as u64),
                );
                if s >= max_spp || el + pass * 0.5 >= seconds || crate::files::interrupted() {
                    break;
                }
                if pass < 0.1 {
                    k *= 2;
                }
            }
        }
    }
    progress.finish();
    sums.seconds = t0.elapsed().as_secs_f64();
    sums.output()
}

impl Sums {
    /// No samples yet.
    pub fn new(width: u32, height: u32, win: Window) -> Sums {
        assert!(win.fits(width, height), "window {win:?} outside the {width}x{height} frame");
        Sums {
            acc: vec![Accum::default(); (win.width() * win.height()) as usize],
            counters: Counters::default(),
            seconds: 0.0,
            width,
            height,
            win,
        }
    }

    /// The window's tiles, on the frame's 16-pixel grid (clipped to the window), so a tile's work is the same in
    /// any crop.
    fn tiles(&self) -> Vec<(u32, u32)> {
        let win = self.win;
        (win.y0 / TILE..win.y1.div_ceil(TILE))
            .flat_map(|ty| (win.x0 / TILE..win.x1.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE)))
            .collect()
    }

    /// Samples [s0, s1) of every pixel (each pixel's in sample order, so the sums do not depend on the thread
    /// count); the time it took counts in `seconds`.
    pub fn add_pass(&mut self, ctx: &PtContext, camera: &Camera, s0: u32, s1: u32) {
        let t = Instant::now();
        self.add_tiles(ctx, camera, s0, s1, None, &());
        self.seconds += t.elapsed().as_secs_f64();
    }

    /// Samples [s0, s1) per pixel, or adaptively (`(accuracy, min_spp)`: stop a pixel once converged), one
    /// progress step per tile.
    fn add_tiles(
        &mut self,
        ctx: &PtContext,
        camera: &Camera,
        s0: u32,
        s1: u32,
        adaptive: Option<(f32, u32)>,
        progress: &dyn Progress,
    ) {
        let tiles = self.tiles();
        let (width, win) = (self.width, self.win);
        let raster = camera.raster(width, self.height);
        let seed = ctx.params.seed;
        let ww = win.width();
        let run_tile = |&(x0, y0): &(u32, u32)| -> (Vec<(u32, Accum)>, Counters) {
            let mut c = Counters::default();
            let mut out = Vec::with_capacity((TILE * TILE) as usize);
            for y in y0.max(win.y0)..(y0 + TILE).min(win.y1) {
                for x in x0.max(win.x0)..(x0 + TILE).min(win.x1) {
                    let pix = y * width + x;
                    let mut a = Accum::default();
                    let mut s = s0;
                    while s < s1 {
                        let j = if ctx.params.stratified {
                            qmc::sample_2d(seed, pix, s, qmc::JITTER)
                        } else {
                            Rng::new(seed, pix, s).at(dims::PIXEL_JITTER).next_2d()
                        };
                        let dir = raster.direction(x as f32 + j[0], y as f32 + j[1]);
                        let before = c.lookups;
                        let (li, def) =
                            ctx.radiance_deferred(Ray::new(camera.position, dir), Rng::new(seed, pix, s), &mut c);
                        a.lookups += (c.lookups - before) as u32;
                        let d = li.as_dvec3();
                        a.sum += d;
                        a.sum2 += d * d;
                        a.n += 1;
                        if let Some(df) = def {
                            let k = df.k.as_dvec3();
                            a.k += k;
                            for ch in 0..3 {
                                a.kd[ch] += df.offset.as_dvec3() * k[ch];
                            }
                        }
                        s += 1;
                        // (a SIGINT asked for the image so far: every pixel keeps at least this one sample)
                        if crate::files::interrupted() {
                            break;
                        }
                        if let Some((accuracy, min_spp)) = adaptive {
                            if a.n >= min_spp && a.n % 8 == 0 && converged(&a, accuracy) {
                                break;
                            }
                        }
                    }
                    out.push(((y - win.y0) * ww + (x - win.x0), a));
                }
            }
            (out, c)
        };
        let res: Vec<_> = tiles
            .par_iter()
            .map(|t| {
                let r = run_tile(t);
                progress.advance(1);
                r
            })
            .collect();
        for (px, c) in res {
            self.counters += c;
            for (p, a) in px {
                self.acc[p as usize].add(&a);
            }
        }
    }

    /// The image so far: each pixel's mean, the variance of that mean, the sample counts and the statistics.
    pub fn output(&self) -> RenderOutput {
        let (ww, wh) = (self.win.width(), self.win.height());
        let secs = self.seconds;
        let mut image = Image::new(ww, wh);
        let mut variance = Image::new(ww, wh);
        let mut spp = Vec::with_capacity(self.acc.len());
        for (i, a) in self.acc.iter().enumerate() {
            let n = a.n.max(1) as f64;
            let mean = a.sum / n;
            let var =
                if a.n > 1 { (a.sum2 / n - mean * mean).max(DVec3::ZERO) * (n / (n - 1.0)) / n } else { DVec3::ZERO };
            image.data[i] = mean.as_vec3();
            variance.data[i] = var.as_vec3();
            spp.push(a.n);
        }
        let counters = self.counters;
        let total_spp: u64 = spp.iter().map(|&n| n as u64).sum();
        let rays = counters.closest + counters.shadow;
        let stats = PtStats {
            width: ww,
            height: wh,
            rays_closest: counters.closest,
            rays_shadow: counters.shadow,
            rays_total: rays,
            seconds_render: secs,
            rays_per_second: rays as f64 / secs.max(1e-9),
            samples_per_second: total_spp as f64 / secs.max(1e-9),
            spp_mean: total_spp as f64 / spp.len().max(1) as f64,
            spp_min: spp.iter().copied().min().unwrap_or(0),
            spp_max: spp.iter().copied().max().unwrap_or(0),
            nonfinite_samples: counters.nonfinite,
            threads: rayon::current_num_threads(),
            ic_lookups: counters.lookups,
            ic_misses: counters.misses,
            ic_reused: counters.reused,
            seconds_primary: 0.0,
        };
        RenderOutput { image, variance, spp, stats }
    }
}

/// Relative standard error of the luminance mean below `accuracy` (black pixels: absolute floor 1e-3).
fn converged(a: &Accum, accuracy: f32) -> bool {
    let n = a.n as f64;
    let lum = |v: DVec3| 0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z;
    // luminance is linear, so its second moment needs the cross terms; bound it by the channel variances
    let mean = a.sum / n;
    let var = (a.sum2 / n - mean * mean).max(DVec3::ZERO) * (n / (n - 1.0));
    let var_l = lum(var.map(f64::sqrt)).powi(2);
    let se = (var_l / n).sqrt();
    se <= accuracy as f64 * lum(mean).max(1e-3)
}
