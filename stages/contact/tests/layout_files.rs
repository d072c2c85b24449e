//! The shipped layouts and the crutch-tip file load, have the thesis' unit and group counts,
//! and their positions mirror and scale.

use gaitlab_contact::layout::{CrutchTipSpec, FootGeometry, FootLayout, FootScales, Side};
use gaitlab_contact::spring_damper::Segment;
use nalgebra::Vector3;

/// Units per group, and each group's segment.
fn census(l: &FootLayout) -> (Vec<usize>, Vec<Segment>) {
    let counts = (0..l.groups.len())
        .map(|g| l.units.iter().filter(|u| u.group == g).count())
        .collect();
    (counts, l.groups.iter().map(|g| g.segment).collect())
}

#[test]
fn layout_foot16_has_16_units_in_6_groups_group_6_on_the_toes() {
    let l = FootLayout::builtin("foot16_6groups").unwrap();
    assert_eq!(l.n_units(), 16);
    let (counts, segments) = census(&l);
    assert_eq!(counts, vec![3, 2, 2, 3, 3, 3]);
    let mut expected = vec![Segment::Hindfoot; 5];
    expected.push(Segment::Forefoot);
    assert_eq!(segments, expected);
    assert_eq!(
        l.groups.iter().map(|g| g.id).collect::<Vec<_>>(),
        vec![1, 2, 3, 4, 5, 6]
    );
    // groups formed by AP position: hindfoot groups' x strictly increasing
    let x: Vec<f64> = (0..5)
        .map(|g| l.units.iter().find(|u| u.group == g).unwrap().position_m.x)
        .collect();
    assert!(x.windows(2).all(|w| w[0] < w[1]), "{x:?}");
    // Ch.3/4: y0 fixed at 0; K starts at 5e4 N/m
    for g in &l.groups {
        assert_eq!((g.resting_length_m.lower, g.resting_length_m.upper), (0.0, 0.0));
        assert_eq!(g.stiffness_n_per_m.initial, 5e4);
    }
    let p = l.initial_unit_params();
    assert_eq!(p.len(), 16);
    assert_eq!(p[15].friction_coefficient, 0.8);
}

#[test]
fn layout_foot10_has_10_units_in_4_groups_with_calibrated_y0() {
    let l = FootLayout::builtin("foot10_4groups").unwrap();
    assert_eq!(l.n_units(), 10);
    let (counts, segments) = census(&l);
    assert_eq!(counts, vec![2, 2, 3, 3]);
    assert_eq!(segments[..3], [Segment::Hindfoot; 3]);
    assert_eq!(segments[3], Segment::Forefoot);
    assert!(l
        .groups
        .iter()
        .all(|g| g.resting_length_m.lower < g.resting_length_m.upper));
}

#[test]
fn layout_positions_scale_per_axis_and_mirror_z_on_the_left() {
    let l = FootLayout::builtin("foot16_6groups").unwrap();
    // unit 3: group 1, calcn (0, −0.02, 0.018); unit 16: toes (0.035, −0.02, 0.02)
    assert_eq!(l.units[2].position_m, Vector3::new(0.0, -0.02, 0.018));
    let scales = FootScales {
        hindfoot: [1.1, 0.9, 1.2],
        forefoot: [1.05, 1.0, 0.8],
    };
    let r = l.unit_position_m(2, Side::Right, &scales);
    assert!((r - Vector3::new(0.0, -0.018, 0.0216)).norm() < 1e-15, "{r}");
    let left = l.unit_position_m(2, Side::Left, &scales);
    assert!((left - Vector3::new(0.0, -0.018, -0.0216)).norm() < 1e-15, "{left}");
    let toe = l.unit_positions_m(Side::Right, &scales)[15];
    assert!((toe - Vector3::new(0.03675, -0.02, 0.016)).norm() < 1e-15, "{toe}");
    // unit scales leave positions unchanged
    assert_eq!(
        l.unit_position_m(15, Side::Right, &FootScales::default()),
        l.units[15].position_m
    );
}

#[test]
fn layout_units_lie_inside_the_builtin_feet_and_on_the_sole() {
    let g = FootGeometry::builtin();
    for name in FootLayout::builtin_names() {
        let l = FootLayout::builtin(name).unwrap();
        for u in &l.units {
            assert!(g.of(u.segment).contains(&u.position_m), "{name}: {u:?}");
            assert_eq!(u.position_m.y, -0.02, "{name}: {u:?} not on the sole");
        }
    }
}

#[test]
fn layout_crutch_tip_file_loads() {
    let c = CrutchTipSpec::builtin().unwrap();
    let p = c.initial_params();
    assert_eq!(p.radius_m, 0.02);
    assert_eq!(p.stiffness_n_per_m1p5, 1e6);
    assert_eq!(p.damping_n_s_per_m2p5, 4.5e5);
    assert_eq!(p.friction_coefficient, 0.8);
    assert!(c.stiffness_n_per_m1p5.lower > 0.0);
}
