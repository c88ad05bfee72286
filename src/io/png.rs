//! PNG: 16-bit grayscale depth/disparity in, 8-bit RGB for overlays in,
//! 8-bit gray masks and RGB pictures out.
use super::depth::Image16;
use crate::error::{Error, Result};
use crate::render::Rgb;
use std::io::{BufReader, Cursor};
use std::path::Path;

type Reader<'a> = png::Reader<BufReader<Cursor<&'a [u8]>>>;

fn decoder<'a>(name: &str, bytes: &'a [u8]) -> Result<Reader<'a>> {
    let mut decoder = png::Decoder::new(BufReader::new(Cursor::new(bytes)));
    decoder.set_transformations(png::Transformations::IDENTITY);
    decoder.read_info().map_err(|e| Error::format(name, format!("not a readable PNG: {e}")))
}

fn frame(name: &str, reader: &mut Reader) -> Result<Vec<u8>> {
    let size = reader.output_buffer_size().ok_or_else(|| Error::format(name, "PNG image too large"))?;
    // The header's claim, checked before anything is allocated.
    let (w, h) = (reader.info().width, reader.info().height);
    if size > super::MAX_IMAGE_BYTES || w as usize * h as usize > crate::cloud::MAX_PIXELS {
        return Err(Error::format(
            name,
            format!(
                "a {w}×{h} PNG needs {} MiB, more than obsdet decodes ({} MiB)",
                size >> 20,
                super::MAX_IMAGE_BYTES >> 20
            ),
        ));
    }
    let mut buf = crate::cloud::try_filled(size, 0u8, name)?;
    let info = reader.next_frame(&mut buf).map_err(|e| Error::format(name, format!("PNG data is damaged: {e}")))?;
    buf.truncate(info.buffer_size());
    Ok(buf)
}

/// A 16-bit single-channel PNG (depth in some unit, or disparity).
pub fn read_u16(path: &Path) -> Result<Image16> {
    decode_u16(&path.display().to_string(), &super::read_file(path)?)
}

/// [`read_u16`] on bytes in memory; `name` goes into error messages.
pub fn decode_u16(name: &str, bytes: &[u8]) -> Result<Image16> {
    let mut reader = decoder(name, bytes)?;
    let info = reader.info();
    let (width, height, depth, color) = (info.width, info.height, info.bit_depth, info.color_type);
    if depth != png::BitDepth::Sixteen || color != png::ColorType::Grayscale {
        return Err(Error::format(
            name,
            format!("a depth image must be 16-bit grayscale, this PNG is {}-bit {color:?}", depth as u8),
        ));
    }
    let buf = frame(name, &mut reader)?;
    let data = buf.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect();
    Ok(Image16 { width, height, data })
}

/// Any PNG as 8-bit RGB (16-bit samples keep their high byte).
pub fn read_rgb(path: &Path) -> Result<Rgb> {
    let name = path.display().to_string();
    let bytes = super::read_file(path)?;
    let mut reader = decoder(&name, &bytes)?;
    let info = reader.info();
    let (width, height, color) = (info.width, info.height, info.color_type);
    let wide = info.bit_depth == png::BitDepth::Sixteen;
    if (info.bit_depth as u8) < 8 || color == png::ColorType::Indexed {
        return Err(Error::format(name, "an RGB image must be 8- or 16-bit gray or RGB(A)"));
    }
    let buf = frame(&name, &mut reader)?;
    let bytes: Vec<u8> = if wide { buf.chunks_exact(2).map(|b| b[0]).collect() } else { buf };
    let channels = color.samples();
    let data = bytes
        .chunks_exact(channels)
        .flat_map(|px| match channels {
            1 | 2 => [px[0]; 3],
            _ => [px[0], px[1], px[2]],
        })
        .collect();
    Ok(Rgb { width, height, data })
}

fn write(path: &Path, width: u32, height: u32, color: png::ColorType, data: &[u8]) -> Result<()> {
    write_depth(path, width, height, color, png::BitDepth::Eight, data)
}

fn write_depth(
    path: &Path,
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> Result<()> {
    super::atomic::write_with(path, |out| encode(out, width, height, color, depth, data))
}

fn encode(
    out: &mut dyn std::io::Write,
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> std::io::Result<()> {
    let mut encoder = png::Encoder::new(out, width, height);
    encoder.set_color(color);
    encoder.set_depth(depth);
    let failed = |e: png::EncodingError| match e {
        png::EncodingError::IoError(e) => e,
        e => std::io::Error::other(e),
    };
    let mut writer = encoder.write_header().map_err(failed)?;
    writer.write_image_data(data).map_err(failed)?;
    writer.finish().map_err(failed)
}

fn mask_pixels(mask: &crate::Mask) -> Vec<u8> {
    mask.data.iter().map(|&m| if m != 0 { 255 } else { 0 }).collect()
}

/// 8-bit grayscale: 255 = obstacle, 0 = anything else.
pub fn write_mask(path: &Path, mask: &crate::Mask) -> Result<()> {
    write(path, mask.width, mask.height, png::ColorType::Grayscale, &mask_pixels(mask))
}

/// The mask PNG of [`write_mask`] into `out` (standard output, say).
pub fn encode_mask(out: &mut dyn std::io::Write, mask: &crate::Mask) -> std::io::Result<()> {
    let data = mask_pixels(mask);
    encode(out, mask.width, mask.height, png::ColorType::Grayscale, png::BitDepth::Eight, &data)
}

/// Writes an 8-bit RGB PNG (atomically).
pub fn write_rgb(path: &Path, image: &Rgb) -> Result<()> {
    write(path, image.width, image.height, png::ColorType::Rgb, &image.data)
}

/// A 16-bit grayscale PNG (tests and tools that make depth images).
pub fn write_u16(path: &Path, image: &Image16) -> Result<()> {
    let bytes: Vec<u8> = image.data.iter().flat_map(|v| v.to_be_bytes()).collect();
    write_depth(path, image.width, image.height, png::ColorType::Grayscale, png::BitDepth::Sixteen, &bytes)
}
