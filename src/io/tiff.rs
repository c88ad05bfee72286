//! TIFF: 16-bit grayscale depth (OpenNI grabber frames) or 32-bit float
//! depth in metres (how ROS `32FC1` images are saved), 8-bit RGB in.
use super::depth::{Depth, Image16};
use crate::error::{Error, Result};
use crate::render::Rgb;
use std::io::Cursor;
use std::path::Path;
use tiff::decoder::{Decoder, DecodingResult};
use tiff::ColorType;

type Opened = (Decoder<Cursor<Vec<u8>>>, u32, u32, ColorType);

/// The tiff crate's default limits bound every allocation (256 MiB of
/// decoded data), whatever the header claims.
fn open(name: &str, bytes: Vec<u8>) -> Result<Opened> {
    let bad = |e: tiff::TiffError| Error::format(name, format!("not a readable TIFF: {e}"));
    let mut decoder = Decoder::new(Cursor::new(bytes)).map_err(bad)?;
    let (width, height) = decoder.dimensions().map_err(bad)?;
    crate::cloud::pixel_count(width, height).map_err(|e| Error::format(name, e.to_string()))?;
    let color = decoder.colortype().map_err(bad)?;
    Ok((decoder, width, height, color))
}

fn pixels(name: &str, decoder: &mut Decoder<Cursor<Vec<u8>>>) -> Result<DecodingResult> {
    decoder.read_image().map_err(|e| Error::format(name, format!("TIFF data is damaged: {e}")))
}

/// Reads a 16-bit single-channel TIFF.
pub fn read_u16(path: &Path) -> Result<Image16> {
    decode_u16(&path.display().to_string(), super::read_file(path)?)
}

/// A 16-bit single-channel TIFF from memory (`name` for messages).
pub fn decode_u16(name: &str, bytes: Vec<u8>) -> Result<Image16> {
    let (mut decoder, width, height, color) = open(name, bytes)?;
    if color != ColorType::Gray(16) {
        return Err(Error::format(name, format!("a depth image must be 16-bit grayscale, this TIFF is {color:?}")));
    }
    match pixels(name, &mut decoder)? {
        DecodingResult::U16(data) if data.len() == width as usize * height as usize => {
            Ok(Image16 { width, height, data })
        }
        _ => Err(Error::format(name, "TIFF pixel data does not match its size")),
    }
}

/// A depth TIFF: 16-bit raw units, or float32 metres.
pub fn read_depth(path: &Path) -> Result<Depth> {
    let name = path.display().to_string();
    let (mut decoder, width, height, color) = open(&name, super::read_file(path)?)?;
    let n = width as usize * height as usize;
    match (color, pixels(&name, &mut decoder)?) {
        (ColorType::Gray(16), DecodingResult::U16(data)) if data.len() == n => {
            Ok(Depth::Raw(Image16 { width, height, data }))
        }
        (ColorType::Gray(32), DecodingResult::F32(data)) if data.len() == n => {
            Ok(Depth::Metres { width, height, data })
        }
        (ColorType::Gray(16 | 32), _) => Err(Error::format(name, "TIFF pixel data does not match its size or type")),
        (other, _) => Err(Error::format(
            name,
            format!("a depth image must be 16-bit or float32 grayscale, this TIFF is {other:?}"),
        )),
    }
}

/// Reads an 8-bit RGB TIFF (for overlays).
pub fn read_rgb(path: &Path) -> Result<Rgb> {
    let name = path.display().to_string();
    let name = name.as_str();
    let (mut decoder, width, height, color) = open(name, super::read_file(path)?)?;
    let channels = match color {
        ColorType::RGB(8) => 3,
        ColorType::RGBA(8) => 4,
        ColorType::Gray(8) => 1,
        other => return Err(Error::format(name, format!("an RGB image must be 8-bit, this TIFF is {other:?}"))),
    };
    match pixels(name, &mut decoder)? {
        DecodingResult::U8(bytes) if bytes.len() == width as usize * height as usize * channels => {
            let data = bytes
                .chunks_exact(channels)
                .flat_map(|p| if channels == 1 { [p[0]; 3] } else { [p[0], p[1], p[2]] })
                .collect();
            Ok(Rgb { width, height, data })
        }
        _ => Err(Error::format(name, "TIFF pixel data does not match its size")),
    }
}
