//! The SVG plots are well-formed and draw every series.
//!
//! Set `BACLNS_SIM_PLOT_DIR=<dir>` to also write the SVGs there for a look.
#![cfg(feature = "plots")]

mod sim_support;

use std::collections::BTreeSet;

use baclns_codegen::internal::sim::plots::{color, render};
use baclns_codegen::internal::sim::{
    simulate, ClosedLoop, Integrator, RunInfo, SimOptions, Trajectory,
};
use sim_support::{double_integrator, triple_integrator_tracking, Closures};

fn run(sys: &impl ClosedLoop, x0: &[f64], integrator: Integrator, open_loop: bool) -> Trajectory {
    simulate(
        sys,
        &SimOptions {
            t_final: 10.0,
            dt: 0.001,
            integrator,
            open_loop,
            initial_state: x0.to_vec(),
            ..SimOptions::default()
        },
    )
    .unwrap()
}

fn info(system: &str, states: &[&str], input: &str) -> RunInfo {
    RunInfo {
        system: system.into(),
        method: "backstepping".into(),
        states: states.iter().map(|s| s.to_string()).collect(),
        input: input.into(),
        law: String::new(),
    }
}

/// `#rrggbb` of a plotters color, as the SVG backend writes it.
fn hex(c: plotters::style::RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// Parses `svg`; returns the stroke colors of polylines with at least `min_points`
/// points, and all text.
fn inspect(name: &str, svg: &str, min_points: usize) -> (BTreeSet<String>, String) {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg", "{name}");
    let mut strokes = BTreeSet::new();
    let mut text = String::new();
    for node in doc.descendants() {
        match node.tag_name().name() {
            "polyline" => {
                let points = node
                    .attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .count();
                if points >= min_points {
                    strokes.insert(node.attribute("stroke").unwrap_or("").to_uppercase());
                }
            }
            "text" => {
                text.push_str(node.text().unwrap_or(""));
                text.push('\n');
            }
            _ => {}
        }
    }
    (strokes, text)
}

fn dump(prefix: &str, files: &[(String, String)]) {
    if let Ok(dir) = std::env::var("BACLNS_SIM_PLOT_DIR") {
        std::fs::create_dir_all(&dir).unwrap();
        for (name, svg) in files {
            std::fs::write(format!("{dir}/{prefix}_{name}"), svg).unwrap();
        }
    }
}

#[test]
fn two_state_plots() {
    let traj = run(&double_integrator(), &[0.5, 0.0], Integrator::Rk4, false);
    let info = info("double_integrator", &["x1", "x2"], "u");
    let files = render(&traj, &info).unwrap();
    dump("n2", &files);
    let names: Vec<&str> = files.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "states.svg",
            "control.svg",
            "errors.svg",
            "lyapunov.svg",
            "phase.svg"
        ]
    );
    let series = |name: &str| -> Vec<String> {
        match name {
            "states.svg" | "errors.svg" => vec![hex(color(0)), hex(color(1))],
            _ => vec![hex(color(0))],
        }
    };
    for (name, svg) in &files {
        let (strokes, text) = inspect(name, svg, 50);
        for s in series(name) {
            assert!(
                strokes.contains(&s),
                "{name}: no data path in {s}: {strokes:?}"
            );
        }
        assert!(
            text.contains("double_integrator (backstepping, rk4)"),
            "{name}: {text}"
        );
    }
    let text_of = |n: &str| inspect(n, &files.iter().find(|f| f.0 == n).unwrap().1, 50).1;
    // Legends and axis labels.
    assert!(text_of("states.svg").contains("reference y_r"));
    assert!(text_of("states.svg").contains("x2"));
    assert!(text_of("errors.svg").contains("z2"));
    assert!(text_of("control.svg").contains("u(t)"));
    let lyap = text_of("lyapunov.svg");
    assert!(
        lyap.contains("V (log scale)") && lyap.contains("non-increasing"),
        "{lyap}"
    );
    assert!(lyap.contains("1e-"), "decade tick labels: {lyap}");
    assert!(text_of("phase.svg").contains("start x(0)"));
    // The reference is dashed: many short segments in black.
    let (strokes, _) = inspect("states.svg", &files[0].1, 2);
    assert!(strokes.contains("#000000"));
}

#[test]
fn three_state_plots_add_a_3d_trajectory() {
    let traj = run(
        &triple_integrator_tracking(),
        &[1.0, 0.0, 0.0],
        Integrator::Dopri5,
        false,
    );
    let files = render(&traj, &info("jerk", &["p", "v", "a"], "jerk")).unwrap();
    dump("n3", &files);
    let names: Vec<&str> = files.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "states.svg",
            "control.svg",
            "errors.svg",
            "lyapunov.svg",
            "trajectory3d.svg"
        ]
    );
    for (name, svg) in &files {
        let (strokes, text) = inspect(name, svg, 50);
        assert!(!strokes.is_empty(), "{name}");
        assert!(text.contains("jerk (backstepping, dopri5)"), "{name}");
    }
    let (strokes, text) = inspect("states", &files[0].1, 50);
    for i in 0..3 {
        assert!(strokes.contains(&hex(color(i))), "state {i}");
    }
    assert!(text.contains("p") && text.contains("reference y_r"));
    let (_, text3) = inspect("3d", &files[4].1, 50);
    for axis in ["p", "v", "a", "trajectory", "end x(t_final)"] {
        assert!(text3.lines().any(|l| l == axis), "{axis}: {text3}");
    }
}

#[test]
fn lyapunov_plot_skips_non_positive_values_and_says_so() {
    // V is exactly 0 until the plant is kicked at t = 1: ẋ = −x + [t ≥ 1], z = x.
    let sys = Closures {
        n: 1,
        control: |_t: f64, _x: &[f64]| 0.0,
        dynamics: |t: f64, x: &[f64], _u: f64, dx: &mut [f64]| {
            dx[0] = -x[0] + if t >= 1.0 { 1.0 } else { 0.0 }
        },
        errors: |_t: f64, x: &[f64], z: &mut [f64]| z[0] = x[0],
        reference: |_| 0.0,
        names: vec!["q".into()],
    };
    let traj = run(&sys, &[0.0], Integrator::Euler, true);
    let files = render(&traj, &info("kicked", &["q"], "u")).unwrap();
    dump("kick", &files);
    let (name, svg) = &files[3];
    assert_eq!(name, "lyapunov.svg");
    let (strokes, text) = inspect(name, svg, 50);
    assert!(strokes.contains(&hex(color(0))));
    assert!(text.contains("samples with V ≤ 0 not drawn"), "{text}");
    assert!(text.contains("open loop"));
    // n = 1: neither a phase portrait nor a 3D plot.
    assert_eq!(files.len(), 4);

    // All zero: an empty log plot with a note instead of a failure.
    let zero = run(&sys, &[0.0], Integrator::Rk4, false);
    let zero = Trajectory {
        v: vec![0.0; zero.len()],
        ..zero
    };
    let files = render(&zero, &info("zero", &["q"], "u")).unwrap();
    let (_, text) = inspect("zero", &files[3].1, 50);
    assert!(text.contains("nothing to draw on a log axis"), "{text}");
}

#[test]
fn plots_are_deterministic() {
    let traj = run(&double_integrator(), &[0.5, 0.0], Integrator::Euler, false);
    let info = info("di", &["x1", "x2"], "u");
    assert_eq!(render(&traj, &info).unwrap(), render(&traj, &info).unwrap());
}
