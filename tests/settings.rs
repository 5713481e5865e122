//! The one settings shape: the `[render]` table read straight into `RenderSettings` (defaults
//! for the keys left out), and a `SettingsOverride` applied over it, all or nothing.

mod common;

use glam::DVec3;
use lancer::scene::Crop;
use lancer::{Error, RenderSettings, Scene, SettingsOverride};

#[test]
fn every_render_key_is_read_and_the_others_keep_their_defaults() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("tri.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let head = "[camera]\neye = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\nvfov = 60.0\n\n";
    let mesh = "\n[[mesh]]\nfile = \"tri.obj\"\n";
    let full = dir.path().join("full.toml");
    std::fs::write(
        &full,
        format!(
            "{head}[render]\nwidth = 33\nheight = 21\nmax_depth = 7\nspp = 4\nseed = 9\n\
background = [0.1, 0.2, 0.3]\nambient = [0.0, 0.5, 0.0]\nglossy_samples = 3\nglossy_depth = 2\n\
gi_samples = 2\ngi_depth = 3\nphysical = true\nao_samples = 5\nao_distance = 0.25\n\
light_samples = 6\ncrop = [1, 2, 10, 11]\n{mesh}"
        ),
    )
    .unwrap();
    let s = Scene::load(&full).unwrap().settings;
    let expected = RenderSettings {
        width: 33,
        height: 21,
        max_depth: 7,
        spp: 4,
        seed: 9,
        background: glam::Vec3::new(0.1, 0.2, 0.3),
        ambient: glam::Vec3::new(0.0, 0.5, 0.0),
        glossy_samples: 3,
        glossy_depth: 2,
        gi_samples: 2,
        gi_depth: 3,
        physical: true,
        ao_samples: 5,
        ao_distance: 0.25,
        light_samples: 6,
        crop: Some(Crop {
            x: 1,
            y: 2,
            width: 10,
            height: 11,
        }),
    };
    assert_eq!(s, expected);
    let bare = dir.path().join("bare.toml");
    std::fs::write(&bare, format!("{head}[render]\nspp = 2\n{mesh}")).unwrap();
    let s = Scene::load(&bare).unwrap().settings;
    assert_eq!(
        s,
        RenderSettings {
            spp: 2,
            ..RenderSettings::default()
        }
    );
}

#[test]
fn an_override_replaces_only_what_it_names_and_a_bad_one_changes_nothing() {
    let mut scene = Scene::load(&common::repo("scenes/seed-room.toml")).unwrap();
    let (settings, camera) = (scene.settings, scene.camera);
    let window = Crop {
        x: 4,
        y: 5,
        width: 6,
        height: 7,
    };
    scene
        .apply(&SettingsOverride {
            width: Some(64),
            spp: Some(3),
            crop: Some(window),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(
        scene.settings,
        RenderSettings {
            width: 64,
            spp: 3,
            crop: Some(window),
            ..settings
        }
    );
    assert_eq!(scene.camera, camera);

    let applied = scene.settings;
    for bad in [
        SettingsOverride {
            height: Some(0),
            ..Default::default()
        },
        SettingsOverride {
            width: Some(80),
            eye: Some(DVec3::new(1.0, 1.0, 1.0)),
            look_at: Some(DVec3::new(1.0, 1.0, 1.0)),
            ..Default::default()
        },
    ] {
        let err = scene.apply(&bad).unwrap_err();
        assert!(matches!(err, Error::Setting { .. }), "{err}");
        assert_eq!(scene.settings, applied, "{err}");
        assert_eq!(scene.camera, camera, "{err}");
    }
}
