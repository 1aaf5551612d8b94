//! Contact sheets: renders side by side, each under its label, drawn in a
//! 5 x 7 pixel font (written here: a label needs some forty glyphs, and a
//! font crate with a rasterizer is far more than that).

use crate::image::{AlphaMode, Image};

/// Rows of 5 pixels, top first, the left pixel in bit 4.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_lowercase() {
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        'a' => [0, 0, 14, 1, 15, 17, 15],
        'b' => [16, 16, 22, 25, 17, 17, 30],
        'c' => [0, 0, 14, 16, 16, 17, 14],
        'd' => [1, 1, 13, 19, 17, 17, 15],
        'e' => [0, 0, 14, 17, 31, 16, 14],
        'f' => [6, 9, 8, 28, 8, 8, 8],
        'g' => [0, 15, 17, 17, 15, 1, 14],
        'h' => [16, 16, 22, 25, 17, 17, 17],
        'i' => [4, 0, 12, 4, 4, 4, 14],
        'j' => [2, 0, 6, 2, 2, 18, 12],
        'k' => [16, 16, 18, 20, 24, 20, 18],
        'l' => [12, 4, 4, 4, 4, 4, 14],
        'm' => [0, 0, 26, 21, 21, 17, 17],
        'n' => [0, 0, 22, 25, 17, 17, 17],
        'o' => [0, 0, 14, 17, 17, 17, 14],
        'p' => [0, 0, 30, 17, 30, 16, 16],
        'q' => [0, 0, 13, 19, 15, 1, 1],
        'r' => [0, 0, 22, 25, 16, 16, 16],
        's' => [0, 0, 14, 16, 14, 1, 30],
        't' => [8, 8, 28, 8, 8, 9, 6],
        'u' => [0, 0, 17, 17, 17, 19, 13],
        'v' => [0, 0, 17, 17, 17, 10, 4],
        'w' => [0, 0, 17, 17, 21, 21, 10],
        'x' => [0, 0, 17, 10, 4, 10, 17],
        'y' => [0, 0, 17, 17, 15, 1, 14],
        'z' => [0, 0, 31, 2, 4, 8, 31],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        ',' => [0, 0, 0, 0, 12, 4, 8],
        '+' => [0, 4, 4, 31, 4, 4, 0],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        '/' => [0, 1, 2, 4, 8, 16, 0],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        '=' => [0, 0, 31, 0, 31, 0, 0],
        '(' => [2, 4, 8, 8, 8, 4, 2],
        ')' => [8, 4, 2, 2, 2, 4, 8],
        ' ' => [0; 7],
        // anything else: a box, so that a missing glyph shows
        _ => [31, 17, 17, 17, 17, 17, 31],
    }
}

/// Linear RGB images of one height side by side, 4 pixels apart, each under
/// a strip with its label (white on dark grey, the font scaled to the height).
#[must_use]
pub fn contact_sheet(panels: &[(String, Image)]) -> Image {
    let height = panels.iter().map(|(_, i)| i.height()).max().unwrap_or(1);
    let scale = (height / 180).clamp(1, 4);
    let strip = 11 * scale;
    let gap = 4;
    let width = panels.iter().map(|(_, i)| i.width()).sum::<u32>() + gap * panels.len().saturating_sub(1) as u32;
    let mut sheet = Image::new(width.max(1), height + strip, 3);
    sheet.alpha = AlphaMode::None;
    let (w, bg) = (width.max(1) as usize, 0.03f32);
    sheet.data_mut().fill(bg);
    let mut x0 = 0u32;
    for (label, image) in panels {
        let rgb = image.to_channels(3);
        for y in 0..rgb.height() {
            let row = rgb.row(y);
            let at = ((y + strip) as usize * w + x0 as usize) * 3;
            sheet.data_mut()[at..at + row.len()].copy_from_slice(row);
        }
        // the label, 2 scaled pixels in and down, clipped to the panel
        let mut pen = x0 + 2 * scale;
        for c in label.chars() {
            let g = glyph(c);
            for (gy, bits) in g.iter().enumerate() {
                for gx in 0..5 {
                    if bits & (16 >> gx) == 0 {
                        continue;
                    }
                    for sy in 0..scale {
                        for sx in 0..scale {
                            let (x, y) = (pen + gx * scale + sx, 2 * scale + gy as u32 * scale + sy);
                            if x < x0 + image.width() {
                                let at = (y as usize * w + x as usize) * 3;
                                sheet.data_mut()[at..at + 3].copy_from_slice(&[1.0, 1.0, 1.0]);
                            }
                        }
                    }
                }
            }
            pen += 6 * scale;
        }
        x0 += image.width() + gap;
    }
    sheet
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_sit_side_by_side_under_their_labels() {
        let a = Image::from_fn(20, 10, 3, |_, _, _| 0.5);
        let b = Image::from_fn(30, 10, 3, |_, _, _| 0.25);
        let sheet = contact_sheet(&[("a1".into(), a), ("b".into(), b)]);
        let strip = 11;
        assert_eq!((sheet.width(), sheet.height()), (20 + 4 + 30, 10 + strip));
        assert_eq!(sheet.texel(5, strip + 3), [0.5, 0.5, 0.5]);
        assert_eq!(sheet.texel(30, strip + 3), [0.25, 0.25, 0.25]);
        // the gap and the strip's background
        assert_eq!(sheet.texel(22, strip + 3), [0.03, 0.03, 0.03]);
        // 'a' has its top bar on row 2 of the glyph, at columns 1-3: (2 + 1, 2 + 2)
        assert_eq!(sheet.texel(3, 4), [1.0, 1.0, 1.0]);
        assert_eq!(sheet.texel(2, 4), [0.03, 0.03, 0.03]);
        // every glyph of the labels the CLI writes exists (no box)
        for c in "nearest bilinear trilinear rip aniso16 ewa16 affine perspective lod 0123456789-.,+_/:=()".chars() {
            assert!(c == ' ' || glyph(c) != [31, 17, 17, 17, 17, 17, 31], "{c}");
        }
    }
}
