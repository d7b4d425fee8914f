//! A progressive IC rung (`--ic pT`): one `render --time T`, and every image it delivered on the way (after each
//! cycle, at about 1×, 2×, 4×, … the first's time) scored as its own IC run, and IC + OIDN, after the render.
use super::run::{IcRungRuns, SceneRuns};
use super::score::{mean_bias, score};
use super::types::{Progressive, ProgressiveRung, Run, Shot};
use crate::machine::CpuClock;
use anyhow::{Context, Result};
use irrcache_reference::{image::Image, pt::RenderOutput};

/// The setting (report.md, report.json, the viewer's file names) of image `image` of `images` of a progressive rung
/// of `seconds`.
pub fn progressive_setting(seconds: f32, image: usize, images: usize) -> String {
    format!("progressive {seconds} s, image {image} of {images}")
}

impl SceneRuns<'_> {
    /// The runs of a progressive rung from the images `shots` its render delivered (`last`: the render's output,
    /// which stands alone where the render ran no cycles), each as `base` (the rung's run as one image) but for its
    /// scores, time, samples and CPU time; the whole render's time breakdown on its last image.
    pub(super) fn progressive_runs(
        &self,
        base: &Run,
        mut shots: Vec<Shot>,
        rung: ProgressiveRung,
        last: RenderOutput,
        reference: &Image,
        aovs: &(Image, Image),
    ) -> Result<IcRungRuns> {
        if shots.is_empty() {
            // (not run progressively: `anytime.progressive` off, or no records; the one image is the run)
            let rays = base.samples_per_record.unwrap_or(0.0);
            shots.push(Shot {
                seconds: base.seconds,
                image: last.image,
                stats: last.stats,
                cpu: CpuClock::now(),
                rays,
            });
        }
        let n = shots.len();
        let mut runs = Vec::with_capacity(2 * n);
        let mut main = 0;
        for (k, s) in shots.iter().enumerate() {
            let (pl, ps, fl, rm, eh, ep) = score(&s.image, reference)?;
            let setting = progressive_setting(rung.seconds, k + 1, n);
            crate::report::write_views(self.out, &self.scene.name, "ic", &setting, &s.image, reference)?;
            let os = rung.clock.zip(s.cpu).map(|(a, b)| a.since(&b));
            main = runs.len();
            runs.push(Run {
                setting,
                seconds: s.seconds,
                seconds_render: s.stats.seconds_render,
                spp_mean: s.stats.spp_mean,
                psnr_linear: pl,
                psnr_linear_corrected: pl,
                psnr_srgb8: ps,
                flip: fl,
                rel_mse: rm,
                sq_error_hdr: eh,
                sq_error_png: ep,
                samples_per_record: Some(s.rays),
                rays_per_second: s.stats.rays_per_second,
                samples_per_second: s.stats.samples_per_second,
                breakdown: if k + 1 == n { base.breakdown.clone() } else { None },
                cpu_seconds: os.map(|o| o.0),
                steal: os.map(|o| o.1),
                bias: Some(mean_bias(&s.image, reference)),
                progressive: Some(Progressive { run: rung.run, image: k + 1, images: n }),
                ..base.clone()
            });
            if crate::denoise::available() {
                let dn = self.ic_denoised(&runs[main], &s.image, reference, aovs)?;
                runs.push(dn);
            }
        }
        let seconds = runs[main].seconds;
        let image = shots.pop().map(|s| s.image).context("a progressive rung without an image")?;
        Ok(IcRungRuns { runs, image, main, seconds })
    }
}
