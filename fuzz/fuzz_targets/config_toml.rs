//! Config files (`render --config FILE.toml`) through `Config::overlay_toml` and `validate`, as the CLI reads them:
//! any bytes end in a config or an error naming the key or the file, never a panic.
#![no_main]
use irrcache_reference::config::Config;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let mut c = Config::default();
    if c.overlay_toml(text, "fuzz.toml").is_ok() {
        let _ = c.validate();
        // what `irrcache config` prints reads back to the same config
        let mut back = Config::default();
        back.overlay_toml(&c.to_toml(), "printed").expect("a printed config reads back");
        assert_eq!(back, c);
    }
});
