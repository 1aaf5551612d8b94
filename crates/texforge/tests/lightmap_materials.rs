//! glTF materials: baseColorFactor x baseColorTexture and emissiveFactor x
//! emissiveTexture, with the texture embedded in a .glb, its sampler and
//! KHR_texture_transform; the scene's albedo / emission override them.

use std::path::Path;

use texforge::lightmap::Scene;

/// A 2 x 2 RGB PNG: (0, 0), (1, 0), (0, 1), (1, 1) hold these codes.
const TEXELS: [[u8; 3]; 4] = [[10, 20, 30], [40, 50, 60], [70, 80, 90], [200, 150, 100]];

fn png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(2, 2, |x, y| image::Rgb(TEXELS[(y * 2 + x) as usize]));
    let mut out = std::io::Cursor::new(vec![]);
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// IEC 61966-2-1, in f64.
fn srgb(code: u8) -> f64 {
    let c = code as f64 / 255.0;
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// One triangle whose TEXCOORD_0 (and TEXCOORD_1) is (0, 0), (1, 0), (0, 1),
/// wound (0, 2, 1) to face +Y; the PNG is
/// embedded in the binary chunk. Base colour: factor [0.5, 0.8, 1] x the
/// texture through a transform (offset [0.75, 0.25], rotation pi/2, scale 0.5),
/// nearest, clamped; emission: factor [2, 3, 4] x the same texture, untransformed.
fn glb() -> Vec<u8> {
    let floats: Vec<f32> = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
        .iter()
        .flatten()
        .copied()
        .chain([0.0, 0.0, 1.0, 0.0, 0.0, 1.0])
        .collect();
    let mut bin: Vec<u8> = floats.iter().flat_map(|v| v.to_le_bytes()).collect();
    bin.extend([0u32, 2, 1].iter().flat_map(|v| v.to_le_bytes())); // counter-clockwise from +Y
    let image_offset = bin.len();
    let png = png();
    bin.extend(&png);
    bin.resize(bin.len().next_multiple_of(4), 0);
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_texture_transform"],"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1,"TEXCOORD_1":1}},"indices":2,"material":0}}]}}],
"materials":[{{"pbrMetallicRoughness":{{"baseColorFactor":[0.5,0.8,1.0,1.0],"baseColorTexture":{{"index":0,
"extensions":{{"KHR_texture_transform":{{"offset":[0.75,0.25],"rotation":1.5707963267948966,"scale":[0.5,0.5]}}}}}}}},
"emissiveFactor":[2,3,4],"emissiveTexture":{{"index":0}}}}],
"textures":[{{"source":0,"sampler":0}}],"samplers":[{{"magFilter":9728,"wrapS":33071,"wrapT":33071}}],
"images":[{{"bufferView":3,"mimeType":"image/png"}}],
"buffers":[{{"byteLength":{}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":24}},
{{"buffer":0,"byteOffset":60,"byteLength":12}},{{"buffer":0,"byteOffset":{image_offset},"byteLength":{}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,0,1]}},
{{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}},{{"bufferView":2,"componentType":5125,"count":3,"type":"SCALAR"}}]}}"#,
        bin.len(),
        png.len()
    );
    let mut json = json.into_bytes();
    json.resize(json.len().next_multiple_of(4), b' ');
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}

fn close(got: glam::Vec3, expect: [f64; 3], what: &str) {
    for k in 0..3 {
        assert!((got[k] as f64 - expect[k]).abs() < 1e-6, "{what}: {got} vs {expect:?}");
    }
}

#[test]
fn gltf_materials_are_read_with_sampler_and_transform() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tri.glb"), glb()).unwrap();
    let sp = dir.path().join("scene.toml");
    let scene = Scene::parse("[[mesh]]\nfile = \"tri.glb\"\n", &sp).unwrap();
    let m = &scene.meshes[0];
    // corners in index order are vertices 0, 2, 1: material UV = b2 (1, 0) + b1 (0, 1)
    let bary = |u: f32, v: f32| [1.0 - u - v, v, u];
    // base colour: uv' = (0.75 - 0.5 v, 0.25 + 0.5 u) (the extension's matrix), nearest texel of 2 x 2
    for ((u, v), texel) in [((0.2, 0.6), 0), ((0.6, 0.2), 3), ((0.2, 0.2), 1)] {
        let (x, y) = (((0.75 - 0.5 * v) * 2.0f64).floor(), ((0.25 + 0.5 * u) * 2.0f64).floor());
        assert_eq!((y * 2.0 + x) as usize, texel, "hand-computed texel");
        let c = TEXELS[texel];
        let expect = [0.5 * srgb(c[0]), 0.8 * srgb(c[1]), srgb(c[2])];
        close(m.albedo_at(0, bary(u as f32, v as f32)), expect, &format!("albedo at ({u}, {v})"));
    }
    // emission: untransformed, the texel under (u, v)
    for ((u, v), texel) in [((0.2, 0.6), 2), ((0.6, 0.2), 1), ((0.2, 0.2), 0)] {
        let c = TEXELS[texel];
        let expect = [2.0 * srgb(c[0]), 3.0 * srgb(c[1]), 4.0 * srgb(c[2])];
        close(m.emission_at(0, bary(u, v)), expect, &format!("emission at ({u}, {v})"));
    }
    // the scene's values replace the file's
    let scene = Scene::parse("[[mesh]]\nfile = \"tri.glb\"\nalbedo = 0.25\nemission = 0\n", &sp).unwrap();
    close(scene.meshes[0].albedo_at(0, bary(0.2, 0.6)), [0.25; 3], "albedo override");
    close(scene.meshes[0].emission_at(0, bary(0.2, 0.6)), [0.0; 3], "emission override");
    assert!(Path::new(&dir.path().join("tri.glb")).exists());
}

/// `glb` with its image's source (the embedded buffer view) replaced by `source`.
fn with_image_source(glb: &[u8], source: &str) -> Vec<u8> {
    let embedded = r#"{"bufferView":3,"mimeType":"image/png"}"#;
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let json = std::str::from_utf8(&glb[20..20 + json_len]).unwrap();
    assert!(json.contains(embedded));
    let mut json = json.replace(embedded, source).into_bytes();
    json.resize(json.len().next_multiple_of(4), b' ');
    let bin = &glb[20 + json_len..]; // the BIN chunk with its header
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + json.len() + bin.len()) as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&json);
    out.extend(bin);
    out
}

/// An image given as a base64 data URI reads as the same texels as the
/// embedded one; a broken data URI is one clear error.
#[test]
fn data_uri_images_read_like_embedded_ones() {
    use base64::Engine as _;
    let dir = tempfile::tempdir().unwrap();
    let sp = dir.path().join("scene.toml");
    let uri =
        format!(r#"{{"uri":"data:image/png;base64,{}"}}"#, base64::engine::general_purpose::STANDARD.encode(png()));
    std::fs::write(dir.path().join("tri.glb"), glb()).unwrap();
    std::fs::write(dir.path().join("uri.glb"), with_image_source(&glb(), &uri)).unwrap();
    let a = Scene::parse("[[mesh]]\nfile = \"tri.glb\"\n", &sp).unwrap();
    let b = Scene::parse("[[mesh]]\nfile = \"uri.glb\"\n", &sp).unwrap();
    for (u, v) in [(0.2, 0.6), (0.6, 0.2), (0.2, 0.2)] {
        let bary = [1.0 - u - v, v, u];
        assert_eq!(a.meshes[0].albedo_at(0, bary), b.meshes[0].albedo_at(0, bary));
        assert_eq!(a.meshes[0].emission_at(0, bary), b.meshes[0].emission_at(0, bary));
    }
    let broken = with_image_source(&glb(), r#"{"uri":"data:image/png;base64,!!!!"}"#);
    std::fs::write(dir.path().join("bad.glb"), broken).unwrap();
    let err = Scene::parse("[[mesh]]\nfile = \"bad.glb\"\n", &sp).unwrap_err().to_string();
    assert!(err.contains("bad.glb") && err.contains("base64"), "{err}");
}
