//! Built-in generic full-body model `builtin:fullbody` (37 DOF, Rajagopal topology and
//! coordinate names, OpenSim axes: x anterior, y up, z right).
//!
//! ## Anthropometry
//! Generic adult male, **75 kg, 1.70 m** (as METHODS §2.1/Rajagopal's generic model).
//! Segment masses, centre-of-mass positions and radii of gyration are from
//! de Leva P. (1996) "Adjustments to Zatsiorsky–Seluyanov's segment inertia parameters",
//! *J. Biomech.* 29(9):1223–1230, Table 4 (males). Segment lengths are de Leva's mean lengths
//! (stature 1.741 m) scaled by 1.70/1.741. Mapping to bodies:
//!
//! | body | de Leva segment(s) | mass % |
//! |---|---|---|
//! | pelvis | lower part of trunk (OMPH–MIDH) | 11.17 |
//! | torso | middle + upper trunk + head (head fused, METHODS §2.1) | 16.33 + 15.96 + 6.94 |
//! | femur | thigh (HJC–KJC) | 14.16 |
//! | tibia | shank (KJC–LMAL) | 4.33 |
//! | talus / calcn / toes | foot (HEEL–TTIP), split 10 / 70 / 20 % | 1.37 |
//! | humerus | upper arm (SJC–EJC) | 2.71 |
//! | ulna / radius | forearm (EJC–WJC), split 50 / 50 % | 1.62 |
//! | hand | hand (WJC–DAC3, fingers included) | 0.61 |
//!
//! Radii of gyration (% of segment length) about the sagittal (x, antero-posterior),
//! transverse (z, medio-lateral) and longitudinal (y) axes give the principal inertias
//! `I = m (r L)^2`; the torso inertia is the parallel-axis composite of its three parts; split
//! segments (foot, forearm) get the inertia of the whole segment times their mass fraction.
//! Joint-centre layout follows the Rajagopal (2016) generic model in shape (rounded values,
//! simplified single-axis ankle/MTP about z, subtalar axis as Rajagopal's).
//!
//! ## Marker set (modified Cleveland Clinic protocol)
//! Pelvis RASI/LASI/RPSI/LPSI; trunk C7, T10, CLAV, STRN; shoulders RSHO/LSHO; thigh wands
//! RTHI/LTHI; knees lateral/medial RKNE/RKNM/LKNE/LKNM; shank RTIB/LTIB; ankles lateral/medial
//! RANK/RMED/LANK/LMED; heel RHEE/LHEE; forefoot RMT5/LMT5 and toe RTOE/LTOE; upper arm
//! RUPA/LUPA; elbows RELB/RELM/LELB/LELM; forearm RFRA/LFRA; wrists RWRA/RWRB/LWRA/LWRB
//! (radial/ulnar styloid); hand RFIN/LFIN. Medial knee/ankle/elbow markers are the
//! Cleveland-Clinic static-trial additions, kept here for joint-centre definition.

use crate::model::*;
use crate::spatial::parallel_axis;
use nalgebra::{Matrix3, Vector3};

const MASS: f64 = 75.0;
const S: f64 = 1.70 / 1.741;
const DEG: f64 = std::f64::consts::PI / 180.0;

/// de Leva 1996 male row: (length mm at 1.741 m, mass %, CM % from proximal, r_sag, r_trans, r_long %).
struct Seg {
    len_mm: f64,
    mass_pct: f64,
    cm_pct: f64,
    r: [f64; 3],
}
const HEAD: Seg = Seg {
    len_mm: 203.3,
    mass_pct: 6.94,
    cm_pct: 59.76,
    r: [36.2, 37.6, 31.2],
};
const UPT: Seg = Seg {
    len_mm: 170.7,
    mass_pct: 15.96,
    cm_pct: 29.99,
    r: [71.6, 45.4, 65.9],
};
const MPT: Seg = Seg {
    len_mm: 215.5,
    mass_pct: 16.33,
    cm_pct: 45.02,
    r: [48.2, 38.3, 46.8],
};
const LPT: Seg = Seg {
    len_mm: 145.7,
    mass_pct: 11.17,
    cm_pct: 61.15,
    r: [61.5, 55.1, 58.7],
};
const UARM: Seg = Seg {
    len_mm: 281.7,
    mass_pct: 2.71,
    cm_pct: 57.72,
    r: [28.5, 26.9, 15.8],
};
const FARM: Seg = Seg {
    len_mm: 268.9,
    mass_pct: 1.62,
    cm_pct: 45.74,
    r: [27.6, 26.5, 12.1],
};
const HAND: Seg = Seg {
    len_mm: 86.2,
    mass_pct: 0.61,
    cm_pct: 79.00,
    r: [62.8, 51.3, 40.1],
};
const THIGH: Seg = Seg {
    len_mm: 422.2,
    mass_pct: 14.16,
    cm_pct: 40.95,
    r: [32.9, 32.9, 14.9],
};
const SHANK: Seg = Seg {
    len_mm: 434.0,
    mass_pct: 4.33,
    cm_pct: 44.59,
    r: [25.5, 24.9, 10.3],
};
const FOOT: Seg = Seg {
    len_mm: 258.1,
    mass_pct: 1.37,
    cm_pct: 44.15,
    r: [25.7, 24.5, 12.4],
};

impl Seg {
    fn len(&self) -> f64 {
        self.len_mm * 1e-3 * S
    }
    fn mass(&self) -> f64 {
        self.mass_pct * 0.01 * MASS
    }
    /// Principal inertia (body axes: x AP = sagittal, y longitudinal, z ML = transverse).
    fn inertia(&self, frac: f64) -> Matrix3<f64> {
        let l = self.len();
        let m = self.mass() * frac;
        let k = |r: f64| m * (r * 0.01 * l).powi(2);
        Matrix3::from_diagonal(&Vector3::new(k(self.r[0]), k(self.r[2]), k(self.r[1])))
    }
}

/// Axial-vector mirror (right → left) of a rotation axis: (x, y, z) → (−x, −y, z).
fn mirror_axis(a: [f64; 3]) -> [f64; 3] {
    [-a[0], -a[1], a[2]]
}
/// Polar-vector mirror of a point: (x, y, z) → (x, y, −z).
fn mirror_pt(p: [f64; 3]) -> [f64; 3] {
    [p[0], p[1], -p[2]]
}

fn body(name: &str, mass: f64, com: [f64; 3], inertia: Matrix3<f64>) -> BodyDef {
    BodyDef {
        name: name.into(),
        mass,
        com: Vector3::from(com),
        inertia,
    }
}

fn marker(name: &str, body: &str, p: [f64; 3]) -> MarkerDef {
    MarkerDef {
        name: name.into(),
        body: body.into(),
        offset: Vector3::from(p),
        fixed: false,
    }
}

fn rot3(
    name: &str,
    parent: &str,
    child: &str,
    at: [f64; 3],
    axes: [[f64; 3]; 3],
    coords: [CoordinateDef; 3],
) -> JointDef {
    let [c0, c1, c2] = coords;
    JointDef::custom(
        name,
        parent,
        child,
        OffsetFrame::at(&format!("{parent}_offset"), at),
        OffsetFrame::identity(&format!("{child}_offset")),
        [(axes[0], Some(c0)), (axes[1], Some(c1)), (axes[2], Some(c2))],
        [([1., 0., 0.], None), ([0., 1., 0.], None), ([0., 0., 1.], None)],
    )
}

fn hinge(name: &str, parent: &str, child: &str, at: [f64; 3], axis: [f64; 3], c: CoordinateDef) -> JointDef {
    JointDef::custom(
        name,
        parent,
        child,
        OffsetFrame::at(&format!("{parent}_offset"), at),
        OffsetFrame::identity(&format!("{child}_offset")),
        [(axis, Some(c)), (perp(axis), None), (axis_cross(axis), None)],
        [([1., 0., 0.], None), ([0., 1., 0.], None), ([0., 0., 1.], None)],
    )
}

fn perp(a: [f64; 3]) -> [f64; 3] {
    let v = Vector3::from(a).normalize();
    let t = if v.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let p = (t - v * v.dot(&t)).normalize();
    [p.x, p.y, p.z]
}
fn axis_cross(a: [f64; 3]) -> [f64; 3] {
    let v = Vector3::from(a).normalize();
    let p = Vector3::from(perp(a));
    let c = v.cross(&p);
    [c.x, c.y, c.z]
}

fn rd(name: &str, lo: f64, hi: f64) -> CoordinateDef {
    CoordinateDef::rot(name, lo * DEG, hi * DEG)
}

/// Build the generic full-body description.
pub fn fullbody_def() -> ModelDef {
    let mut d = ModelDef::new("gaitlab_fullbody");
    d.notes
        .push("builtin:fullbody — 75 kg, 1.70 m generic male; de Leva (1996) inertial parameters".into());

    // ---------------- pelvis
    let hip_r = [-0.056, -0.078, 0.077];
    let mid_hip_y = hip_r[1];
    let omph_y = mid_hip_y + LPT.len();
    let pelvis_com = [-0.056, omph_y - LPT.cm_pct * 0.01 * LPT.len(), 0.0];
    d.bodies.push(body("pelvis", LPT.mass(), pelvis_com, LPT.inertia(1.0)));
    let mut tx = CoordinateDef::trans("pelvis_tx", -5.0, 5.0);
    let mut ty = CoordinateDef::trans("pelvis_ty", -1.0, 2.0);
    let tz = CoordinateDef::trans("pelvis_tz", -3.0, 3.0);
    tx.clamped = false;
    ty.default_value = 0.078 + THIGH.len() + SHANK.len() + 0.04 + 0.02;
    let mut ground_pelvis = JointDef::custom(
        "ground_pelvis",
        GROUND,
        "pelvis",
        OffsetFrame::identity("ground_offset"),
        OffsetFrame::identity("pelvis_offset"),
        [
            ([0., 0., 1.], Some(rd("pelvis_tilt", -90., 90.))),
            ([1., 0., 0.], Some(rd("pelvis_list", -90., 90.))),
            ([0., 1., 0.], Some(rd("pelvis_rotation", -90., 90.))),
        ],
        [
            ([1., 0., 0.], Some(tx)),
            ([0., 1., 0.], Some(ty)),
            ([0., 0., 1.], Some(tz)),
        ],
    );
    for c in ground_pelvis.coordinates.iter_mut() {
        c.clamped = false;
    }
    d.joints.push(ground_pelvis);

    // ---------------- torso (middle + upper trunk + head), origin at the lumbar joint (OMPH level)
    let lumbar = [-0.100, omph_y, 0.0];
    let (y_xyph, y_supr) = (MPT.len(), MPT.len() + UPT.len());
    let y_midg = y_supr + 0.06;
    let y_vert = y_midg + HEAD.len();
    let parts = [
        (MPT.mass(), y_xyph - MPT.cm_pct * 0.01 * MPT.len(), MPT.inertia(1.0)),
        (UPT.mass(), y_supr - UPT.cm_pct * 0.01 * UPT.len(), UPT.inertia(1.0)),
        (HEAD.mass(), y_vert - HEAD.cm_pct * 0.01 * HEAD.len(), HEAD.inertia(1.0)),
    ];
    let m_torso: f64 = parts.iter().map(|p| p.0).sum();
    let y_com = parts.iter().map(|p| p.0 * p.1).sum::<f64>() / m_torso;
    let mut i_torso = Matrix3::zeros();
    for (m, y, i) in &parts {
        i_torso += parallel_axis(i, *m, &Vector3::new(0.0, y - y_com, 0.0));
    }
    d.bodies.push(body("torso", m_torso, [0.03, y_com, 0.0], i_torso));
    d.joints.push(rot3(
        "back",
        "pelvis",
        "torso",
        lumbar,
        [[0., 0., 1.], [1., 0., 0.], [0., 1., 0.]],
        [
            rd("lumbar_extension", -90., 90.),
            rd("lumbar_bending", -90., 90.),
            rd("lumbar_rotation", -90., 90.),
        ],
    ));

    // ---------------- legs
    let foot_i = |f: f64| FOOT.inertia(f);
    for side in ["r", "l"] {
        let right = side == "r";
        let p = |v: [f64; 3]| if right { v } else { mirror_pt(v) };
        let a = |v: [f64; 3]| if right { v } else { mirror_axis(v) };
        let n = |s: &str| format!("{s}_{side}");
        let (femur, tibia, talus, calcn, toes) = (n("femur"), n("tibia"), n("talus"), n("calcn"), n("toes"));
        d.bodies.push(body(
            &femur,
            THIGH.mass(),
            [0.0, -THIGH.cm_pct * 0.01 * THIGH.len(), 0.0],
            THIGH.inertia(1.0),
        ));
        d.joints.push(rot3(
            &n("hip"),
            "pelvis",
            &femur,
            p(hip_r),
            [a([0., 0., 1.]), a([1., 0., 0.]), a([0., 1., 0.])],
            [
                rd(&n("hip_flexion"), -30., 120.),
                rd(&n("hip_adduction"), -50., 30.),
                rd(&n("hip_rotation"), -40., 40.),
            ],
        ));
        d.bodies.push(body(
            &tibia,
            SHANK.mass(),
            [0.0, -SHANK.cm_pct * 0.01 * SHANK.len(), 0.0],
            SHANK.inertia(1.0),
        ));
        d.joints.push(hinge(
            &n("knee"),
            &femur,
            &tibia,
            [0.0, -THIGH.len(), 0.0],
            [0., 0., -1.],
            rd(&n("knee_angle"), 0., 120.),
        ));
        d.bodies
            .push(body(&talus, FOOT.mass() * 0.1, [0.0, 0.0, 0.0], foot_i(0.1)));
        d.joints.push(hinge(
            &n("ankle"),
            &tibia,
            &talus,
            [0.0, -SHANK.len(), 0.0],
            [0., 0., 1.],
            rd(&n("ankle_angle"), -40., 30.),
        ));
        // calcn origin: subtalar centre, 4.5 cm behind and 4 cm below the ankle; sole 2 cm below it
        let heel_x = -0.01;
        let foot_cm_x = heel_x + FOOT.cm_pct * 0.01 * FOOT.len();
        d.bodies
            .push(body(&calcn, FOOT.mass() * 0.7, [foot_cm_x, 0.01, 0.0], foot_i(0.7)));
        d.joints.push(hinge(
            &n("subtalar"),
            &talus,
            &calcn,
            p([-0.045, -0.04, 0.0]),
            a([0.78718, 0.604747, -0.120949]),
            rd(&n("subtalar_angle"), -20., 20.),
        ));
        d.bodies
            .push(body(&toes, FOOT.mass() * 0.2, [0.03, -0.005, 0.0], foot_i(0.2)));
        d.joints.push(hinge(
            &n("mtp"),
            &calcn,
            &toes,
            [0.18, -0.002, 0.0],
            [0., 0., 1.],
            rd(&n("mtp_angle"), -30., 30.),
        ));

        // contact slots (heel and forefoot spheres)
        d.contacts.push(ContactDef {
            name: n("heel_sphere"),
            body: calcn.clone(),
            location: Vector3::from([0.02, 0.0, 0.0]),
            orientation: Vector3::zeros(),
            shape: ContactShape::Sphere { radius: 0.02 },
        });
        d.contacts.push(ContactDef {
            name: n("toe_sphere"),
            body: toes.clone(),
            location: Vector3::from([0.04, -0.008, 0.0]),
            orientation: Vector3::zeros(),
            shape: ContactShape::Sphere { radius: 0.012 },
        });

        let up = side.to_uppercase();
        let mk = |nm: &str, b: &str, v: [f64; 3]| marker(&format!("{up}{nm}"), b, p(v));
        d.markers.push(mk("ASI", "pelvis", [0.015, 0.0, 0.125]));
        d.markers.push(mk("PSI", "pelvis", [-0.155, 0.035, 0.045]));
        d.markers.push(mk("THI", &femur, [0.0, -0.22, 0.075]));
        d.markers.push(mk("KNE", &femur, [0.0, -THIGH.len() + 0.005, 0.05]));
        d.markers.push(mk("KNM", &femur, [0.0, -THIGH.len() + 0.005, -0.05]));
        d.markers.push(mk("TIB", &tibia, [0.0, -0.21, 0.06]));
        d.markers.push(mk("ANK", &tibia, [-0.005, -SHANK.len() + 0.01, 0.055]));
        d.markers.push(mk("MED", &tibia, [0.005, -SHANK.len() + 0.015, -0.04]));
        d.markers.push(mk("HEE", &calcn, [heel_x, 0.02, 0.0]));
        d.markers.push(mk("MT5", &calcn, [0.16, 0.0, 0.04]));
        d.markers.push(mk("TOE", &toes, [0.06, 0.01, -0.01]));
    }
    // trunk markers
    d.markers.push(marker("C7", "torso", [-0.08, y_supr + 0.05, 0.0]));
    d.markers.push(marker("T10", "torso", [-0.13, y_xyph, 0.0]));
    d.markers.push(marker("CLAV", "torso", [0.06, y_supr, 0.0]));
    d.markers.push(marker("STRN", "torso", [0.10, y_xyph, 0.0]));

    // ---------------- arms
    let shoulder = [0.0, y_supr + 0.02, 0.17];
    for side in ["r", "l"] {
        let right = side == "r";
        let p = |v: [f64; 3]| if right { v } else { mirror_pt(v) };
        let a = |v: [f64; 3]| if right { v } else { mirror_axis(v) };
        let n = |s: &str| format!("{s}_{side}");
        let (hum, uln, rad, hand) = (n("humerus"), n("ulna"), n("radius"), n("hand"));
        d.bodies.push(body(
            &hum,
            UARM.mass(),
            [0.0, -UARM.cm_pct * 0.01 * UARM.len(), 0.0],
            UARM.inertia(1.0),
        ));
        d.joints.push(rot3(
            &n("acromial"),
            "torso",
            &hum,
            p(shoulder),
            [a([0., 0., 1.]), a([1., 0., 0.]), a([0., 1., 0.])],
            [
                rd(&n("arm_flex"), -90., 150.),
                rd(&n("arm_add"), -120., 90.),
                rd(&n("arm_rot"), -90., 90.),
            ],
        ));
        let fcm = [0.0, -FARM.cm_pct * 0.01 * FARM.len(), 0.0];
        d.bodies.push(body(&uln, FARM.mass() * 0.5, fcm, FARM.inertia(0.5)));
        d.joints.push(hinge(
            &n("elbow"),
            &hum,
            &uln,
            [0.0, -UARM.len(), 0.0],
            [0., 0., 1.],
            rd(&n("elbow_flex"), 0., 150.),
        ));
        d.bodies.push(body(&rad, FARM.mass() * 0.5, fcm, FARM.inertia(0.5)));
        // pronation axis from the radial head (elbow centre) to the ulnar head (beside the
        // ulnar styloid marker), as in anatomy and OpenSim's arm models: the radial styloid
        // (WRA) swings about it 7 cm out, which is what makes pro_sup observable
        d.joints.push(hinge(
            &n("radioulnar"),
            &uln,
            &rad,
            [0.0, 0.0, 0.0],
            a([0., 1., 0.035 / FARM.len()]),
            rd(&n("pro_sup"), -90., 90.),
        ));
        d.bodies.push(body(
            &hand,
            HAND.mass(),
            [0.0, -HAND.cm_pct * 0.01 * HAND.len(), 0.0],
            HAND.inertia(1.0),
        ));
        let mut wrist = rot3(
            &n("radius_hand"),
            &rad,
            &hand,
            [0.0, -FARM.len(), 0.0],
            [a([0., 0., 1.]), a([1., 0., 0.]), a([0., 1., 0.])],
            [
                rd(&n("wrist_flex"), -70., 70.),
                rd(&n("wrist_dev"), -25., 35.),
                rd("unused", 0., 0.),
            ],
        );
        wrist.coordinates.pop();
        wrist.axes[2] = AxisDef::fixed(a([0., 1., 0.]), 0.0);
        d.joints.push(wrist);

        let up = side.to_uppercase();
        let mk = |nm: &str, b: &str, v: [f64; 3]| marker(&format!("{up}{nm}"), b, p(v));
        d.markers.push(mk("SHO", "torso", [0.0, y_supr + 0.05, 0.17]));
        d.markers.push(mk("UPA", &hum, [0.0, -0.15, 0.045]));
        d.markers.push(mk("ELB", &hum, [0.0, -UARM.len() + 0.005, 0.04]));
        d.markers.push(mk("ELM", &hum, [0.0, -UARM.len() + 0.005, -0.04]));
        d.markers.push(mk("FRA", &uln, [0.0, -0.13, 0.04]));
        d.markers.push(mk("WRA", &rad, [0.0, -FARM.len() + 0.01, 0.035]));
        d.markers.push(mk("WRB", &uln, [0.0, -FARM.len() + 0.01, -0.035]));
        d.markers.push(mk("FIN", &hand, [0.0, -0.08, 0.0]));
    }
    d
}

/// The built-in model.
pub fn fullbody() -> Model {
    Model::new(fullbody_def()).expect("builtin model is valid")
}

/// One measurement of the built-in marker set for model scaling (OpenSim `Measurement`
/// semantics): the mean ratio of experimental to model distance of the marker pairs scales
/// all three axes of the listed bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltinMeasurement {
    pub name: String,
    pub pairs: Vec<(String, String)>,
    pub bodies: Vec<String>,
}

/// Default measurement set of [`fullbody`]: one measurement per segment (sides separate, so
/// that left/right symmetry stays a choice of the scaling step), from pairs of markers on
/// the scaled body itself, so that the distances do not depend on the static pose; only the
/// hand (one marker) is measured across the wrist. Talus, calcaneus and toes share the
/// foot's factor; ulna and radius share the forearm's.
pub fn measurement_set() -> Vec<BuiltinMeasurement> {
    let m = |name: String, pairs: &[(&str, &str)], bodies: &[&str]| BuiltinMeasurement {
        name,
        pairs: pairs.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect(),
        bodies: bodies.iter().map(|b| b.to_string()).collect(),
    };
    let mut v = vec![
        m(
            "pelvis".into(),
            &[("RASI", "LASI"), ("RPSI", "LPSI"), ("RASI", "RPSI"), ("LASI", "LPSI")],
            &["pelvis"],
        ),
        m(
            "torso".into(),
            &[("C7", "T10"), ("CLAV", "STRN"), ("RSHO", "LSHO"), ("CLAV", "C7")],
            &["torso"],
        ),
    ];
    for (s, up) in [("r", "R"), ("l", "L")] {
        let p = |a: &str, b: &str| (format!("{up}{a}"), format!("{up}{b}"));
        let body = |b: &str| format!("{b}_{s}");
        let mut add = |name: &str, pairs: Vec<(String, String)>, bodies: Vec<String>| {
            v.push(BuiltinMeasurement {
                name: format!("{name}_{s}"),
                pairs,
                bodies,
            })
        };
        // the femur's own markers: the distances do not depend on the hip angles
        add(
            "thigh",
            vec![p("THI", "KNE"), p("THI", "KNM"), p("KNE", "KNM")],
            vec![body("femur")],
        );
        add(
            "shank",
            vec![p("TIB", "ANK"), p("TIB", "MED"), p("ANK", "MED")],
            vec![body("tibia")],
        );
        add(
            "foot",
            vec![p("HEE", "MT5")],
            vec![body("talus"), body("calcn"), body("toes")],
        );
        add(
            "upper_arm",
            vec![p("UPA", "ELB"), p("UPA", "ELM"), p("ELB", "ELM")],
            vec![body("humerus")],
        );
        add("forearm", vec![p("FRA", "WRB")], vec![body("ulna"), body("radius")]);
        add("hand", vec![p("WRA", "FIN"), p("WRB", "FIN")], vec![body("hand")]);
    }
    v
}

#[cfg(test)]
mod measurement_tests {
    use super::*;

    /// Every pair exists, and (the hand excepted) both markers ride on the measured bodies,
    /// so the model distance is the same in every pose.
    #[test]
    fn measurement_pairs_are_pose_independent() {
        let m = fullbody();
        let set = measurement_set();
        assert_eq!(set.len(), 2 + 2 * 6);
        for meas in &set {
            for (a, b) in &meas.pairs {
                for mk in [a, b] {
                    let i = m
                        .marker_index(mk)
                        .unwrap_or_else(|| panic!("{}: no marker {mk}", meas.name));
                    let body = &m.def().markers[i].body;
                    if !meas.name.starts_with("hand") {
                        assert!(meas.bodies.contains(body), "{}: {mk} is on {body}", meas.name);
                    }
                }
            }
            for b in &meas.bodies {
                assert!(m.body_index(b).is_some(), "{}: no body {b}", meas.name);
            }
        }
    }
}
