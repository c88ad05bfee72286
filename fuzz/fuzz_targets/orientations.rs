//! The per-frame orientation file: anything parsed gives unit down vectors
//! for the keys it holds, and a lookup never panics.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(file) = obsdet::io::orientations::Orientations::parse("fuzz", text) {
        assert!(!file.is_empty());
        for key in text.lines().filter_map(|l| l.split_whitespace().next()).chain(["0", "1e9", "x"]) {
            if let Some(d) = file.lookup(key) {
                let n: f64 = d.vector().iter().map(|v| v * v).sum();
                assert!((n - 1.0).abs() < 1e-9, "{d:?}");
            }
        }
    }
});
