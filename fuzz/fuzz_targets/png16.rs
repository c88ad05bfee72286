//! 16-bit PNG depth: an image of the claimed size, or an error.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(image) = obsdet::io::png::decode_u16("fuzz.png", data) {
        assert_eq!(image.data.len(), image.width as usize * image.height as usize);
    }
});
