//! EXR bytes through the reader `irrcache compare` uses (header size check, memory limit, first RGB(A) layer).
#![no_main]
use irrcache_reference::image::Image;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    // a 16384² claim that passes the header check plans 3.2 GB: a 16 MB limit (1.4 M pixels) keeps a reader that
    // allocates past what it checked visible under -rss_limit_mb=2048, and runs fast (a tiny file claiming
    // 4000² would otherwise allocate and fill 192 MB every run)
    irrcache_reference::files::set_memory_limit(16 << 20);
    if let Ok(img) = Image::read_exr_bytes(data, Path::new("fuzz.exr")) {
        assert_eq!(img.data.len(), img.width as usize * img.height as usize);
    }
});
