//! The rasterizer against closed forms: perspective-correct UVs equal the
//! exact ray-plane UVs, derivatives equal the exact ones, clipping at and
//! behind the eye, the fill rule through supersampling, depth, culling,
//! degenerate input, and the same bits on any thread count.

use std::sync::Mutex;

use glam::{DMat4, DVec3, DVec4};
use texforge::Image;
use texforge::raster::{
    Camera, Derivatives, FnShader, Fragment, Interpolation, Projection, RenderOptions, Stats, Vertex, render,
};

/// `render` with a shader of two closures.
fn draw<const A: usize>(
    vertices: &[Vertex<A>],
    triangles: &[[u32; 3]],
    opts: &RenderOptions,
    shade: impl Fn(&Fragment<A>) -> [f32; 4] + Sync,
    background: impl Fn(f64, f64) -> [f32; 4] + Sync,
) -> texforge::Result<(Image, Stats)> {
    render(vertices, triangles, opts, &FnShader(shade, background))
}

/// A floor (y = 0) square of side 2 s centred under the origin, two
/// triangles wound counter-clockwise seen from above, with attributes
/// (u, v) = (x, z) / s + offset.
fn floor(view_proj: &DMat4, s: f64, offset: f64) -> (Vec<Vertex<2>>, Vec<[u32; 3]>) {
    let corners = [(-s, s), (s, s), (s, -s), (-s, -s)];
    let vertices = corners
        .iter()
        .map(|&(x, z)| {
            let c = *view_proj * DVec4::new(x, 0.0, z, 1.0);
            Vertex { clip: c.to_array(), attrs: [x / s + offset, z / s + offset] }
        })
        .collect();
    (vertices, vec![[0, 1, 2], [0, 2, 3]])
}

/// The exact (u, v) where the ray through screen point (x, y) meets the floor.
fn ray_floor_uv(cam: &Camera, p: (f64, f64), size: (f64, f64), s: f64, offset: f64) -> Option<[f64; 2]> {
    let (o, d) = cam.ray(p, size);
    if d.y >= 0.0 {
        return None;
    }
    let t = -o.y / d.y;
    let hit = o + t * d;
    Some([hit.x / s + offset, hit.z / s + offset])
}

fn low_camera(height: f64) -> Camera {
    Camera {
        position: DVec3::new(0.0, height, 0.0),
        target: DVec3::new(0.0, 0.0, -10.0),
        up: DVec3::Y,
        projection: Projection::Perspective { fov_y: 60.0 },
        near: 0.05,
        far: 500.0,
    }
}

/// Max |uv - exact| over every visible sample, in texels of a 1024^2 texture, and the
/// max relative error of the analytic derivatives against the exact ones.
fn uv_errors(cam: &Camera, offset: f64, opts: &RenderOptions) -> (f64, f64, Stats) {
    let size = (f64::from(opts.width), f64::from(opts.height));
    // wider than the view out to the far plane
    let s = 2000.0;
    let (vertices, triangles) = floor(&cam.view_projection(size.0 / size.1), s, offset);
    let worst = Mutex::new((0f64, 0f64));
    let (_, stats) = draw(
        &vertices,
        &triangles,
        opts,
        |f| {
            let exact = ray_floor_uv(cam, (f.x, f.y), size, s, offset).expect("a visible floor sample looks down");
            let err = (f.attrs[0] - exact[0]).abs().max((f.attrs[1] - exact[1]).abs()) * 1024.0;
            // the exact derivative along x by a central difference of the closed form (h: 1e-3 px;
            // without the offset, which would cancel most of the difference's digits)
            let h = 1e-3;
            let (a, b) =
                (ray_floor_uv(cam, (f.x - h, f.y), size, s, 0.0), ray_floor_uv(cam, (f.x + h, f.y), size, s, 0.0));
            let mut rel = 0.0;
            if let (Some(a), Some(b)) = (a, b) {
                for k in 0..2 {
                    let want = (b[k] - a[k]) / (2.0 * h);
                    let scale = f.ddx[0].abs().max(f.ddx[1].abs()).max(1e-12);
                    rel = f64::max(rel, (f.ddx[k] - want).abs() / scale);
                }
            }
            let mut w = worst.lock().expect("lock");
            w.0 = w.0.max(err);
            w.1 = w.1.max(rel);
            [1.0, 1.0, 1.0, 1.0]
        },
        |_, _| [0.0; 4],
    )
    .expect("render");
    let (uv, d) = *worst.lock().expect("lock");
    (uv, d, stats)
}

#[test]
fn perspective_correct_uvs_are_the_exact_ray_plane_uvs() {
    let opts = RenderOptions { width: 320, height: 180, ..RenderOptions::default() };
    for (height, offset) in [(1.0, 0.0), (1.0, 1e5), (0.02, 0.0), (0.02, -1e5)] {
        let (uv, d, stats) = uv_errors(&low_camera(height), offset, &opts);
        eprintln!(
            "camera height {height}, uv offset {offset:e}: uv error {uv:.2e} texels, d/dx relative error {d:.2e}"
        );
        // the floor (wider than the view) reaches within a pixel of the horizon (the far plane),
        // and for the low camera the bottom rows see it nearer than the near plane: clipped
        assert!(stats.covered > 320 * 60, "{stats:?}");
        // f64 throughout: far below a texel even at u = 1e5 and at grazing angles
        assert!(uv < 1e-4, "uv error {uv:e} texels");
        // the central difference's own error (h^2 f''') bounds this check, not the rasterizer
        assert!(d < 1e-4, "derivative error {d:e}");
    }
}

#[test]
fn affine_interpolation_shows_the_kink_and_equals_perspective_without_depth() {
    let opts = RenderOptions { width: 160, height: 90, ..RenderOptions::default() };
    let affine = RenderOptions { interpolation: Interpolation::Affine, ..opts };
    let cam = low_camera(1.0);
    let (uv, _, _) = uv_errors(&cam, 0.0, &opts);
    // affine is wrong by far more than a texel under perspective
    let size = (160.0, 90.0);
    let (vertices, triangles) = floor(&cam.view_projection(size.0 / size.1), 200.0, 0.0);
    let worst = Mutex::new(0f64);
    draw(
        &vertices,
        &triangles,
        &affine,
        |f| {
            let exact = ray_floor_uv(&cam, (f.x, f.y), size, 200.0, 0.0).expect("visible");
            let mut w = worst.lock().expect("lock");
            *w = w.max((f.attrs[1] - exact[1]).abs() * 1024.0);
            [1.0; 4]
        },
        |_, _| [0.0; 4],
    )
    .expect("render");
    let affine_err = *worst.lock().expect("lock");
    eprintln!("affine: {affine_err:.1} texels off (perspective: {uv:.1e})");
    assert!(affine_err > 1000.0 * uv.max(1e-9) && affine_err > 10.0);
    // orthographic: w = 1 everywhere, the two interpolations agree
    let ortho = Camera { projection: Projection::Orthographic { height: 3.0 }, ..low_camera(5.0) };
    let vp = ortho.view_projection(size.0 / size.1);
    let (vertices, triangles) = floor(&vp, 200.0, 0.0);
    let collect = |o: &RenderOptions| {
        let out = Mutex::new(Vec::new());
        draw(
            &vertices,
            &triangles,
            o,
            |f| {
                out.lock().expect("lock").push((f.x.to_bits(), f.y.to_bits(), f.attrs, f.ddx, f.ddy));
                [1.0; 4]
            },
            |_, _| [0.0; 4],
        )
        .expect("render");
        let mut v = out.into_inner().expect("lock");
        v.sort_by_key(|e| (e.0, e.1));
        v
    };
    let (p, a) = (collect(&opts), collect(&affine));
    assert_eq!(p.len(), a.len());
    assert!(!p.is_empty());
    for (p, a) in p.iter().zip(&a) {
        for k in 0..2 {
            assert!(
                (p.2[k] - a.2[k]).abs() < 1e-12 && (p.3[k] - a.3[k]).abs() < 1e-12 && (p.4[k] - a.4[k]).abs() < 1e-12
            );
        }
    }
}

#[test]
fn quad_derivatives_are_differences_across_the_quad() {
    let cam = low_camera(1.0);
    let size = (64.0, 64.0);
    let (vertices, triangles) = floor(&cam.view_projection(1.0), 200.0, 0.0);
    let opts = RenderOptions { width: 64, height: 64, derivatives: Derivatives::Quad, ..RenderOptions::default() };
    let worst = Mutex::new(0f64);
    draw(
        &vertices,
        &triangles,
        &opts,
        |f| {
            // the quad's corner sample and its neighbours, by the closed form
            let (qx, qy) = ((f.x - 0.5).floor() as i64 & !1, (f.y - 0.5).floor() as i64 & !1);
            let (qx, qy) = (qx as f64 + 0.5, qy as f64 + 0.5);
            let uv = |x: f64, y: f64| ray_floor_uv(&cam, (x, y), size, 200.0, 0.0);
            if let (Some(a), Some(r), Some(d)) = (uv(qx, qy), uv(qx + 1.0, qy), uv(qx, qy + 1.0)) {
                let mut w = worst.lock().expect("lock");
                for k in 0..2 {
                    let scale = (r[k] - a[k]).abs().max((d[k] - a[k]).abs()).max(1e-9);
                    *w = w.max(((f.ddx[k] - (r[k] - a[k])).abs() + (f.ddy[k] - (d[k] - a[k])).abs()) / scale);
                }
            }
            [1.0; 4]
        },
        |_, _| [0.0; 4],
    )
    .expect("render");
    let w = *worst.lock().expect("lock");
    assert!(w < 1e-6, "{w:e}");
}

/// A floor that runs behind the camera and under it: clipped at the near
/// plane, drawn below the horizon up to the far plane, and nothing above.
#[test]
fn triangles_through_and_behind_the_eye_are_clipped() {
    let cam = Camera { target: DVec3::new(0.0, 1.0, -10.0), ..low_camera(1.0) };
    let (w, h) = (96u32, 64u32);
    let size = (f64::from(w), f64::from(h));
    let (vertices, triangles) = floor(&cam.view_projection(size.0 / size.1), 1000.0, 0.0);
    let opts = RenderOptions { width: w, height: h, ..RenderOptions::default() };
    let (image, stats) = draw(&vertices, &triangles, &opts, |_| [1.0; 4], |_, _| [0.0; 4]).expect("render");
    // (one of the two triangles lies right of the view: the diagonal runs at 45 degrees, the view 40)
    assert_eq!((stats.drawn, stats.drawn + stats.outside), (1, 2), "{stats:?}");
    for y in 0..h {
        for x in 0..w {
            let (o, d) = cam.ray((f64::from(x) + 0.5, f64::from(y) + 0.5), size);
            let depth = |t: f64| (o + t * d - cam.position).dot((cam.target - cam.position).normalize());
            let want = if d.y < 0.0 && depth(-o.y / d.y) < 0.95 * cam.far {
                Some(1.0)
            } else if d.y >= 0.0 {
                Some(0.0)
            } else {
                None // near the far plane's cut
            };
            if let Some(want) = want {
                assert_eq!(image.texel(x, y)[0], want, "pixel ({x}, {y})");
            }
        }
    }
    // a triangle with a vertex on the eye plane (w = 0) and one wholly behind the eye
    let vp = cam.view_projection(size.0 / size.1);
    let clip = |p: DVec3| (vp * p.extend(1.0)).to_array();
    let eye = Vertex { clip: clip(cam.position + DVec3::new(0.5, -0.5, 0.0)), attrs: [0.0; 2] };
    let ahead = |x: f64| Vertex { clip: clip(DVec3::new(x, 0.0, -5.0)), attrs: [0.0; 2] };
    let behind = |x: f64| Vertex { clip: clip(DVec3::new(x, 0.0, 5.0)), attrs: [0.0; 2] };
    assert!(eye.clip[3].abs() < 1e-12, "{:?}", eye.clip);
    let vs = vec![eye, ahead(-1.0), ahead(1.0), behind(-1.0), behind(1.0), behind(0.0)];
    let (_, stats) = draw(&vs, &[[0, 1, 2], [3, 4, 5]], &opts, |_| [1.0; 4], |_, _| [0.0; 4]).expect("render");
    assert_eq!((stats.drawn, stats.outside, stats.degenerate), (1, 1, 0), "{stats:?}");
}

#[test]
fn degenerate_and_nan_triangles_are_skipped_and_counted() {
    let v = |x: f64, y: f64| Vertex { clip: [x, y, 0.5, 1.0], attrs: [] };
    let vs = vec![v(-0.5, -0.5), v(0.5, -0.5), v(0.0, 0.5), v(1.0, -0.5), v(f64::NAN, 0.0), v(0.0, f64::INFINITY)];
    let triangles = [
        [0, 1, 2], // fine
        [0, 0, 2], // repeated vertex
        [0, 1, 3], // collinear
        [0, 4, 2], // NaN
        [0, 1, 5], // infinite
        [0, 1, 9], // index out of range
    ];
    let opts = RenderOptions { width: 32, height: 32, ..RenderOptions::default() };
    let (image, stats) = draw(&vs, &triangles, &opts, |_| [1.0; 4], |_, _| [0.0; 4]).expect("render");
    assert_eq!((stats.triangles, stats.drawn, stats.degenerate), (6, 1, 5), "{stats:?}");
    assert!(image.data().iter().all(|v| v.is_finite()));
    // a triangle smaller than a sample's spacing in fixed point (zero area): degenerate too
    let tiny = vec![v(0.0, 0.0), v(1e-9, 0.0), v(0.0, 1e-9)];
    let (_, stats) = draw(&tiny, &[[0, 1, 2]], &opts, |_| [1.0; 4], |_, _| [0.0; 4]).expect("render");
    assert_eq!(stats.degenerate, 1, "{stats:?}");
}

#[test]
fn nearer_triangles_win_and_back_faces_cull_by_option() {
    let v = |x: f64, y: f64, z: f64| Vertex { clip: [x, y, z, 1.0], attrs: [z] };
    // counter-clockwise in NDC: front-facing
    let vs = vec![
        v(-1.0, -1.0, 0.7),
        v(1.0, -1.0, 0.7),
        v(0.0, 1.0, 0.7),
        v(-1.0, -1.0, 0.3),
        v(1.0, -1.0, 0.3),
        v(0.0, 1.0, 0.3),
    ];
    let opts = RenderOptions { width: 16, height: 16, ..RenderOptions::default() };
    let shade = |f: &Fragment<1>| [f.attrs[0] as f32, f32::from(u8::from(f.front)), 0.0, 1.0];
    for order in [[[0, 1, 2], [3, 4, 5]], [[3, 4, 5], [0, 1, 2]]] {
        let (image, _) = draw(&vs, &order, &opts, shade, |_, _| [0.0; 4]).expect("render");
        assert_eq!(image.texel(8, 8), [0.3, 1.0, 0.0, 1.0]);
    }
    // clockwise: a back face, drawn unless culled
    let back = [[0, 2, 1]];
    let (image, stats) = draw(&vs, &back, &opts, shade, |_, _| [0.0; 4]).expect("render");
    assert_eq!((image.texel(8, 8)[1], stats.drawn), (0.0, 1));
    let culling = RenderOptions { cull_back: true, ..opts };
    let (image, stats) = draw(&vs, &back, &culling, shade, |_, _| [0.0; 4]).expect("render");
    assert_eq!((image.texel(8, 8)[3], stats.culled), (0.0, 1));
}

#[test]
fn supersampling_averages_an_n_by_n_grid() {
    // a triangle whose vertical edge runs through pixel 5's middle (x = 5.5 px of 16)
    let x = 2.0 * 5.5 / 16.0 - 1.0;
    let vs = vec![
        Vertex { clip: [-3.0, -3.0, 0.5, 1.0], attrs: [] },
        Vertex { clip: [x, -3.0, 0.5, 1.0], attrs: [] },
        Vertex { clip: [x, 3.0, 0.5, 1.0], attrs: [] },
        Vertex { clip: [-3.0, 3.0, 0.5, 1.0], attrs: [] },
    ];
    for n in [1, 2, 4, 5] {
        let opts = RenderOptions { width: 16, height: 16, ssaa: n, ..RenderOptions::default() };
        let (image, stats) = draw(&vs, &[[0, 1, 2], [0, 2, 3]], &opts, |_| [1.0; 4], |_, _| [0.0; 4]).expect("render");
        // columns 0..5 covered, 6.. not; column 5 by its samples left of its middle: those at
        // (i + 1/2) / n < 1/2 (one at exactly 1/2, n odd, lies on a right edge: out)
        assert_eq!(image.texel(5, 8)[0], (n / 2) as f32 / n as f32, "ssaa {n}");
        assert_eq!((image.texel(4, 8)[0], image.texel(6, 8)[0]), (1.0, 0.0));
        assert_eq!(stats.covered, u64::from(n * n) * 16 * 5 + u64::from(n * (n / 2)) * 16);
    }
}

#[test]
fn images_have_the_same_bits_on_any_thread_count() {
    let cam = low_camera(0.5);
    let (vertices, triangles) = floor(&cam.view_projection(2.0), 50.0, 0.0);
    let opts = RenderOptions { width: 200, height: 100, ssaa: 2, ..RenderOptions::default() };
    let draw = || {
        draw(
            &vertices,
            &triangles,
            &opts,
            |f| [f.attrs[0].fract() as f32, f.attrs[1].fract() as f32, f.ddx[0] as f32, 1.0],
            |x, y| [(x / 200.0) as f32, (y / 100.0) as f32, 0.0, 1.0],
        )
        .expect("render")
        .0
    };
    let on = |n: usize| rayon::ThreadPoolBuilder::new().num_threads(n).build().expect("pool").install(draw);
    let (one, two) = (on(1), on(3));
    assert!(one.data().iter().zip(two.data()).all(|(a, b)| a.to_bits() == b.to_bits()));
}

/// Large triangles (whole 16 x 16 tiles inside them, which the rasterizer
/// fills without testing each sample) cover exactly the sample centres
/// inside them: a quad split along a diagonal over random rotations, each
/// pixel checked against the quad and the diagonal in f64 (pixels within
/// 0.01 of an edge are skipped: the vertices snap to 1/256 of a pixel).
#[test]
fn whole_tiles_inside_large_triangles_are_covered_exactly() {
    let (w, h) = (160u32, 120u32);
    let opts = RenderOptions { width: w, height: h, ..RenderOptions::default() };
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut checked = 0u64;
    for case in 0..40 {
        let (angle, r) = (rnd() * std::f64::consts::TAU, 40.0 + 60.0 * rnd());
        let (cx, cy) = (80.0 + 10.0 * rnd(), 60.0 + 10.0 * rnd());
        // counter-clockwise in NDC (y up), so both triangles face the camera
        let p: Vec<(f64, f64)> = (0..4)
            .map(|k| {
                let t = angle + f64::from(k) * std::f64::consts::FRAC_PI_2;
                (cx + r * t.cos(), cy - r * t.sin())
            })
            .collect();
        let vs: Vec<Vertex<0>> = p
            .iter()
            .map(|&(x, y)| Vertex {
                clip: [2.0 * x / f64::from(w) - 1.0, 1.0 - 2.0 * y / f64::from(h), 0.5, 1.0],
                attrs: [],
            })
            .collect();
        let (image, _) =
            draw(&vs, &[[0, 1, 2], [0, 2, 3]], &opts, |f| [1.0 + f.triangle as f32, 0.0, 0.0, 1.0], |_, _| [0.0; 4])
                .expect("render");
        // signed distance of (x, y) to the left of a -> b in screen space (y down)
        let side = |a: (f64, f64), b: (f64, f64), q: (f64, f64)| {
            ((b.0 - a.0) * (q.1 - a.1) - (b.1 - a.1) * (q.0 - a.0)) / (b.0 - a.0).hypot(b.1 - a.1)
        };
        for y in 0..h {
            for x in 0..w {
                let q = (f64::from(x) + 0.5, f64::from(y) + 0.5);
                let edges: Vec<f64> = (0..4).map(|k| side(p[k], p[(k + 1) % 4], q)).collect();
                let diagonal = side(p[0], p[2], q);
                if edges.iter().chain([&diagonal]).any(|d| d.abs() < 0.01) {
                    continue;
                }
                // screen y runs down, so the quad's inside is where every side is negative
                let inside = edges.iter().all(|&d| d < 0.0);
                let want = if !inside {
                    0.0
                } else if (diagonal < 0.0) == (side(p[0], p[2], p[1]) < 0.0) {
                    // on p1's side: triangle 0, 1, 2
                    1.0
                } else {
                    2.0
                };
                assert_eq!(image.texel(x, y)[0], want, "case {case}: pixel ({x}, {y}), {edges:?} {diagonal}");
                checked += 1;
            }
        }
    }
    assert!(checked > 40 * 15_000, "{checked} pixels checked");
}
