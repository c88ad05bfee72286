//! LZF: the first four bytes give the expected size (bounded, as the PCD
//! reader bounds it by the header); the output has exactly that size.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let expected = u32::from_le_bytes(data[..4].try_into().unwrap()) as usize % (1 << 20);
    if let Ok(out) = obsdet::io::lzf::decompress(&data[4..], expected) {
        assert_eq!(out.len(), expected);
    }
});
