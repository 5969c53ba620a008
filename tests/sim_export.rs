//! CSV and JSON exports parse back to the trajectory they came from, byte-stably.
#![cfg(feature = "sim")]

mod sim_support;

use baclns_codegen::internal::sim::{
    simulate, to_csv, to_json, Integrator, Metrics, RunInfo, SimError, SimOptions, Trajectory,
};
use serde_json::Value;
use sim_support::{double_integrator, triple_integrator_tracking};

fn run() -> Trajectory {
    simulate(
        &triple_integrator_tracking(),
        &SimOptions {
            t_final: 2.0,
            dt: 0.01,
            integrator: Integrator::Dopri5,
            initial_state: vec![1.0, 0.0, -0.25],
            ..SimOptions::default()
        },
    )
    .unwrap()
}

fn info() -> RunInfo {
    RunInfo {
        system: "triple".into(),
        method: "backstepping".into(),
        states: vec!["p".into(), "v".into(), "a".into()],
        input: "u".into(),
        law: "u = -0.5*cos(t) - x1 - ...".into(),
    }
}

/// The CSV columns of `traj` in header order.
fn columns(traj: &Trajectory) -> Vec<Vec<f64>> {
    let n = traj.n;
    let mut c = vec![traj.t.clone()];
    c.extend((0..n).map(|i| traj.state_series(i).collect::<Vec<_>>()));
    c.push(traj.u.clone());
    c.push(traj.reference.clone());
    c.extend((0..n).map(|i| traj.error_series(i).collect::<Vec<_>>()));
    c.push(traj.v.clone());
    c
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn csv_round_trips_bit_for_bit() {
    let traj = run();
    let csv = to_csv(&traj, &info().states).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,p,v,a,u,reference,z1,z2,z3,V",
        "the header"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), traj.len());
    let want = columns(&traj);
    for (j, col) in want.iter().enumerate() {
        let got: Vec<f64> = rows.iter().map(|r| r[j]).collect();
        assert!(same_bits(&got, col), "column {j}");
    }
    assert!(csv.ends_with('\n'));
    assert_eq!(
        csv,
        to_csv(&run(), &["p", "v", "a"]).unwrap(),
        "byte-identical reruns"
    );
}

#[test]
fn json_round_trips_with_metrics_and_law() {
    let traj = run();
    let metrics = Metrics::compute(&traj);
    let info = info();
    let text = to_json(&traj, &metrics, &info).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();

    assert_eq!(v["system"], "triple");
    assert_eq!(v["method"], "backstepping");
    assert_eq!(v["law"], info.law.as_str());
    assert_eq!(v["input"], "u");
    assert_eq!(v["states"], serde_json::json!(["p", "v", "a"]));
    assert_eq!(v["options"]["integrator"], "dopri5");
    assert_eq!(v["options"]["dt"], 0.01);
    assert_eq!(
        v["options"]["initial_state"],
        serde_json::json!([1.0, 0.0, -0.25])
    );
    assert_eq!(v["stats"]["steps"], traj.stats.steps);

    // The columns are the CSV header, the data the CSV's columns.
    let csv = to_csv(&traj, &info.states).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let cols: Vec<&str> = v["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(cols, header);
    let want = columns(&traj);
    let data = v["data"].as_array().unwrap();
    assert_eq!(data.len(), want.len());
    for (j, col) in want.iter().enumerate() {
        let got: Vec<f64> = data[j]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(same_bits(&got, col), "column {j}");
    }

    // The metrics, states keyed by name in state order.
    let m = &v["metrics"];
    let names: Vec<&String> = m["states"].as_object().unwrap().keys().collect();
    assert_eq!(names.len(), 3);
    assert_eq!(m["states"]["p"]["iae"], metrics.states[0].iae);
    assert_eq!(m["states"]["a"]["itae"], metrics.states[2].itae);
    assert_eq!(m["z1"]["settling_time"], metrics.z1.settling_time);
    assert_eq!(m["control"]["peak_abs"], metrics.control.peak_abs);
    assert_eq!(m["control"]["integral_u2"], metrics.control.integral_u2);
    assert_eq!(m["lyapunov"]["non_increasing"], true);
    assert_eq!(m["lyapunov"]["first_increase"], Value::Null);
    // A signal starting at its final value has no defined overshoot.
    assert_eq!(
        m["states"]["v"]["overshoot_percent"].is_null(),
        metrics.states[1].overshoot_percent.is_none()
    );

    // Key order is the documented one (serde_json's Value would sort it, so read the text).
    let order = [
        "\"system\"",
        "\"method\"",
        "\"states\"",
        "\"input\"",
        "\"law\"",
        "\"options\"",
        "\"stats\"",
        "\"metrics\"",
        "\"columns\"",
        "\"data\"",
    ];
    let pos: Vec<usize> = order
        .iter()
        .map(|k| text.find(&format!("\n  {k}")).unwrap())
        .collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{pos:?}");
    assert_eq!(
        text,
        to_json(&run(), &Metrics::compute(&run()), &info).unwrap(),
        "byte-identical reruns"
    );
}

#[test]
fn json_keeps_number_arrays_on_one_line() {
    let traj = simulate(
        &double_integrator(),
        &SimOptions {
            t_final: 0.2,
            dt: 0.1,
            integrator: Integrator::Euler,
            initial_state: vec![1.0, 0.0],
            ..SimOptions::default()
        },
    )
    .unwrap();
    let info = RunInfo {
        system: "di".into(),
        method: "backstepping".into(),
        states: vec!["x1".into(), "x2".into()],
        input: "u".into(),
        law: "u = -7*x1 - 5*x2".into(),
    };
    let text = to_json(&traj, &Metrics::compute(&traj), &info).unwrap();
    assert!(text.contains(
        "\n  \"columns\": [\"t\",\"x1\",\"x2\",\"u\",\"reference\",\"z1\",\"z2\",\"V\"],\n"
    ));
    assert!(
        text.contains("\n  \"data\": [[0.0,0.1,0.2],[1.0,1.0,0.9299999999999999],"),
        "{text}"
    );
    assert!(text.ends_with("]]\n}\n"));
}

#[test]
fn exports_check_the_state_names() {
    let traj = run();
    let e = to_csv(&traj, &["p"]).unwrap_err();
    assert_eq!(
        e,
        SimError::StateNames {
            expected: 3,
            got: 1
        }
    );
    assert_eq!(e.to_string(), "3 state names are needed, 1 were given");
    let mut bad = info();
    bad.states.pop();
    assert!(to_json(&traj, &Metrics::compute(&traj), &bad).is_err());
}
