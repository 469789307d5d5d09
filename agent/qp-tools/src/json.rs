//! The JSON writer of one QP (P, q, A, b, the cones) and of the tuned and naive layouts, for
//! `pacc-qp-dump`.

use crate::NaiveLayout;
use clarabel::algebra::CscMatrix;
use pacc_agent::mpc::problem::{Layout, QpData};
use pacc_agent::mpc::solver::{diagonal_csc, triplets_to_csc};
use pacc_agent::mpc::MpcInput;
use std::fmt::Write as _;

fn json_f64s(v: &[f64]) -> String {
    let mut s = String::with_capacity(v.len() * 12 + 2);
    s.push('[');
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        if x.is_finite() {
            let _ = write!(s, "{x:?}");
        } else {
            s.push_str("null");
        }
    }
    s.push(']');
    s
}

fn json_usizes(v: &[usize]) -> String {
    let items: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", items.join(","))
}

fn json_opt(v: Option<usize>) -> String {
    v.map_or("null".to_string(), |x| x.to_string())
}

fn json_csc(c: &CscMatrix<f64>) -> String {
    format!(
        "{{\"m\":{},\"n\":{},\"colptr\":{},\"rowval\":{},\"nzval\":{}}}",
        c.m,
        c.n,
        json_usizes(&c.colptr),
        json_usizes(&c.rowval),
        json_f64s(&c.nzval)
    )
}

/// One QP as a JSON object: `P` (upper triangle) and `A` as CSC (0-based `colptr`, `rowval`,
/// `nzval`, `m`, `n`), `q`, `b`, the cones of A z + s = b, s ∈ K, the sizes, and `layout`
/// (a JSON value describing where the variables and rows are) and `meta` (a JSON object of
/// extra fields, merged in).
pub fn qp_json(
    formulation: &str,
    n_eq: usize,
    n_ineq: usize,
    data: &QpData,
    layout: &str,
    meta: &str,
) -> String {
    let n = data.p_diag.len();
    let m = n_eq + n_ineq;
    let (a, _) = triplets_to_csc(m, n, &data.a);
    let p = diagonal_csc(&data.p_diag);
    let meta = meta
        .trim()
        .trim_start_matches('{')
        .trim_end_matches('}')
        .trim();
    let meta = if meta.is_empty() {
        String::new()
    } else {
        format!("{meta},")
    };
    format!(
        "{{\"formulation\":\"{formulation}\",{meta}\"n\":{n},\"m\":{m},\"n_eq\":{n_eq},\"n_ineq\":{n_ineq},\
         \"nnz_A\":{},\"cones\":[{{\"type\":\"zero\",\"dim\":{n_eq}}},{{\"type\":\"nonnegative\",\"dim\":{n_ineq}}}],\
         \"layout\":{layout},\"P\":{},\"q\":{},\"A\":{},\"b\":{}}}",
        a.nzval.len(),
        json_csc(&p),
        json_f64s(&data.q),
        json_csc(&a),
        json_f64s(&data.b)
    )
}

fn json_contacts(c: &[[bool; 4]]) -> String {
    let items: Vec<String> = c
        .iter()
        .map(|s| format!("[{},{},{},{}]", s[0], s[1], s[2], s[3]))
        .collect();
    format!("[{}]", items.join(","))
}

/// The variable and row layout of a tuned (per-pattern) QP as JSON.
pub fn tuned_layout_json(layout: &Layout) -> String {
    let stages: Vec<String> = (0..layout.n_y)
        .map(|k| {
            let f: Vec<String> = layout.force_var[k].iter().map(|v| json_opt(*v)).collect();
            format!(
                "{{\"force_var\":[{}],\"slack_var\":{},\"state_var\":{}}}",
                f.join(","),
                json_opt(layout.slack_var[k]),
                layout.state_var[k]
            )
        })
        .collect();
    let landings: Vec<String> = layout
        .landings
        .iter()
        .map(|l| {
            format!(
                "{{\"leg\":{},\"stage\":{},\"var\":{}}}",
                l.leg, l.stage, l.var
            )
        })
        .collect();
    let n_friction = 6 * layout.force_var.iter().flatten().flatten().count();
    let n_box = 4 * layout.landings.len();
    let s = layout.stance_now;
    format!(
        "{{\"legs\":[\"FL\",\"FR\",\"RL\",\"RR\"],\"n_y\":{},\"stance_now\":[{},{},{},{}],\"contacts\":{},\
         \"variables\":\"per stage k: f_(k,leg) xyz for stance legs, ZMP slack where >= 3 stance feet, x_(k+1) = [theta, r, omega_B, rdot]; then one foothold (x, y) per landing\",\
         \"stages\":[{}],\"landings\":[{}],\
         \"rows\":{{\"dynamics\":[0,{}],\"friction_and_force_bounds\":[{},{}],\"zmp\":[{},{}],\"foothold_box\":[{},{}]}}}}",
        layout.n_y,
        s[0],
        s[1],
        s[2],
        s[3],
        json_contacts(&layout.contacts),
        stages.join(","),
        landings.join(","),
        layout.n_eq,
        layout.n_eq,
        layout.n_eq + n_friction,
        layout.n_eq + n_friction,
        layout.n_eq + layout.n_ineq - n_box,
        layout.n_eq + layout.n_ineq - n_box,
        layout.n_eq + layout.n_ineq
    )
}

/// The variable and row layout of the naive QP as JSON.
pub fn naive_layout_json(layout: &NaiveLayout, input: &MpcInput) -> String {
    let s = input.stance_now;
    format!(
        "{{\"legs\":[\"FL\",\"FR\",\"RL\",\"RR\"],\"n_y\":{},\"stance_now\":[{},{},{},{}],\"contacts\":{},\
         \"variables\":\"stage k occupies [{v}k, {v}k+{v}): forces f_(k,leg) xyz at +3 leg, foot velocities v_(k,leg) at +12+3 leg, x_(k+1) = [theta, r, omega_B, rdot] at +24, feet p_(k+1,leg) at +36+3 leg, ZMP slack at +48\",\
         \"stage_vars\":{v},\
         \"rows\":\"equalities: stage k at [{e}k, {e}k+{e}): 12 base dynamics then 12 foot dynamics; inequalities from {n_eq}: stage k at {n_eq}+[{i}k, {i}k+{i}): per leg 4 pyramid + (-fz <= 0) + (fz <= delta fmax), per leg and axis v <= ub and -v <= ub, 4 ZMP edges (starting at FL, RL, RR, FR), slack >= 0, per leg the foothold box on p_(k+1) x and y (+, -), active when k+1 is its landing stage\",\
         \"stage_eq\":{e},\"stage_ineq\":{i}}}",
        layout.n_y,
        s[0],
        s[1],
        s[2],
        s[3],
        json_contacts(&input.contacts),
        v = NaiveLayout::STAGE_VARS,
        e = NaiveLayout::STAGE_EQ,
        i = NaiveLayout::STAGE_INEQ,
        n_eq = layout.n_eq(),
    )
}
