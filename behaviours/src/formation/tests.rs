use swarmsim_core::prelude::*;

use super::{Formation, shapes_of};

#[test]
fn text_gives_one_shape_per_letter_with_one_target_per_robot() {
    let params = Formation {
        text: Some("GRITS".into()),
        height: 9.0,
        centre: [12.0, 8.0],
        ..Default::default()
    };
    let shapes = shapes_of(&params, 60);
    let names: Vec<&str> = shapes.iter().map(|s| s.0.as_str()).collect();
    assert_eq!(names, ["G", "R", "I", "T", "S"]);
    for (_, points) in &shapes {
        assert_eq!(points.len(), 60);
        let centre = points.iter().copied().sum::<DVec2>() / 60.0;
        assert!((centre - DVec2::new(12.0, 8.0)).length() < 3.0);
    }
}

#[test]
fn validation_needs_exactly_one_shape_source() {
    assert!(Formation::default().validate().is_err());
    let both = Formation {
        text: Some("A".into()),
        points: Some(vec![[0.0, 0.0]]),
        ..Default::default()
    };
    assert!(both.validate().is_err());
    let bad_char = Formation {
        text: Some("A?".into()),
        ..Default::default()
    };
    assert!(bad_char.validate().unwrap_err().message.contains('?'));
}
