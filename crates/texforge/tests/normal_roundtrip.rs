//! Normal map -> height -> normal map (least squares / Poisson) through the
//! library: the FFT solvers and the multigrid conjugate-gradient solver
//! return the input within a stated angle on smooth inputs.

use std::f32::consts::TAU;

use texforge::filter::Address;
use texforge::image::Image;
use texforge::normal::{self, NormalParams, Operator, Solver, angle_deg};

/// The largest and mean angle (degrees) between two normal images, over
/// texels at least `margin` texels from the border.
fn max_mean_angle(a: &Image, b: &Image, margin: u32) -> (f64, f64) {
    let mut max = 0.0f64;
    let mut sum = 0.0;
    let mut count = 0;
    for y in margin..a.height() - margin {
        for x in margin..a.width() - margin {
            let (p, q) = (a.texel(x, y), b.texel(x, y));
            let e = angle_deg([p[0] as f64, p[1] as f64, p[2] as f64], [q[0] as f64, q[1] as f64, q[2] as f64]);
            max = max.max(e);
            sum += e;
            count += 1;
        }
    }
    (max, sum / count as f64)
}

/// A periodic field with slopes up to about 30 degrees at scale 1.
fn periodic(w: u32, h: u32) -> Image {
    Image::from_fn(w, h, 1, |x, y, _| {
        let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
        6.0 * (TAU * u).sin() * (TAU * v).cos() + 2.0 * (TAU * (2.0 * u + v)).sin()
    })
}

/// A smooth field that does not tile (for clamp and mirror).
fn open_field(w: u32, h: u32) -> Image {
    Image::from_fn(w, h, 1, |x, y, _| {
        let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
        4.0 * (-((u - 0.3).powi(2) + (v - 0.6).powi(2)) * 8.0).exp() + 3.0 * u * v + 2.0 * (3.0 * u).sin()
    })
}

#[test]
fn normal_height_normal_returns_the_input_within_half_a_degree_on_smooth_fields() {
    let cases = [
        (Address::Wrap, Solver::FftWrap, periodic(128, 96)),
        (Address::Mirror, Solver::FftMirror, open_field(128, 96)),
        (Address::Clamp, Solver::MultigridCg, open_field(128, 96)),
    ];
    for (address, solver, height) in cases {
        for op in [Operator::Central, Operator::Sobel, Operator::Scharr] {
            let p = NormalParams { address, scale: 1.0, ..NormalParams::new(op) };
            let n = normal::normals(&height, &p);
            let (h2, report) = normal::to_height(&n, 1.0, solver);
            if let Some(r) = report {
                assert!(r.relative_residual <= 1e-9, "{r:?}");
            }
            let n2 = normal::normals(&h2, &p);
            let (max, mean) = max_mean_angle(&n, &n2, if address == Address::Wrap { 0 } else { 2 });
            // clamp and mirror see a kink at the border (the mirrored or
            // clamped neighbour), which the least-squares heights smooth over
            let (border_max, _) = max_mean_angle(&n, &n2, 0);
            assert!(border_max < 1.5, "{op:?} {address:?}: border {border_max}");
            // The Poisson integrator scales a slope of angular frequency w
            // (radians per texel) by cos^2(w / 2) on the way back (1 % for
            // wavelengths of 32 texels): on these smooth fields (wavelengths
            // of 48 texels and more, slopes up to ~20 degrees) the round trip
            // stays within 0.2 degrees at worst and 0.1 on average (away from a
            // non-tiling border: 1.5 degrees on it).
            eprintln!("{op:?} {address:?}: max {max:.4}, mean {mean:.4}");
            assert!(max < 0.2 && mean < 0.1, "{op:?} {address:?}: max {max}, mean {mean}");
        }
    }
}

#[test]
fn the_integrated_height_is_the_input_up_to_a_constant() {
    let height = periodic(64, 64);
    let p = NormalParams { address: Address::Wrap, scale: 2.5, ..NormalParams::new(Operator::Central) };
    let n = normal::normals(&height, &p);
    let (h2, _) = normal::to_height(&n, 2.5, Solver::FftWrap);
    let offset: f64 =
        height.data().iter().zip(h2.data()).map(|(a, b)| (*a - *b) as f64).sum::<f64>() / height.texel_count() as f64;
    let range = 16.0; // the field spans about -8..8
    for (a, b) in height.data().iter().zip(h2.data()) {
        let e = ((*a - *b) as f64 - offset).abs();
        assert!(e < 0.01 * range, "height error {e}");
    }
    assert_eq!(h2.channel_ranges()[0].unwrap().0, 0.0, "minimum shifted to 0");
}

#[test]
fn multigrid_cg_and_the_mirrored_fft_solve_the_same_problem() {
    for (w, h) in [(1, 1), (1, 7), (9, 1), (2, 2), (31, 45), (128, 96)] {
        let height = open_field(w, h);
        let p = NormalParams { address: Address::Clamp, scale: 1.0, ..NormalParams::new(Operator::Sobel) };
        let n = normal::normals(&height, &p);
        let (fft, _) = normal::to_height(&n, 1.0, Solver::FftMirror);
        let (cg, report) = normal::to_height(&n, 1.0, Solver::MultigridCg);
        let report = report.expect("CG reports");
        assert!(report.relative_residual <= 1e-9 && report.iterations < 200, "{w}x{h}: {report:?}");
        let max = fft.data().iter().zip(cg.data()).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(max < 1e-4, "{w}x{h}: solvers differ by {max}");
    }
}

#[test]
fn a_tilted_plane_needs_no_wrap_and_comes_back_exactly_in_clamp() {
    // a plane is the one field whose slopes are exact for every operator in
    // the interior; with clamp the solver has no periodic constraint
    let plane = Image::from_fn(20, 12, 1, |x, y, _| 0.25 * x as f32 - 0.5 * y as f32);
    let n = Image::from_fn(20, 12, 3, |_, _, c| {
        let v = [-0.25f32, -0.5, 1.0];
        let len = (v[0] * v[0] + v[1] * v[1] + 1.0).sqrt();
        v[c] / len
    });
    let (h, report) = normal::to_height(&n, 1.0, Solver::MultigridCg);
    assert!(report.unwrap().relative_residual <= 1e-9);
    let off = plane.data()[0] - h.data()[0];
    for (a, b) in plane.data().iter().zip(h.data()) {
        assert!((a - b - off).abs() < 1e-4, "{a} vs {b}");
    }
}
