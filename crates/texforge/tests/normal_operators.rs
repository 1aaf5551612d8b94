//! Height -> normal operators through the library: closed forms (flat,
//! ramps), the scalar f64 reference against the fast path, tiling, steep
//! fields, determinism.

use texforge::filter::Address;
use texforge::image::{Image, srgb};
use texforge::normal::{self, NormalEncoding, NormalParams, Operator, angle_deg, normals_reference};

const ADDRESSES: [Address; 3] = [Address::Wrap, Address::Clamp, Address::Mirror];

/// A deterministic pseudo-random value in [0, 1) per (x, y, seed).
fn hash01(x: u32, y: u32, seed: u32) -> f32 {
    let mut v = x.wrapping_mul(0x9E37_79B9) ^ y.wrapping_mul(0x85EB_CA6B) ^ seed.wrapping_mul(0xC2B2_AE35);
    v ^= v >> 15;
    v = v.wrapping_mul(0x2C1B_3C6D);
    v ^= v >> 12;
    (v >> 8) as f32 / (1u32 << 24) as f32
}

/// Smooth shape plus texel noise: every operator term matters.
fn field(w: u32, h: u32, seed: u32) -> Image {
    Image::from_fn(w, h, 1, |x, y, _| {
        let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
        0.3 * (6.0 * u).sin() * (4.0 * v + 1.0).cos() + 0.05 * hash01(x, y, seed)
    })
}

fn params(op: Operator, address: Address, scale: f64, y_down: bool) -> NormalParams {
    NormalParams { address, scale, y_down, ..NormalParams::new(op) }
}

fn v64(n: &[f32]) -> [f64; 3] {
    [n[0] as f64, n[1] as f64, n[2] as f64]
}

#[test]
fn flat_input_gives_exactly_up_for_every_operator_size_and_address() {
    for (w, h) in [(1, 1), (1, 5), (5, 1), (2, 3), (3, 3), (7, 4), (16, 16)] {
        let flat = Image::from_fn(w, h, 1, |_, _, _| 0.37);
        for op in Operator::ALL {
            for address in ADDRESSES {
                for y_down in [false, true] {
                    let n = normal::normals(&flat, &params(op, address, 1e3, y_down));
                    for t in n.data().chunks_exact(3) {
                        // -0.0 == 0.0: both are exactly zero
                        assert!(t == [0.0, 0.0, 1.0], "{op:?} {address:?} {w}x{h}: {t:?}");
                    }
                    let stored = normal::encode(&n, NormalEncoding::Rgb8);
                    let codes: Vec<u8> = stored.data().iter().map(|&v| srgb::unorm_u8(v)).collect();
                    assert!(codes.chunks_exact(3).all(|c| c == [128, 128, 255]), "{op:?}: {:?}", &codes[..3]);
                }
            }
        }
    }
}

#[test]
fn ramps_give_exactly_45_degrees_with_the_right_signs() {
    let (w, h) = (13, 11);
    // heights rising to the right, and rising down the image (towards -Y)
    let along_x = Image::from_fn(w, h, 1, |x, _, _| x as f32 * 0.25);
    let down_rows = Image::from_fn(w, h, 1, |_, y, _| y as f32 * 0.25);
    let diag = std::f32::consts::FRAC_1_SQRT_2;
    for op in Operator::ALL {
        let r = op.radius() as u32;
        for y_down in [false, true] {
            let p = params(op, Address::Clamp, 4.0, y_down);
            let nx = normal::normals(&along_x, &p);
            let nr = normal::normals(&down_rows, &p);
            for y in r..h - r {
                for x in r..w - r {
                    // h = x: the normal leans to -X by exactly 45 degrees
                    let t = nx.texel(x, y);
                    assert_eq!(t[0], -t[2], "{op:?} ({x}, {y})");
                    assert_eq!(t[1], 0.0, "{op:?}");
                    assert!((t[2] - diag).abs() <= f32::EPSILON, "{op:?}: {}", t[2]);
                    assert!((angle_deg(v64(t), [0.0, 0.0, 1.0]) - 45.0).abs() < 1e-5);
                    // h rising down the image: the surface falls towards +Y (up),
                    // so the normal leans to +Y; DirectX (+Y down) flips it
                    let t = nr.texel(x, y);
                    let sign = if y_down { -1.0 } else { 1.0 };
                    assert_eq!(t[1], sign * t[2], "{op:?} y_down={y_down} ({x}, {y})");
                    assert_eq!(t[0], 0.0);
                    assert!((t[2] - diag).abs() <= f32::EPSILON);
                }
            }
        }
    }
}

#[test]
fn fast_path_matches_the_scalar_reference() {
    for (w, h) in [(1, 1), (3, 2), (2, 9), (5, 7), (33, 17), (70, 6)] {
        let f = field(w, h, w * 31 + h);
        for op in Operator::ALL {
            for address in ADDRESSES {
                for (scale, y_down) in
                    [(1.0, false), (40.0, true), (-7.0, false), (1e6, false), (1e25, true), (-1e25, false)]
                {
                    let p = params(op, address, scale, y_down);
                    let fast = normal::normals(&f, &p);
                    let reference = normals_reference(&f, &p);
                    for (a, b) in fast.data().chunks_exact(3).zip(reference.data().chunks_exact(3)) {
                        let e = angle_deg(v64(a), v64(b));
                        assert!(e < 2e-4, "{op:?} {address:?} {w}x{h} scale {scale}: {e} deg, {a:?} vs {b:?}");
                    }
                }
            }
        }
    }
}

// (the AVX2 path against the portable one: a unit test of normal::gradient, on every supported extension)

#[test]
fn output_is_byte_identical_on_any_thread_count() {
    let f = field(129, 300, 9);
    for op in [Operator::Sobel, Operator::Multiscale] {
        let p = params(op, Address::Wrap, 20.0, false);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| normal::normals(&f, &p));
        let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap().install(|| normal::normals(&f, &p));
        assert!(one.data().iter().zip(three.data()).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}

#[test]
fn steep_fields_stay_finite_and_unit_length() {
    let f = field(40, 24, 3);
    for op in Operator::ALL {
        for address in ADDRESSES {
            // height range 1e6 over a texel of 1, and far beyond (the scaled path)
            for scale in [1e6, 1e12, 1e29] {
                let n = normal::normals(&f, &params(op, address, scale, false));
                for t in n.data().chunks_exact(3) {
                    let len = (t[0] as f64).hypot(t[1] as f64).hypot(t[2] as f64);
                    assert!(t.iter().all(|v| v.is_finite()) && (len - 1.0).abs() < 1e-6, "{op:?} {scale}: {t:?}");
                    assert!(t[2] >= 0.0);
                }
            }
        }
    }
}

#[test]
fn wrap_borders_equal_the_interior_of_the_shifted_input() {
    let (w, h) = (24u32, 18u32);
    let f = field(w, h, 11);
    // column 0 of f lands in column w/2 of the shifted input, row 0 in row h/2
    let shifted = Image::from_fn(w, h, 1, |x, y, _| f.texel((x + w / 2) % w, (y + h / 2) % h)[0]);
    for op in Operator::ALL {
        let p = params(op, Address::Wrap, 30.0, false);
        let (a, b) = (normal::normals(&f, &p), normal::normals(&shifted, &p));
        for y in 0..h {
            for x in 0..w {
                let (sx, sy) = ((x + w / 2) % w, (y + h / 2) % h);
                assert_eq!(a.texel(sx, sy), b.texel(x, y), "{op:?} at ({sx}, {sy})");
            }
        }
        // and the wrapped border differs from a clamped one (the test can see borders)
        let c = normal::normals(&f, &params(op, Address::Clamp, 30.0, false));
        assert_ne!(a.texel(0, 5), c.texel(0, 5), "{op:?}");
    }
}

#[test]
fn encodings_store_half_offsets_and_float_vectors() {
    let z = 0.75f32.sqrt();
    let n = Image::from_vec(2, 1, 3, vec![-0.5, 0.0, z, 0.0, 0.5, z]);
    let rg = normal::encode(&n, NormalEncoding::Rg16);
    assert_eq!(rg.data(), &[0.25, 0.5, 0.5, 0.75]);
    let f = normal::encode(&n, NormalEncoding::Rgba32f);
    assert_eq!(f.data(), &[-0.5, 0.0, z, 1.0, 0.0, 0.5, z, 1.0]);
    // decoding rebuilds z from x, y and undoes --y-down
    let back = normal::decode(&rg, false, false).unwrap();
    for (a, b) in back.data().iter().zip(n.data()) {
        assert!((a - b).abs() < 1e-6, "{a} {b}");
    }
    let flipped = normal::decode(&normal::encode(&n, NormalEncoding::Rgba8), false, true).unwrap();
    assert!((flipped.data()[4] + 0.5).abs() < 1e-6);
}

#[test]
fn the_same_surface_gives_the_same_normals_at_any_resolution() {
    // h(u, v) on a 1-unit-wide texture; --size 1 means scale = n (height units per texel x n)
    let surface = |u: f64, v: f64| 0.05 * (std::f64::consts::TAU * u).sin() * (std::f64::consts::TAU * 2.0 * v).cos();
    let sample = |n: u32| {
        Image::from_fn(n, n, 1, |x, y, _| surface((x as f64 + 0.5) / n as f64, (y as f64 + 0.5) / n as f64) as f32)
    };
    let (coarse, fine) = (sample(64), sample(256));
    let scale = |n: u32| normal::gradient_scale(1.0, 1.0, 1.0 / n as f64);
    // coarse texel (x, y) has its centre between fine texels 4x+1 and 4x+2: average those four
    let worst_against = |nf: &Image, nc: &Image| {
        let mut worst = 0.0f64;
        for y in 0..64 {
            for x in 0..64 {
                let mut m = [0.0f64; 3];
                for (fx, fy) in [(1, 1), (2, 1), (1, 2), (2, 2)] {
                    let t = nf.texel(4 * x + fx, 4 * y + fy);
                    for c in 0..3 {
                        m[c] += t[c] as f64;
                    }
                }
                worst = worst.max(angle_deg(m, v64(nc.texel(x, y))));
            }
        }
        worst
    };
    for op in [Operator::Central, Operator::Sobel, Operator::Sobel5] {
        let nc = normal::normals(&coarse, &params(op, Address::Wrap, scale(64), false));
        let nf = normal::normals(&fine, &params(op, Address::Wrap, scale(256), false));
        let worst = worst_against(&nf, &nc);
        // slopes up to 0.35 (19 degrees); the coarse grid's own error is the bound
        assert!(worst < 0.5, "{op:?}: 64^2 and 256^2 differ by {worst} deg");
        // without units (the same texel size at both resolutions) they differ by degrees
        let unitless = normal::normals(&fine, &params(op, Address::Wrap, scale(64), false));
        let apart = worst_against(&unitless, &nc);
        assert!(apart > 10.0 * worst && apart > 5.0, "{op:?}: {apart} vs {worst}");
    }
}
