//! Photographs change how a household scene looks, never what is in it.

use graspline_sim::Simulator;
use graspline_sim::photo::{Photo, PhotoLibrary};
use graspline_sim::scenario::{RandomOptions, RandomScenes};
use graspline_sim::surface::Pattern;

/// A 4x4 photograph of one colour no procedural pattern draws.
fn library() -> PhotoLibrary {
    let rgb = [3u8, 250, 7].repeat(16);
    PhotoLibrary::from_photos(vec![Photo::from_rgb("green".into(), 4, 4, rgb)])
}

fn options(photos: Option<PhotoLibrary>) -> RandomOptions {
    RandomOptions {
        seed: 5,
        // Procedural drills only: the test needs no mesh files.
        drills: vec![
            graspline_sim::drill::DrillSpec::A,
            graspline_sim::drill::DrillSpec::B,
        ],
        mesh_drills_dir: None,
        photos,
        ..RandomOptions::household()
    }
}

#[test]
fn photos_keep_the_geometry_and_ground_truth_and_show_in_the_image() {
    let plain = RandomScenes::new(options(None)).unwrap();
    let photo = RandomScenes::new(options(Some(library()))).unwrap();
    let k = RandomOptions::household().intrinsics;
    let (mut sim_a, mut sim_b) = (Simulator::new(k), Simulator::new(k));
    let (mut painted, mut visible) = (0, 0);
    for i in 0..12 {
        let (a, b) = (plain.scene(i).unwrap(), photo.scene(i).unwrap());
        assert_eq!(a.camera, b.camera, "scene {i}");
        assert_eq!(
            a.drill.as_ref().map(|d| d.world_from_drill),
            b.drill.as_ref().map(|d| d.world_from_drill)
        );
        assert_eq!(a.distractors.len(), b.distractors.len());
        let (fa, fb) = (sim_a.render(&a), sim_b.render(&b));
        let (mut ta, mut tb) = (fa.truth.clone(), fb.truth.clone());
        let used = tb
            .params
            .remove("photos")
            .expect("photos listed in the ground truth");
        ta.params.remove("photos");
        assert_eq!(ta, tb, "scene {i}: ground truth other than the photo list");
        let look = b.look.expect("household scenes have the rich look");
        let any = [look.walls, look.floor, look.table]
            .iter()
            .any(|p| matches!(p, Pattern::Photo { .. }));
        if any {
            assert!(
                !used.as_array().unwrap().is_empty(),
                "scene {i}: photo not listed"
            );
        }
        if any {
            painted += 1;
            // Some pixel now has the photograph's green (within the camera's faults).
            let green = fb
                .image
                .rgb
                .chunks_exact(3)
                .filter(|c| c[1] > 150 && c[0] < 90 && c[2] < 90)
                .count();
            let green_before = fa
                .image
                .rgb
                .chunks_exact(3)
                .filter(|c| c[1] > 150 && c[0] < 90 && c[2] < 90)
                .count();
            // (A photo on a table that the scene lacks, or on a floor the camera does not see,
            // shows nowhere.)
            if green > green_before + 1000 {
                visible += 1;
            }
        }
    }
    assert!(
        painted >= 8,
        "only {painted} of 12 scenes had a photo surface"
    );
    assert!(
        visible >= 6,
        "a photo showed in only {visible} of 12 scenes"
    );
}
