//! A legend strip under a picture: colour swatches with their meaning,
//! drawn with plotters (text needs a TrueType font; without one the
//! swatches stand alone and the caller is told why).
use obsdet::render::Rgb;
use plotters::prelude::*;

const STRIP: u32 = 28;

/// `image` with a strip below it naming each colour of `entries`.
pub fn with_legend(image: &Rgb, entries: &[([u8; 3], &str)]) -> (Rgb, Option<String>) {
    let (w, h) = (image.width.max(360), image.height + STRIP);
    let mut data = vec![255u8; (w * h * 3) as usize];
    for row in 0..image.height as usize {
        let (src, dst) = (row * image.width as usize * 3, row * w as usize * 3);
        data[dst..dst + image.width as usize * 3].copy_from_slice(&image.data[src..src + image.width as usize * 3]);
    }
    let font = crate::bench::plots::font().err();
    {
        let root = BitMapBackend::with_buffer(&mut data, (w, h)).into_drawing_area();
        let mut x = 6i32;
        let y = image.height as i32 + 6;
        for (color, label) in entries {
            let c = RGBColor(color[0], color[1], color[2]);
            let _ = root.draw(&Rectangle::new([(x, y), (x + 16, y + 16)], c.filled()));
            x += 22;
            if font.is_none() {
                let style = ("sans-serif", 14).into_font().color(&BLACK);
                let _ = root.draw(&Text::new(label.to_string(), (x, y + 1), style));
                x += 8 * label.chars().count() as i32 + 14;
            } else {
                x += 6;
            }
        }
        let _ = root.present();
    }
    (Rgb { width: w, height: h, data }, font)
}

/// The legend of `Rgb::frames` (camera frame against level frame).
pub const FRAMES: [([u8; 3], &str); 3] = [
    (obsdet::render::IN_BOTH_FRAMES, "both frames"),
    (obsdet::render::CAMERA_FRAME_ONLY, "camera frame only"),
    (obsdet::render::LEVEL_FRAME_ONLY, "level frame only"),
];

/// The legend of `Rgb::compare` (the paper's Fig. 10/11).
pub const COMPARE: [([u8; 3], &str); 3] = [
    (obsdet::render::BOTH, "both"),
    (obsdet::render::ONLY_REFERENCE, "reference only"),
    (obsdet::render::ONLY_CANDIDATE, "candidate only"),
];
