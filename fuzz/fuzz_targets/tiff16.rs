//! 16-bit TIFF depth: an image of the claimed size, or an error.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(image) = obsdet::io::tiff::decode_u16("fuzz.tiff", data.to_vec()) {
        assert_eq!(image.data.len(), image.width as usize * image.height as usize);
    }
});
