//! Bad layout and crutch-tip files give one-line errors naming the file and the item.

use gaitlab_contact::layout::{CrutchTipSpec, FootGeometry, FootLayout};

const FILE: &str = "my_layout.toml";

/// A valid two-group layout; `edit` replaces one snippet to break it.
const GOOD: &str = r#"
name = "my_layout"
description = "test"

[defaults]
stiffness_n_per_m = { initial = 5.0e4, lower = 1.0e1, upper = 1.0e6 }
damping_s_per_m = { initial = 1.0, lower = 0.0, upper = 10.0 }
friction_coefficient = { initial = 0.8, lower = 0.05, upper = 2.0 }
resting_length_m = { initial = 0.0, lower = 0.0, upper = 0.0 }

[[group]]
id = 1
segment = "hindfoot"

[[group]]
id = 2
segment = "forefoot"

[[unit]]
group = 1
position_m = [0.0, -0.02, 0.0]

[[unit]]
group = 2
position_m = [0.03, -0.02, 0.0]
"#;

fn parse(text: &str) -> Result<FootLayout, String> {
    FootLayout::from_toml_str(text, FILE, &FootGeometry::builtin()).map_err(|e| e.to_string())
}

fn edited(from: &str, to: &str) -> String {
    assert!(GOOD.contains(from), "snippet {from} not in the base file");
    GOOD.replacen(from, to, 1)
}

fn assert_one_line(msg: &str, expected: &str) {
    assert_eq!(msg, expected);
    assert!(!msg.contains('\n'), "{msg}");
}

#[test]
fn layout_base_file_is_valid() {
    let l = parse(GOOD).unwrap();
    assert_eq!((l.groups.len(), l.n_units()), (2, 2));
}

#[test]
fn layout_unknown_name_lists_the_known_ones() {
    let e = FootLayout::builtin("foot12").unwrap_err().to_string();
    assert_one_line(
        &e,
        "unknown foot-contact layout 'foot12' (known: foot16_6groups, foot10_4groups)",
    );
}

#[test]
fn layout_unit_outside_its_foot() {
    // 2 cm toes unit placed 9 cm in front of the MTP: beyond the toe tip
    let e = parse(&edited("[0.03, -0.02, 0.0]", "[0.09, -0.02, 0.0]")).unwrap_err();
    assert_one_line(
        &e,
        "my_layout.toml: unit 2: position [0.09, -0.02, 0.0] m is outside the forefoot (toes) bounding box \
         [-0.01, -0.03, -0.06]…[0.07, 0.0, 0.06] m",
    );
    // a heel unit 5 cm above the sole
    let e = parse(&edited("[0.0, -0.02, 0.0]", "[0.0, 0.03, 0.0]")).unwrap_err();
    assert!(
        e.starts_with("my_layout.toml: unit 1: position [0.0, 0.03, 0.0] m is outside the hindfoot (calcn)"),
        "{e}"
    );
}

#[test]
fn layout_group_without_units() {
    let text = format!("{GOOD}\n[[group]]\nid = 7\nsegment = \"hindfoot\"\n");
    assert_one_line(&parse(&text).unwrap_err(), "my_layout.toml: group 7: has no units");
}

#[test]
fn layout_unit_in_unknown_group() {
    let e = parse(&edited("group = 2", "group = 3")).unwrap_err();
    assert_one_line(&e, "my_layout.toml: unit 2: unknown group 3 (groups: 1, 2)");
}

#[test]
fn layout_inverted_bounds_in_a_group_override_and_in_the_defaults() {
    let e = parse(&edited(
        "id = 2\nsegment = \"forefoot\"",
        "id = 2\nsegment = \"forefoot\"\nfriction_coefficient = { initial = 0.8, lower = 1.5, upper = 0.5 }",
    ))
    .unwrap_err();
    assert_one_line(
        &e,
        "my_layout.toml: group 2: friction_coefficient bounds inverted (lower 1.5 > upper 0.5)",
    );
    // a default applies to every group: the first one reports it
    let e = parse(&edited("lower = 1.0e1, upper = 1.0e6", "lower = 1.0e6, upper = 1.0e1")).unwrap_err();
    assert_one_line(
        &e,
        "my_layout.toml: group 1: stiffness_n_per_m bounds inverted (lower 1000000 > upper 10)",
    );
}

#[test]
fn layout_initial_outside_bounds_and_negative_stiffness() {
    let e = parse(&edited("initial = 1.0, lower = 0.0", "initial = 11.0, lower = 0.0")).unwrap_err();
    assert_one_line(
        &e,
        "my_layout.toml: group 1: damping_s_per_m initial 11 outside [0, 10]",
    );
    let e = parse(&edited(
        "initial = 5.0e4, lower = 1.0e1",
        "initial = 5.0e4, lower = -1.0",
    ))
    .unwrap_err();
    assert_one_line(
        &e,
        "my_layout.toml: group 1: stiffness_n_per_m lower bound -1 must be ≥ 0",
    );
}

#[test]
fn layout_duplicate_group_and_missing_default() {
    let e = parse(&edited("id = 2", "id = 1")).unwrap_err();
    assert_one_line(&e, "my_layout.toml: group 1: defined twice");
    let e = parse(&edited(
        "damping_s_per_m = { initial = 1.0, lower = 0.0, upper = 10.0 }\n",
        "",
    ))
    .unwrap_err();
    assert_one_line(&e, "my_layout.toml: defaults: missing damping_s_per_m");
}

#[test]
fn layout_toml_errors_are_one_line_with_the_line_number() {
    let e = parse(&edited("segment = \"forefoot\"", "segment = \"midfoot\"")).unwrap_err();
    assert!(e.starts_with("my_layout.toml: line 17: "), "{e}");
    assert!(e.contains("midfoot") && !e.contains('\n'), "{e}");
    let e = parse(&edited("id = 1", "id = 1\ncolour = \"red\"")).unwrap_err();
    assert!(
        e.starts_with("my_layout.toml: line 13: ") && e.contains("colour"),
        "{e}"
    );
}

#[test]
fn layout_file_name_must_match_the_name() {
    let dir = std::env::temp_dir().join(format!("gaitlab-contact-layout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("other.toml");
    std::fs::write(&path, GOOD).unwrap();
    let e = FootLayout::from_file(&path, &FootGeometry::builtin())
        .unwrap_err()
        .to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_one_line(
        &e,
        &format!("{}: name 'my_layout' is not the file name 'other'", path.display()),
    );
}

#[test]
fn layout_crutch_tip_bad_bounds() {
    let good = include_str!("../../../data/contact/crutch_tip.toml");
    let bad = good.replace(
        "radius_m = { initial = 0.02, lower = 0.005, upper = 0.05 }",
        "radius_m = { initial = 0.02, lower = 0.05, upper = 0.005 }",
    );
    assert_ne!(bad, good);
    let e = CrutchTipSpec::from_toml_str(&bad, "crutch.toml")
        .unwrap_err()
        .to_string();
    assert_one_line(
        &e,
        "crutch.toml: crutch tip: radius_m bounds inverted (lower 0.05 > upper 0.005)",
    );
    let bad = good.replace("lower = 1.0e4, upper = 1.0e8", "lower = 0.0, upper = 1.0e8");
    let e = CrutchTipSpec::from_toml_str(&bad, "crutch.toml")
        .unwrap_err()
        .to_string();
    assert_one_line(
        &e,
        "crutch.toml: crutch tip: stiffness_n_per_m1p5 lower bound 0 must be > 0",
    );
}
