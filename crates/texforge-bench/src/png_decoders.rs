//! The PNG decoders the registries offer, on the end-to-end section's inputs
//! (a photograph-like RGBA8 image, a 16-bit height map) and on a synthetic
//! one of flat areas and gradients: decoded MB/s on one thread (inflation
//! is serial), each decoder's samples checked against the png crate's.
//! This is the measurement texforge's choice of decoder rests on.

use std::path::Path;

use super::{BenchConfig, Table, sig, time_best};

/// The samples of a PNG as values (8- or 16-bit), in the file's channel order.
type Samples = Vec<u16>;

/// The png crate (0.18), as texforge reads: the whole frame into one buffer.
fn png_crate(bytes: &[u8]) -> Samples {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().expect("png: header");
    let mut buf = vec![0u8; reader.output_buffer_size().expect("png: buffer size")];
    let info = reader.next_frame(&mut buf).expect("png: frame");
    let sixteen = info.bit_depth == png::BitDepth::Sixteen;
    samples(&buf[..info.buffer_size()], sixteen)
}

/// zune-png (0.5): the stored samples, big-endian like the file.
fn zune(bytes: &[u8]) -> Samples {
    use zune_core::bytestream::ZCursor;
    use zune_core::options::DecoderOptions;
    let options = DecoderOptions::default().set_byte_endian(zune_core::bit_depth::ByteEndian::BE);
    let mut decoder = zune_png::PngDecoder::new_with_options(ZCursor::new(bytes), options);
    decoder.decode_headers().expect("zune-png: header");
    let sixteen = decoder.depth().is_some_and(|d| d == zune_core::bit_depth::BitDepth::Sixteen);
    let raw = decoder.decode_raw().expect("zune-png: decode");
    samples(&raw, sixteen)
}

/// lodepng (3, its Rust port, zlib-rs inflation), to the file's own colour type and depth.
fn lodepng(bytes: &[u8], channels: usize, sixteen: bool) -> Samples {
    use lodepng::ColorType;
    let colour = match channels {
        1 => ColorType::GREY,
        2 => ColorType::GREY_ALPHA,
        3 => ColorType::RGB,
        _ => ColorType::RGBA,
    };
    match lodepng::decode_memory(bytes, colour, if sixteen { 16 } else { 8 }).expect("lodepng: decode") {
        // (its 16-bit samples are the file's big-endian bytes in place)
        lodepng::Image::Grey16(b) => b.buffer.iter().map(|g| u16::from_be(g.value())).collect(),
        lodepng::Image::RGBA(b) => b.buffer.iter().flat_map(|p| [p.r, p.g, p.b, p.a]).map(u16::from).collect(),
        lodepng::Image::RGB(b) => b.buffer.iter().flat_map(|p| [p.r, p.g, p.b]).map(u16::from).collect(),
        lodepng::Image::Grey(b) => b.buffer.iter().map(|g| u16::from(g.value())).collect(),
        _ => panic!("lodepng: an unexpected colour type"),
    }
}

/// Bytes as sample values: one a sample, or two big-endian.
fn samples(bytes: &[u8], sixteen: bool) -> Samples {
    if sixteen {
        bytes.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect()
    } else {
        bytes.iter().map(|&b| u16::from(b)).collect()
    }
}

/// `n x n` RGBA codes of flat areas and gradients (user-interface art, decals, masks):
/// cells of one colour, a soft ramp in one channel, alpha mostly opaque with cut-outs.
pub(crate) fn synthetic(n: u32) -> Vec<u8> {
    let mut out = Vec::with_capacity(n as usize * n as usize * 4);
    for y in 0..n {
        for x in 0..n {
            let cell = ((x / 64) * 7 + (y / 64) * 13) % 5;
            let ramp = (x * 255 / n.max(1)) as u8;
            let hole = (x / 32 + y / 32) % 9 == 0;
            out.extend_from_slice(&[(cell * 50) as u8, ramp, 40 + (cell * 30) as u8, if hole { 0 } else { 255 }]);
        }
    }
    out
}

/// A decoder under test, on the bytes it was given.
type Decode<'a> = Box<dyn Fn() -> Samples + 'a>;

/// The table: every decoder on every input (name, path, channels, 16-bit), best of `reps` on this thread.
#[must_use]
pub fn table(cfg: &BenchConfig, inputs: &[(&str, &Path, usize, bool)]) -> Table {
    let reps = if cfg.quick { 1 } else { 5 };
    let mut table = Table::new(
        "PNG decoders",
        "",
        &["input", "file MB", "decoder", "ms", "decoded MB/s", "x png crate's time", "same samples"],
    );
    let mut ratios = vec![];
    for &(name, path, channels, sixteen) in inputs {
        let bytes = std::fs::read(path).expect("the input");
        let (png_s, want) = time_best(reps, || png_crate(&bytes));
        let decoded = want.len() as f64 * if sixteen { 2.0 } else { 1.0 };
        let decoders: [(&str, Decode); 3] = [
            ("png 0.18 (texforge's)", Box::new(|| png_crate(&bytes))),
            ("zune-png 0.5", Box::new(|| zune(&bytes))),
            ("lodepng 3 (zlib-rs)", Box::new(|| lodepng(&bytes, channels, sixteen))),
        ];
        for (decoder, f) in decoders {
            let (s, got) = if decoder.starts_with("png ") { (png_s, want.clone()) } else { time_best(reps, f) };
            if !decoder.starts_with("png ") {
                ratios.push((decoder, name, s / png_s));
            }
            table.row(vec![
                name.into(),
                sig(bytes.len() as f64 / 1e6, 3),
                decoder.into(),
                sig(s * 1e3, 3),
                sig(decoded / s / 1e6, 3),
                sig(s / png_s, 3),
                if got == want { "yes".into() } else { "NO".into() },
            ]);
        }
    }
    // where a rival beats the png crate, and by how much
    let wins: Vec<String> = ratios
        .iter()
        .filter(|r| r.2 < 1.0)
        .map(|(decoder, input, ratio)| format!("{decoder} on the {input} ({}x the png crate's time)", sig(*ratio, 3)))
        .collect();
    let verdict = if wins.is_empty() {
        "no other decoder is faster on any input, and texforge reads PNG with the png crate".to_string()
    } else {
        format!(
            "the png crate is faster in {} of the {} comparisons (the others: {}); texforge reads PNG with it",
            ratios.len() - wins.len(),
            ratios.len(),
            wins.join(", ")
        )
    };
    table.note = format!(
        "Each decoder reads the file from memory into the file's own samples (8 or 16 bits, its channels), on one thread (PNG inflation is serial; none of these decoders uses more), best of {reps}; `same samples` compares every sample with the png crate's. The inputs are the section's own: the photograph-like RGBA PNG of the first table, a 16-bit height map as in the second, and a synthetic RGBA image of flat cells, a ramp and cut-outs, all at zlib's default level. Here {verdict}, which also gives it the colour chunks (sRGB, gAMA, cICP, iCCP) and row-by-row decoding (the overlapped 8-bit path)."
    );
    table
}
