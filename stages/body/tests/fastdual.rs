//! `FDual` / `FHyperDual` (gaitlab-dual, `stages/dual/src/fastdual.rs`) against num-dual's
//! `DualSVec64` / `HyperDualSVec64`: elementary functions, whole kinematics / inverse-dynamics
//! passes, and a finite-difference check of second derivatives.

mod common;
use common::*;
use gaitlab_body::*;
use gaitlab_opensim::load_model;
use nalgebra::{Matrix3, RealField, SMatrix, Vector3};
use num_dual::{Derivative, DualSVec64, HyperDualSVec64};

// ---------------------------------------------------------------------------------------------
// helpers
// ---------------------------------------------------------------------------------------------

/// All parts of a value, flattened: `[re, eps...]` / `[re, eps1..., eps2..., eps1eps2...]`.
trait Parts {
    fn parts(&self) -> Vec<f64>;
}
impl<const N: usize> Parts for FDual<N> {
    fn parts(&self) -> Vec<f64> {
        let mut v = vec![self.re];
        v.extend_from_slice(&self.eps);
        v
    }
}
impl<const M: usize, const N: usize> Parts for FHyperDual<M, N> {
    fn parts(&self) -> Vec<f64> {
        let mut v = vec![self.re];
        v.extend_from_slice(&self.eps1);
        v.extend_from_slice(&self.eps2);
        for row in &self.eps1eps2 {
            v.extend_from_slice(row);
        }
        v
    }
}
/// num-dual values read directly from their `Option` fields (None = zeros), independently of
/// the crate's conversion code.
impl<const N: usize> Parts for DualSVec64<N> {
    fn parts(&self) -> Vec<f64> {
        let mut v = vec![self.re];
        match &self.eps.0 {
            Some(e) => v.extend(e.iter().copied()),
            None => v.extend(std::iter::repeat_n(0.0, N)),
        }
        v
    }
}
impl<const M: usize, const N: usize> Parts for HyperDualSVec64<M, N> {
    fn parts(&self) -> Vec<f64> {
        let mut v = vec![self.re];
        match &self.eps1.0 {
            Some(e) => v.extend(e.iter().copied()),
            None => v.extend(std::iter::repeat_n(0.0, M)),
        }
        match &self.eps2.0 {
            Some(e) => v.extend(e.iter().copied()),
            None => v.extend(std::iter::repeat_n(0.0, N)),
        }
        for a in 0..M {
            for b in 0..N {
                v.push(self.eps1eps2.0.as_ref().map_or(0.0, |e| e[(a, b)]));
            }
        }
        v
    }
}

/// Largest error of `got` against `want` (lists of per-output part vectors), each entry
/// relative to `max(|want_ij|, 1e-3 · max_k |want_kj|, 1e-300)`: part-wise relative error with a
/// floor for entries that are tiny compared with the same part of the other outputs.
fn max_rel_err(got: &[Vec<f64>], want: &[Vec<f64>]) -> f64 {
    assert_eq!(got.len(), want.len());
    let np = want[0].len();
    let mut worst = 0.0f64;
    for j in 0..np {
        let scale = want.iter().map(|w| w[j].abs()).fold(0.0, f64::max);
        for (g, w) in got.iter().zip(want) {
            assert_eq!(g.len(), np);
            let e = (g[j] - w[j]).abs() / w[j].abs().max(1e-3 * scale).max(1e-300);
            assert!(!e.is_nan(), "NaN in part {j}: got {} want {}", g[j], w[j]);
            worst = worst.max(e);
        }
    }
    worst
}

fn rand_arr<const K: usize>(rng: &mut Rng, s: f64) -> [f64; K] {
    std::array::from_fn(|_| rng.uniform(-s, s))
}

fn rand_fdual<const N: usize>(rng: &mut Rng, re: f64) -> FDual<N> {
    FDual::new(re, rand_arr(rng, 1.0))
}

fn rand_fhyper<const M: usize, const N: usize>(rng: &mut Rng, re: f64) -> FHyperDual<M, N> {
    let e12 = std::array::from_fn(|_| rand_arr(rng, 0.3));
    FHyperDual::new(re, rand_arr(rng, 1.0), rand_arr(rng, 1.0), e12)
}

// ---------------------------------------------------------------------------------------------
// 1. elementary functions
// ---------------------------------------------------------------------------------------------

const GENERAL: &[(f64, f64)] = &[(-1.3, 0.8), (0.4, -1.7), (2.1, 0.6)];
const POSITIVE: &[(f64, f64)] = &[(0.4, 1.3), (2.1, 0.7), (5.5, -0.4)];
const UNIT: &[(f64, f64)] = &[(-0.6, 0.9), (0.3, -0.5), (0.85, 0.2)];

/// Function name and the (x, y) inputs it is checked at (y only used by binary functions).
fn cases() -> Vec<(&'static str, &'static [(f64, f64)])> {
    vec![
        ("add", GENERAL),
        ("sub", GENERAL),
        ("mul", GENERAL),
        ("div", GENERAL),
        ("neg", GENERAL),
        ("add_f64", GENERAL),
        ("mul_f64", GENERAL),
        ("div_f64", GENERAL),
        ("f64_div", GENERAL),
        ("f64_sub", GENERAL),
        ("assign_ops", GENERAL),
        ("recip", GENERAL),
        ("sin", GENERAL),
        ("cos", GENERAL),
        ("sin_cos", GENERAL),
        ("tan", &[(-1.3, 0.0), (0.4, 0.0), (1.1, 0.0)]),
        ("asin", UNIT),
        ("acos", UNIT),
        ("atan", GENERAL),
        (
            "atan2",
            &[
                (0.7, 1.2),
                (0.7, -1.2),
                (-0.7, -1.2),
                (-0.7, 1.2),
                (2.0, 0.3),
                (0.1, -3.0),
            ],
        ),
        ("sinh", GENERAL),
        ("cosh", GENERAL),
        ("tanh", GENERAL),
        ("asinh", GENERAL),
        ("acosh", &[(1.7, 0.0), (3.2, 0.0)]),
        ("atanh", UNIT),
        ("exp", GENERAL),
        ("exp2", GENERAL),
        ("exp_m1", GENERAL),
        ("ln", POSITIVE),
        ("ln_1p", &[(-0.5, 0.0), (0.4, 0.0), (2.1, 0.0)]),
        ("log2", POSITIVE),
        ("log10", POSITIVE),
        ("log_base", POSITIVE),
        ("sqrt", POSITIVE),
        ("cbrt", GENERAL),
        ("powi_m2", GENERAL),
        ("powi_2", GENERAL),
        ("powi_3", GENERAL),
        ("powi_5", GENERAL),
        ("powf_const", POSITIVE),
        ("powf_dual", POSITIVE),
        ("hypot", GENERAL),
        ("mul_add", GENERAL),
        ("abs", GENERAL),
        ("composite", POSITIVE),
    ]
}

/// The function under test, written once for every scalar type.
fn apply<T: RealField + Copy>(name: &str, x: T, y: T) -> T {
    let c = |v: f64| -> T { nalgebra::convert(v) };
    match name {
        "add" => x + y,
        "sub" => x - y,
        "mul" => x * y,
        "div" => x / y,
        "neg" => -x,
        "add_f64" => x + c(0.75),
        "mul_f64" => x * c(-1.5),
        "div_f64" => x / c(3.0),
        "f64_div" => c(2.0) / x,
        "f64_sub" => c(2.0) - x,
        "assign_ops" => {
            let mut r = x;
            r *= y;
            r += x;
            r /= y - c(2.5);
            r -= x * x;
            r
        }
        "recip" => x.recip(),
        "sin" => x.sin(),
        "cos" => x.cos(),
        "sin_cos" => {
            let (s, co) = x.sin_cos();
            s * y + co * x
        }
        "tan" => x.tan(),
        "asin" => x.asin(),
        "acos" => x.acos(),
        "atan" => x.atan(),
        "atan2" => x.atan2(y),
        "sinh" => x.sinh(),
        "cosh" => x.cosh(),
        "tanh" => x.tanh(),
        "asinh" => x.asinh(),
        "acosh" => x.acosh(),
        "atanh" => x.atanh(),
        "exp" => x.exp(),
        "exp2" => x.exp2(),
        "exp_m1" => x.exp_m1(),
        "ln" => x.ln(),
        "ln_1p" => x.ln_1p(),
        "log2" => x.log2(),
        "log10" => x.log10(),
        "log_base" => x.log(c(3.0)),
        "sqrt" => x.sqrt(),
        "cbrt" => x.cbrt(),
        "powi_m2" => x.powi(-2),
        "powi_2" => x.powi(2),
        "powi_3" => x.powi(3),
        "powi_5" => x.powi(5),
        "powf_const" => x.powf(c(2.5)),
        "powf_dual" => x.powf(y),
        "hypot" => x.hypot(y),
        "mul_add" => x.mul_add(y, x),
        "abs" => x.abs(),
        "composite" => (x * y + x.sin() / (y * y + c(1.0))).abs().sqrt() * (x * c(0.3)).exp(),
        _ => unreachable!("{name}"),
    }
}

#[test]
fn elementary_functions_match_num_dual_hyperdual() {
    let mut rng = Rng(42);
    let mut worst = 0.0f64;
    for (name, inputs) in cases() {
        for &(x0, y0) in inputs {
            let x: FHyperDual<2, 3> = rand_fhyper(&mut rng, x0);
            let y: FHyperDual<2, 3> = rand_fhyper(&mut rng, y0);
            let got = apply(name, x, y);
            let want = apply(name, x.to_num_dual(), y.to_num_dual());
            let e = max_rel_err(&[got.parts()], &[want.parts()]);
            assert!(
                e < 1e-13,
                "{name}({x0}, {y0}): rel err {e:.2e}\n got  {:?}\n want {:?}",
                got.parts(),
                want.parts()
            );
            // value part is the plain f64 result
            assert_eq!(got.re, apply(name, x0, y0), "{name}({x0}, {y0}) value");
            worst = worst.max(e);
        }
    }
    println!("FHyperDual<2,3> vs HyperDualSVec64<2,3>: worst rel err {worst:.2e}");
}

#[test]
fn elementary_functions_match_num_dual_dual() {
    let mut rng = Rng(43);
    let mut worst = 0.0f64;
    for (name, inputs) in cases() {
        for &(x0, y0) in inputs {
            let x: FDual<3> = rand_fdual(&mut rng, x0);
            let y: FDual<3> = rand_fdual(&mut rng, y0);
            let got = apply(name, x, y);
            let want = apply(name, x.to_num_dual(), y.to_num_dual());
            let e = max_rel_err(&[got.parts()], &[want.parts()]);
            assert!(e < 1e-13, "{name}({x0}, {y0}): rel err {e:.2e}");
            assert_eq!(got.re, apply(name, x0, y0), "{name}({x0}, {y0}) value");
            worst = worst.max(e);
        }
    }
    println!("FDual<3> vs DualSVec64<3>: worst rel err {worst:.2e}");
}

#[test]
fn second_derivatives_of_elementary_functions_match_finite_differences() {
    // independent of num-dual: d/ds of the first-derivative part along x + s·d1
    let h = 1e-6;
    let mut worst = 0.0f64;
    for (name, inputs) in cases() {
        for &(x0, y0) in inputs {
            // eps1 seeds (x, y) by (1, 0) and (0, 1), eps2 likewise
            let x = FHyperDual::<2, 2>::from_re(x0).derivative1(0).derivative2(0);
            let y = FHyperDual::<2, 2>::from_re(y0).derivative1(1).derivative2(1);
            let hd = apply(name, x, y);
            for a in 0..2 {
                let (sx, sy) = if a == 0 { (h, 0.0) } else { (0.0, h) };
                let g = |s: f64| {
                    let xd = FDual::<2>::variable(x0 + s * sx / h, 0);
                    let yd = FDual::<2>::variable(y0 + s * sy / h, 1);
                    apply(name, xd, yd).eps
                };
                let (gp, gm) = (g(h), g(-h));
                for b in 0..2 {
                    let fd = (gp[b] - gm[b]) / (2.0 * h);
                    let e = (fd - hd.eps1eps2[a][b]).abs() / hd.eps1eps2[a][b].abs().max(1.0);
                    assert!(
                        e < 1e-6,
                        "{name}({x0}, {y0}) H[{a}][{b}]: {} vs FD {fd}",
                        hd.eps1eps2[a][b]
                    );
                    worst = worst.max(e);
                }
                assert_eq!(hd.eps1[a], hd.eps2[a], "{name}: eps1 and eps2 seeded alike");
            }
            // mixed partials are symmetric
            let s = (hd.eps1eps2[0][1] - hd.eps1eps2[1][0]).abs();
            assert!(
                s <= 1e-14 * hd.eps1eps2[0][1].abs().max(1.0),
                "{name}: asymmetric Hessian"
            );
        }
    }
    println!("elementary second derivatives vs central FD: worst {worst:.2e}");
}

#[test]
fn num_dual_conversions() {
    let mut rng = Rng(9);
    // FDual <-> DualSVec64
    let d: FDual<4> = rand_fdual(&mut rng, 0.3);
    let nd: DualSVec64<4> = d.into();
    assert_eq!(nd.re, d.re);
    let e = nd.eps.0.expect("Some");
    for k in 0..4 {
        assert_eq!(e[k], d.eps[k]);
    }
    let back: FDual<4> = nd.into();
    assert_eq!(back.parts(), d.parts());
    let none = DualSVec64::<4>::from_re(1.5);
    let z = FDual::from_num_dual(&none);
    assert_eq!(z.parts(), vec![1.5, 0.0, 0.0, 0.0, 0.0]);

    // FHyperDual <-> HyperDualSVec64
    let h: FHyperDual<2, 3> = rand_fhyper(&mut rng, -0.7);
    let nh: HyperDualSVec64<2, 3> = h.into();
    assert_eq!(nh.re, h.re);
    let (e1, e2, e12) = (nh.eps1.0.unwrap(), nh.eps2.0.unwrap(), nh.eps1eps2.0.unwrap());
    for a in 0..2 {
        assert_eq!(e1[a], h.eps1[a]);
        for b in 0..3 {
            assert_eq!(e12[(a, b)], h.eps1eps2[a][b]);
        }
    }
    for b in 0..3 {
        assert_eq!(e2[b], h.eps2[b]);
    }
    let back: FHyperDual<2, 3> = nh.into();
    assert_eq!(back.parts(), h.parts());
    // partially None
    let mut p = HyperDualSVec64::<2, 3>::from_re(2.0);
    p.eps2 = Derivative::some(SMatrix::<f64, 1, 3>::new(1.0, 2.0, 3.0));
    let q = FHyperDual::from_num_dual(&p);
    assert_eq!(q.eps1, [0.0; 2]);
    assert_eq!(q.eps2, [1.0, 2.0, 3.0]);
    assert_eq!(q.eps1eps2, [[0.0; 3]; 2]);
    // num-dual seeding helpers agree
    let s = HyperDualSVec64::<2, 3>::from_re(1.0).derivative1(1).derivative2(2);
    let t = FHyperDual::<2, 3>::from_re(1.0).derivative1(1).derivative2(2);
    assert_eq!(FHyperDual::from(s).parts(), t.parts());
}

// ---------------------------------------------------------------------------------------------
// 2. whole algorithms
// ---------------------------------------------------------------------------------------------

fn test_models() -> Vec<(&'static str, Model)> {
    let mut v = vec![("builtin:fullbody", load_model("builtin:fullbody").unwrap().0)];
    if let Some(p) = shared("opensim-reference/gait2354_subject01/subject01_simbody.osim") {
        v.push(("subject01", load_model(p.to_str().unwrap()).unwrap().0));
    }
    v
}

struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    loads: Vec<ExternalLoad<f64>>,
}

fn random_state(m: &Model, rng: &mut Rng) -> State {
    let n = m.ndof();
    let q: Vec<f64> = m
        .dof_ranges()
        .iter()
        .map(|r| {
            let (lo, hi) = (r[0].max(-1.5), r[1].min(1.5));
            lo + (hi - lo) * rng.uniform(0.1, 0.9)
        })
        .collect();
    let qd = (0..n).map(|_| rng.uniform(-3.0, 3.0)).collect();
    let qdd = (0..n).map(|_| rng.uniform(-20.0, 20.0)).collect();
    let mut ws = Workspace::<f64>::new(m);
    forward_kinematics(m, &mut ws, &q);
    let loads = ["calcn_r", "calcn_l"]
        .iter()
        .filter_map(|b| m.body_index(b))
        .map(|b| ExternalLoad {
            body: b,
            force: Vector3::new(
                rng.uniform(-200., 200.),
                rng.uniform(100., 900.),
                rng.uniform(-100., 100.),
            ),
            point: ws.body_position(b) + Vector3::new(rng.uniform(-0.1, 0.1), 0.0, rng.uniform(-0.1, 0.1)),
            torque: Vector3::new(rng.uniform(-10., 10.), rng.uniform(-10., 10.), rng.uniform(-10., 10.)),
        })
        .collect();
    State { q, qd, qdd, loads }
}

/// Inputs of one scalar type; every input (coordinates, speeds, accelerations and the load
/// force / point / torque) carries derivative parts.
struct Inputs<T: Scalar> {
    q: Vec<T>,
    qd: Vec<T>,
    qdd: Vec<T>,
    loads: Vec<ExternalLoad<T>>,
}

impl<T: Scalar> Inputs<T> {
    fn seed(s: &State, mut f: impl FnMut(f64) -> T) -> Self {
        let mut v3 = |v: &Vector3<f64>| Vector3::new(f(v.x), f(v.y), f(v.z));
        let loads = s
            .loads
            .iter()
            .map(|l| ExternalLoad {
                body: l.body,
                force: v3(&l.force),
                point: v3(&l.point),
                torque: v3(&l.torque),
            })
            .collect();
        let q = s.q.iter().map(|&x| f(x)).collect();
        let qd = s.qd.iter().map(|&x| f(x)).collect();
        let qdd = s.qdd.iter().map(|&x| f(x)).collect();
        Inputs { q, qd, qdd, loads }
    }

    fn map<U: Scalar>(&self, f: impl Fn(&T) -> U) -> Inputs<U> {
        let v3 = |v: &Vector3<T>| Vector3::new(f(&v.x), f(&v.y), f(&v.z));
        Inputs {
            q: self.q.iter().map(&f).collect(),
            qd: self.qd.iter().map(&f).collect(),
            qdd: self.qdd.iter().map(&f).collect(),
            loads: self
                .loads
                .iter()
                .map(|l| ExternalLoad {
                    body: l.body,
                    force: v3(&l.force),
                    point: v3(&l.point),
                    torque: v3(&l.torque),
                })
                .collect(),
        }
    }
}

fn run_id<T: Scalar>(m: &Model, x: &Inputs<T>) -> Vec<T> {
    let mut ws = Workspace::<T>::new(m);
    let mut tau = vec![T::zero(); m.ndof()];
    inverse_dynamics(m, &mut ws, &x.q, &x.qd, &x.qdd, &x.loads, &mut tau);
    // the per-model-coordinate forces too
    tau.extend_from_slice(coordinate_forces(&ws));
    tau
}

/// Marker positions, body origins and body rotations after `forward_kinematics`.
fn run_fk<T: Scalar>(m: &Model, x: &Inputs<T>) -> Vec<T> {
    let mut ws = Workspace::<T>::new(m);
    forward_kinematics(m, &mut ws, &x.q);
    let mut mk = vec![Vector3::<T>::zeros(); m.n_markers()];
    marker_positions(m, &ws, &mut mk);
    let mut out: Vec<T> = mk.iter().flat_map(|v| v.iter().copied()).collect();
    for b in 0..m.n_bodies() {
        out.extend(ws.body_position(b).iter().copied());
        let r: Matrix3<T> = ws.body_rotation(b);
        out.extend(r.iter().copied());
    }
    out
}

fn parts_of<P: Parts>(v: &[P]) -> Vec<Vec<f64>> {
    v.iter().map(|x| x.parts()).collect()
}

fn check_algorithms_vs_num_dual(
    what: &str,
    run_f: fn(&Model, &Inputs<FDual<8>>) -> Vec<FDual<8>>,
    run_nd: fn(&Model, &Inputs<DualSVec64<8>>) -> Vec<DualSVec64<8>>,
    run_fh: fn(&Model, &Inputs<FHyperDual<4, 4>>) -> Vec<FHyperDual<4, 4>>,
    run_nh: fn(&Model, &Inputs<HyperDualSVec64<4, 4>>) -> Vec<HyperDualSVec64<4, 4>>,
    run_f64: fn(&Model, &Inputs<f64>) -> Vec<f64>,
) {
    for (tag, m) in test_models() {
        let mut rng = Rng(2024);
        for trial in 0..3 {
            let s = random_state(&m, &mut rng);
            let plain = run_f64(&m, &Inputs::seed(&s, |x| x));

            // first order
            let xf: Inputs<FDual<8>> = Inputs::seed(&s, |x| rand_fdual(&mut rng, x));
            let got = run_f(&m, &xf);
            let want = run_nd(&m, &xf.map(|d| d.to_num_dual()));
            let e1 = max_rel_err(&parts_of(&got), &parts_of(&want));
            let ev1 = got
                .iter()
                .zip(&plain)
                .map(|(a, b)| (a.re - b).abs() / b.abs().max(1.0))
                .fold(0.0, f64::max);

            // second order
            let xh: Inputs<FHyperDual<4, 4>> = Inputs::seed(&s, |x| rand_fhyper(&mut rng, x));
            let got = run_fh(&m, &xh);
            let want = run_nh(&m, &xh.map(|d| d.to_num_dual()));
            let e2 = max_rel_err(&parts_of(&got), &parts_of(&want));
            let ev2 = got
                .iter()
                .zip(&plain)
                .map(|(a, b)| (a.re - b).abs() / b.abs().max(1.0))
                .fold(0.0, f64::max);

            println!(
                "{what} {tag} #{trial}: {} outputs; FDual<8> vs DualSVec64<8> {e1:.2e}, \
                 FHyperDual<4,4> vs HyperDualSVec64<4,4> {e2:.2e}; value vs f64 {ev1:.1e} / {ev2:.1e}",
                got.len()
            );
            assert!(e1 < 1e-10 && e2 < 1e-10, "{what} {tag}: {e1:.2e} {e2:.2e}");
            assert!(ev1 < 1e-13 && ev2 < 1e-13, "{what} {tag}: value part differs from f64");
        }
    }
}

#[test]
fn inverse_dynamics_matches_num_dual() {
    check_algorithms_vs_num_dual("ID", run_id, run_id, run_id, run_id, run_id);
}

#[test]
fn kinematics_and_markers_match_num_dual() {
    check_algorithms_vs_num_dual("FK+markers", run_fk, run_fk, run_fk, run_fk, run_fk);
}

fn split<T: Copy>(z: Vec<T>, n: usize) -> (Vec<T>, Vec<T>, Vec<T>) {
    (z[..n].to_vec(), z[n..2 * n].to_vec(), z[2 * n..].to_vec())
}

#[test]
fn id_second_derivatives_match_finite_differences() {
    // eps1eps2[a][b] of tau = D1_aᵀ ∇²tau D2_b over z = (q, q̇, q̈), against the central
    // difference of the FDual first-derivative part (along D2) at z ± h D1_a.
    for (tag, m) in test_models() {
        let mut rng = Rng(77);
        let s = random_state(&m, &mut rng);
        let n = m.ndof();
        let d1: Vec<[f64; 4]> = (0..3 * n).map(|_| rand_arr(&mut rng, 1.0)).collect();
        let d2: Vec<[f64; 4]> = (0..3 * n).map(|_| rand_arr(&mut rng, 1.0)).collect();
        let z0: Vec<f64> = s.q.iter().chain(&s.qd).chain(&s.qdd).copied().collect();
        let loads_h: Vec<ExternalLoad<FHyperDual<4, 4>>> = s.loads.iter().map(ExternalLoad::lift).collect();
        let loads_d: Vec<ExternalLoad<FDual<4>>> = s.loads.iter().map(ExternalLoad::lift).collect();

        let zh: Vec<FHyperDual<4, 4>> = (0..3 * n)
            .map(|i| FHyperDual::new(z0[i], d1[i], d2[i], [[0.0; 4]; 4]))
            .collect();
        let (q, qd, qdd) = split(zh, n);
        let mut ws = Workspace::new(&m);
        let mut tau_h = vec![FHyperDual::<4, 4>::from_re(0.0); n];
        inverse_dynamics(&m, &mut ws, &q, &qd, &qdd, &loads_h, &mut tau_h);

        let h = 1e-5;
        let mut wsd = Workspace::<FDual<4>>::new(&m);
        let mut g = |sgn: f64, a: usize| -> Vec<FDual<4>> {
            let z: Vec<FDual<4>> = (0..3 * n)
                .map(|i| FDual::new(z0[i] + sgn * h * d1[i][a], d2[i]))
                .collect();
            let (q, qd, qdd) = split(z, n);
            let mut tau = vec![FDual::<4>::from_re(0.0); n];
            inverse_dynamics(&m, &mut wsd, &q, &qd, &qdd, &loads_d, &mut tau);
            tau
        };
        let scale = tau_h
            .iter()
            .flat_map(|t| t.eps1eps2.iter().flatten())
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let mut worst = 0.0f64;
        for a in 0..4 {
            let (gp, gm) = (g(1.0, a), g(-1.0, a));
            for k in 0..n {
                for b in 0..4 {
                    let fd = (gp[k].eps[b] - gm[k].eps[b]) / (2.0 * h);
                    worst = worst.max((fd - tau_h[k].eps1eps2[a][b]).abs() / scale);
                }
            }
        }
        println!("{tag}: ID second derivatives vs central FD of first derivatives: max err / max|H| = {worst:.2e} (max|H| {scale:.3e})");
        assert!(scale > 0.0 && worst < 1e-6, "{tag}: {worst:.2e}");
    }
}
