//! PCD in all three encodings: any bytes give a cloud or an error; a cloud
//! read back has the size its header claims.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(cloud) = obsdet::io::pcd::parse(data) {
        assert_eq!(cloud.len(), cloud.width() as usize * cloud.height() as usize);
    }
});
