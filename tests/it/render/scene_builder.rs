//! Scenes made in memory (`SceneBuilder`) are the scenes a file describes: the same values
//! give the same scene and the same image, and the same mistakes give the same JSON paths.

use glam::DVec3;
use tetcast::camera::{Camera, Projection};
use tetcast::integrate::iso::IsoSurface;
use tetcast::integrate::shading::Shading;
use tetcast::integrate::Compositing;
use tetcast::render::{render, RenderOptions};
use tetcast::scene::{Integrator, Mode, Order, Scene};
use tetcast::transfer::{OpacityModel, TransferFunction};
use tetcast::Mesh;

const JSON: &str = r#"{"image":{"width":24,"height":20},
 "camera":{"projection":"perspective","eye":[2.916,-2.43,1.944],"target":[0,0,0],"up":[0,0,1],"fov_y_deg":30},
 "field":"f","transfer_function":{"points":[[0,0.1,0.2,0.9,0.0],[0.6,0.9,0.2,0.1,0.4],[1.2,1,1,0,0.9]],"unit_distance":0.3},
 "background":[0.1,0.2,0.3,1], "early_termination":0.99, "isosurfaces":[{"value":0.5,"color":[1,0,0],"opacity":0.4}],
 "shading":{"gradient":"smooth"}}"#;

fn camera() -> Camera {
    Camera::new(
        DVec3::new(2.916, -2.43, 1.944),
        DVec3::ZERO,
        DVec3::Z,
        Projection::Perspective { fov_y_deg: 30.0 },
        24,
        20,
    )
    .unwrap()
}

fn tf() -> TransferFunction {
    TransferFunction::from_points(
        &[
            [0.0, 0.1, 0.2, 0.9, 0.0],
            [0.6, 0.9, 0.2, 0.1, 0.4],
            [1.2, 1.0, 1.0, 0.0, 0.9],
        ],
        0.3,
        OpacityModel::Slab,
        "transfer_function",
    )
    .unwrap()
}

#[test]
fn a_built_scene_renders_like_the_same_scene_file() {
    let shading = Shading {
        smooth: true,
        ..Shading::default()
    };
    let built = Scene::builder(camera(), "f", tf())
        .background([0.1, 0.2, 0.3, 1.0])
        .early_termination(0.99)
        .isosurfaces(vec![IsoSurface {
            value: 0.5,
            color: [1.0, 0.0, 0.0],
            opacity: 0.4,
            color_by: None,
        }])
        .shading(Some(shading))
        .build()
        .unwrap();
    let file = Scene::from_json_str(JSON).unwrap();
    assert_eq!(built.compositing(), file.compositing());
    assert_eq!(built.background, file.background);
    let raw = tetcast::io::read_mesh("meshes/sphere_5k.vtu".as_ref()).unwrap();
    let mesh = Mesh::from_raw(raw).unwrap();
    let a = render(&mesh, &built, &RenderOptions::default()).unwrap();
    let b = render(&mesh, &file, &RenderOptions::default()).unwrap();
    assert_eq!(a.image, b.image);
    assert!(a.image.pixels.iter().any(|p| p[3] > 0.1));
}

#[test]
fn compositing_follows_the_scene() {
    let b = || Scene::builder(camera(), "f", tf());
    assert_eq!(
        b().build().unwrap().compositing(),
        Compositing::Dvr {
            early_termination: 0.999
        }
    );
    assert_eq!(
        b().order(Order::BackToFront).build().unwrap().compositing(),
        Compositing::DvrBackToFront
    );
    let r = b()
        .integrator(Integrator::Riemann { step: 0.01 })
        .build()
        .unwrap();
    assert_eq!(
        r.compositing(),
        Compositing::DvrRiemann {
            step: 0.01,
            early_termination: 0.999
        }
    );
    assert_eq!(r.step, Some(0.01));
    for (m, c) in [
        (Mode::Mip, Compositing::Mip),
        (Mode::Average, Compositing::Average),
        (Mode::Xray, Compositing::Xray),
    ] {
        let s = b().mode(m).build().unwrap();
        assert_eq!(s.compositing(), c);
        assert!(!c.skips_transparent() && c.has_values());
    }
    assert!(Compositing::Dvr {
        early_termination: 1.0
    }
    .skips_transparent());
}

#[test]
fn a_built_scene_is_checked_with_the_file_s_paths() {
    let b = || Scene::builder(camera(), "f", tf());
    let iso = IsoSurface {
        value: 0.5,
        color: [1.0, 0.0, 0.0],
        opacity: 1.0,
        color_by: None,
    };
    let cases: Vec<(tetcast::Result<Scene>, &str)> = vec![
        (b().mode(Mode::Iso).build(), "at isovalue"),
        (
            b().mode(Mode::Mip).isosurfaces(vec![iso.clone()]).build(),
            "at isosurfaces",
        ),
        (
            b().mode(Mode::Xray)
                .shading(Some(Shading::default()))
                .build(),
            "at shading",
        ),
        (
            b().order(Order::BackToFront)
                .isosurfaces(vec![iso.clone()])
                .build(),
            "at order",
        ),
        (
            b().background([0.0, 0.0, 2.0, 1.0]).build(),
            "at background[2]",
        ),
        (b().early_termination(0.0).build(), "at early_termination"),
        (b().depth_threshold(1.0).build(), "at depth_threshold"),
        (b().step(Some(-1.0)).build(), "at step"),
        (
            b().integrator(Integrator::Riemann { step: f64::NAN })
                .build(),
            "at step",
        ),
        (
            b().isosurfaces(vec![IsoSurface {
                opacity: 1.5,
                ..iso.clone()
            }])
            .build(),
            "at isosurfaces[0].opacity",
        ),
        (
            b().isosurfaces(vec![iso.clone(); 17]).build(),
            "at isosurfaces",
        ),
        (
            b().shading(Some(Shading {
                diffuse: -1.0,
                ..Shading::default()
            }))
            .build(),
            "at shading.diffuse",
        ),
    ];
    for (r, want) in cases {
        let e = r.unwrap_err().to_string();
        assert!(e.contains(want), "expected {want:?} in: {e}");
    }
}
