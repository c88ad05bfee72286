//! A 16-bit depth PNG or TIFF as raw little-endian uint16 values, the
//! input of the C example (examples/detect_depth.c):
//!
//!     cargo run --release --example raw_depth -- data/milk_cartoon_depth_mm.png depth.raw
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let [_, input, output] = args.as_slice() else {
        eprintln!("usage: raw_depth DEPTH.png|DEPTH.tiff OUT.raw");
        return ExitCode::from(2);
    };
    let (input, output) = (std::path::Path::new(input), std::path::Path::new(output));
    let image = match obsdet::io::extension_of(input).as_str() {
        "tif" | "tiff" => obsdet::io::tiff::read_u16(input),
        _ => obsdet::io::png::read_u16(input),
    };
    let written = image.and_then(|image| {
        let raw: Vec<u8> = image.data.iter().flat_map(|v| v.to_le_bytes()).collect();
        obsdet::io::atomic::write(output, &raw).map(|_| image)
    });
    match written {
        Ok(image) => {
            println!("{}: {}×{} depth values", output.display(), image.width, image.height);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("raw_depth: {e}");
            ExitCode::FAILURE
        }
    }
}
