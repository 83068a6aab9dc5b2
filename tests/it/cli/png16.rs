//! `--png16`: 16 bits per channel, each the straight colour over the background rounded to
//! 1/65535 (checked against the float `--raw` of the same render); without it, 8 bits.

use crate::common;

use common::bin::{repo, run_text, Scratch};
use common::images::npy_f32;

#[test]
fn png16_holds_the_float_image_to_one_part_in_65535() {
    let dir = Scratch::new("png16");
    let mesh = repo("meshes/torus_8k.vtu");
    let scene = repo("meshes/torus_8k.scene.json");
    let (code, _, err) = run_text(&[
        "render",
        &mesh,
        "--scene",
        &scene,
        "-o",
        &dir.arg("a.png"),
        "--raw",
        &dir.arg("a.npy"),
        "--png16",
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    let img = image::open(dir.path("a.png")).unwrap();
    assert_eq!(img.color(), image::ColorType::Rgba16);
    let px = img.to_rgba16();
    let raw = npy_f32(&std::fs::read(dir.path("a.npy")).unwrap());
    assert_eq!(raw.len(), (px.width() * px.height() * 4) as usize);
    // The scene's background is opaque black: straight = premultiplied + (1 − a)·bg.
    let mut worst = 0.0f64;
    for (k, p) in px.pixels().enumerate() {
        for c in 0..4 {
            let want = if c == 3 { 1.0 } else { raw[4 * k + c] as f64 }.clamp(0.0, 1.0);
            worst = worst.max((p.0[c] as f64 / 65535.0 - want).abs());
        }
    }
    assert!(worst <= 0.5 / 65535.0 + 1e-9, "largest difference {worst}");
    let (code, _, err) = run_text(&[
        "render",
        &mesh,
        "--scene",
        &scene,
        "-o",
        &dir.arg("b.png"),
        "-q",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        image::open(dir.path("b.png")).unwrap().color(),
        image::ColorType::Rgba8
    );
}
