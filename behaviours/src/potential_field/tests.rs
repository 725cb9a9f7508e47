use super::*;

#[test]
fn force_is_constant_attraction_plus_inverse_square_repulsion() {
    let params = PotentialField {
        k_a: 2.0,
        k_r: 0.5,
        influence: 1.0,
        ..PotentialField::default()
    };
    // Goal ahead, one obstacle 0.5 m behind: attraction 2 + repulsion 0.5 / 0.25 = 2, both +x.
    let f = field_force(&params, DVec2::ZERO, DVec2::new(5.0, 0.0), &[DVec2::new(-0.5, 0.0)]);
    assert!((f - DVec2::new(4.0, 0.0)).length() < 1e-12);
    // Outside the influence radius an obstacle does nothing.
    let f = field_force(&params, DVec2::ZERO, DVec2::new(0.0, 3.0), &[DVec2::new(1.5, 0.0)]);
    assert!((f - DVec2::new(0.0, 2.0)).length() < 1e-12);
}
