//! The example systems simulated through their derived laws ([`LawLoop`]) and through
//! `baclns-codegen simulate`: convergence, V, plant mismatch, open loop, divergence,
//! exports that parse back, and well-formed plots.
#![cfg(feature = "plots")]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use baclns_codegen::internal::design;
use baclns_codegen::internal::program::Construction;
use baclns_codegen::internal::sim::plots::color;
use baclns_codegen::internal::sim::{simulate, ClosedLoop, Metrics, SimError, Trajectory};
use baclns_codegen::internal::system::{Method, Reference, System};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn load(rel: &str) -> System {
    System::from_file(Path::new(ROOT).join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// A system file `rel` with `extra` TOML appended, validated as if it were `rel`.
fn load_with(rel: &str, extra: &str) -> System {
    let path = Path::new(ROOT).join(rel);
    let src = std::fs::read_to_string(&path).unwrap() + extra;
    System::from_str(&src, &path).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn run(sys: &mut System, method: Method, open_loop: bool) -> Result<Trajectory, SimError> {
    let law = design::derive_with(sys, method).unwrap();
    let mut options = baclns_codegen::internal::run_options(sys);
    options.open_loop = open_loop;
    simulate(
        &baclns_codegen::internal::law_loop(sys, &law, Construction::Auto).unwrap(),
        &options,
    )
}

fn examples() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(Path::new(ROOT).join("examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| format!("examples/{}", p.file_name().unwrap().to_string_lossy()))
        .collect();
    v.sort();
    v
}

fn max_abs(xs: &[f64]) -> f64 {
    xs.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// One test per pair of examples keeps the debug-build wall time down on two cores.
fn check_examples(part: usize) {
    for rel in examples().iter().skip(part).step_by(2) {
        let mut sys = load(rel);
        let method = sys.method;
        // A filtered setpoint is tracked like a reference expression.
        let tracking = matches!(sys.reference, Reference::Expr(r) if !sys.pool.is_zero(r))
            || sys.simulation.setpoint.is_some();
        let traj = run(&mut sys, method, false).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert!((traj.t.last().unwrap() - sys.simulation.t_final).abs() < 1e-12);
        let m = Metrics::compute(&traj);
        if tracking {
            assert!(
                m.z1.final_value.abs() < 1e-6,
                "{rel}: final z1 = {}",
                m.z1.final_value
            );
        } else {
            let fin = max_abs(traj.final_state());
            // A zero-order hold slows the decay (flexible_joint at 5 kHz: spectral radius
            // 0.99972 per tick, about e^{-1.4 t} against the continuous e^{-4 t}).
            let limit = if sys.simulation.sample_period.is_some() {
                1e-3
            } else {
                1e-6
            };
            assert!(fin < limit, "{rel}: final |x| = {fin}");
        }
        // The certificate is for the continuous, unsaturated law: a zero-order hold or a
        // clamp that acts may let V rise.
        let certified_loop = sys.simulation.sample_period.is_none() && sys.input_limits.is_none();
        if method == Method::Backstepping && certified_loop {
            assert!(
                m.lyapunov.non_increasing,
                "{rel}: V rises at {:?}",
                m.lyapunov.first_increase
            );
        }
    }
}

#[test]
fn examples_converge_in_closed_loop_part_1() {
    check_examples(0);
}

#[test]
fn examples_converge_in_closed_loop_part_2() {
    check_examples(1);
}

#[test]
fn tracking_example_tracks_the_sinusoid() {
    let mut sys = load("examples/jerk_tracking.toml");
    let traj = run(&mut sys, Method::Backstepping, false).unwrap();
    let k = traj.len() - 1;
    let t = traj.t[k];
    assert!((traj.reference[k] - 0.5 * t.sin()).abs() < 1e-12);
    assert!((traj.state(k)[0] - 0.5 * t.sin()).abs() < 1e-6);
    assert!(traj.errors(k)[0].abs() < 1e-6);
}

#[test]
fn an_external_reference_is_simulated_as_zero() {
    let mut sys = load_with(
        "examples/jerk_external.toml",
        "\n[simulation]\ninitial_state = [0.3, -0.1, 0.2]\n",
    );
    let law = design::derive(&mut sys).unwrap();
    let lp = baclns_codegen::internal::law_loop(&sys, &law, Construction::Auto).unwrap();
    assert!(lp.external_reference());
    assert_eq!(lp.reference(1.5), 0.0);
    let traj = simulate(&lp, &baclns_codegen::internal::run_options(&sys)).unwrap();
    assert!(traj.reference.iter().all(|&r| r == 0.0));
    assert!(max_abs(traj.final_state()) < 1e-6);
    assert!(Metrics::compute(&traj).lyapunov.non_increasing);
}

#[test]
fn the_nominal_law_on_a_mismatched_plant() {
    let mut nominal = load("examples/pendulum.toml");
    let mut heavy = load_with(
        "examples/pendulum.toml",
        "\n[simulation.parameters]\nm = 1.5\nb = 0.3\n",
    );
    let law_n = design::derive(&mut nominal).unwrap();
    let law_h = design::derive(&mut heavy).unwrap();
    let (ln, lh) = (
        baclns_codegen::internal::law_loop(&nominal, &law_n, Construction::Auto).unwrap(),
        baclns_codegen::internal::law_loop(&heavy, &law_h, Construction::Auto).unwrap(),
    );
    // The law keeps the nominal parameters; only the plant changes.
    let (x, u) = ([0.3, -0.2], 1.25);
    assert_eq!(ln.control(0.0, &x), lh.control(0.0, &x));
    let (mut dn, mut dh) = ([0.0; 2], [0.0; 2]);
    ln.dynamics(0.0, &x, u, &mut dn);
    lh.dynamics(0.0, &x, u, &mut dh);
    let expected = (u - 0.3 * x[1] - 1.5 * 9.81 * x[0].sin()) / 1.5;
    assert!((dh[1] - expected).abs() < 1e-12, "{dh:?}");
    assert_ne!(dn[1], dh[1]);

    let options = baclns_codegen::internal::run_options(&heavy);
    let (tn, th) = (
        simulate(&ln, &options).unwrap(),
        simulate(&lh, &options).unwrap(),
    );
    // Linearized, the mismatched loop is θ'' = -(0.5 g + 7) θ / 1.5 - (5 + 0.2) ω / 1.5: still
    // stable, so the run converges, but along another path.
    assert!(max_abs(th.final_state()) < 1e-6, "{:?}", th.final_state());
    let k = th.len() / 10;
    assert!((th.state(k)[0] - tn.state(k)[0]).abs() > 1e-3);
}

#[test]
fn open_loop_runs_with_zero_input() {
    let mut sys = load("examples/pendulum.toml");
    let traj = run(&mut sys, Method::Backstepping, true).unwrap();
    assert!(traj.u.iter().all(|&u| u == 0.0));
    assert_eq!(traj.stats.control_evals, 0);
    // The damped pendulum loses energy slowly: it still swings at t = 10 s, within ±0.5.
    let theta: Vec<f64> = traj.state_series(0).collect();
    assert!(max_abs(&theta) <= 0.5 + 1e-9);
    assert!(max_abs(&theta[theta.len() - 3000..]) > 0.1);
    // Open loop, the errors are still the law's: z2 = ω + k1 θ.
    let k = traj.len() / 2;
    let (x, z) = (traj.state(k), traj.errors(k));
    assert!((z[1] - (x[1] + 2.0 * x[0])).abs() < 1e-12);
}

/// `tests/systems/pendulum_limits.toml` with the torque limited to `[-0.5, 0.5]`: holding
/// `theta = 0.5` needs about 4.7, so the law saturates from the start.
fn tightly_limited() -> System {
    let rel = "tests/systems/pendulum_limits.toml";
    let path = Path::new(ROOT).join(rel);
    let src = std::fs::read_to_string(&path).unwrap();
    let src = src.replace("input_limits = [-3.0, 2.0]", "input_limits = [-0.5, 0.5]");
    assert!(src.contains("[-0.5, 0.5]"));
    System::from_str(&src, &path).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

#[test]
fn the_simulation_clamps_the_law_to_the_input_limits() {
    let mut sys = tightly_limited();
    assert_eq!(sys.input_limits, Some((-0.5, 0.5)));
    let law = design::derive(&mut sys).unwrap();
    let plant = baclns_codegen::internal::law_loop(&sys, &law, Construction::Auto).unwrap();
    assert_eq!(plant.input_limits(), Some((-0.5, 0.5)));
    let traj = simulate(&plant, &baclns_codegen::internal::run_options(&sys)).unwrap();
    // Every applied input is the law clamped to the range.
    let raw: Vec<f64> = (0..traj.len())
        .map(|k| plant.unclamped_control(traj.t[k], traj.state(k)))
        .collect();
    for (k, (&u, &r)) in traj.u.iter().zip(&raw).enumerate() {
        assert_eq!(u, r.clamp(-0.5, 0.5), "sample {k} at t = {}", traj.t[k]);
    }
    assert!(raw[0] > 1.0, "the law saturates at the start: {}", raw[0]);
    assert!(raw.iter().any(|&r| r < -0.5), "and on the lower side");
    // The saturation figures: the time the unclamped law is outside the range (the
    // trapezoidal rule on the indicator, recomputed here) and its peak.
    let m = plant.saturation(&traj).expect("a limited closed-loop run");
    assert_eq!(m.limits, (-0.5, 0.5));
    let outside = |k: usize| if raw[k].abs() > 0.5 { 1.0 } else { 0.0 };
    let time: f64 = (1..traj.len())
        .map(|k| 0.5 * (traj.t[k] - traj.t[k - 1]) * (outside(k - 1) + outside(k)))
        .sum();
    let fraction = time / traj.t[traj.len() - 1];
    assert!(
        (m.time_fraction - fraction).abs() < 1e-12,
        "{m:?} vs {fraction}"
    );
    assert!(m.time_fraction > 0.01 && m.time_fraction < 0.99, "{m:?}");
    assert_eq!(m.peak_unclamped_abs, max_abs(&raw));
    assert!(m.peak_unclamped_abs > 0.5);
    // The clamped run still settles (gravity brings the pendulum down, the law holds it).
    assert!(
        max_abs(traj.final_state()) < 1e-3,
        "{:?}",
        traj.final_state()
    );
    // Without limits nothing changes: no saturation figures.
    let mut free = load("examples/pendulum.toml");
    let law = design::derive(&mut free).unwrap();
    let plant = baclns_codegen::internal::law_loop(&free, &law, Construction::Auto).unwrap();
    let traj = simulate(&plant, &baclns_codegen::internal::run_options(&free)).unwrap();
    assert!(plant.saturation(&traj).is_none());
    assert!(Metrics::compute(&traj).saturation.is_none());
}

// ---- the command line ------------------------------------------------------------------

fn cli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_baclns-codegen"))
        .current_dir(ROOT)
        .args(args)
        .output()
        .expect("the binary runs")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("baclns-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).unwrap()
}

#[test]
fn the_metrics_table_reports_the_saturation_only_with_limits() {
    let dir = temp_dir("limits");
    let out = cli(&[
        "simulate",
        "tests/systems/pendulum_limits.toml",
        "-o",
        dir.to_str().unwrap(),
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let line = stdout
        .lines()
        .find(|l| l.starts_with("saturation: "))
        .unwrap_or_else(|| panic!("no saturation line:\n{stdout}"));
    assert!(
        line.starts_with("saturation: tau clamped to [-3, 2] for ")
            && line.contains(" % of the time, peak unclamped |tau| = "),
        "{line}"
    );
    let out = cli(&[
        "simulate",
        "examples/pendulum.toml",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(!text(&out.stdout).contains("saturation"));
}

#[test]
fn a_divergent_run_exits_1_with_the_time_it_diverged() {
    let dir = temp_dir("diverge");
    let src = std::fs::read_to_string(
        Path::new(ROOT).join("examples/baclns_failures/unstable_drift.toml"),
    )
    .unwrap();
    let file = dir.join("unstable_drift.toml");
    std::fs::write(&file, src.replace("t_final = 10.0", "t_final = 40.0")).unwrap();
    let out_dir = dir.join("out");
    let out = cli(&[
        "simulate",
        file.to_str().unwrap(),
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let prefix = format!(
        "error: {}: simulation: the simulation diverged at t = ",
        file.display()
    );
    let line = stderr.lines().find(|l| l.starts_with("error: ")).unwrap();
    assert!(line.starts_with(&prefix), "{stderr}");
    // The BaCLNS law leaves the eigenvalue +1: from x1(0) = 0.1 the state passes 1e6 near
    // t = ln(1e7 / c) for a modest c.
    let t: f64 = line[prefix.len()..]
        .split(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((12.0..20.0).contains(&t), "t = {t}: {line}");
    assert!(line.contains("state x"), "{line}");
    assert!(text(&out.stdout).is_empty());
    // The run up to the divergence is written, and stderr says so before the error.
    let csv_path = out_dir.join("unstable_drift.csv");
    let wrote = stderr
        .lines()
        .find(|l| l.starts_with("the run stopped at t = "))
        .unwrap_or_else(|| panic!("{stderr}"));
    assert!(
        wrote.contains(" of 40; wrote the run up to there: "),
        "{wrote}"
    );
    assert!(wrote.contains(&csv_path.display().to_string()), "{wrote}");
    assert!(stderr.find(wrote).unwrap() < stderr.find("error: ").unwrap());
    let (header, rows) = parse_csv(&std::fs::read_to_string(&csv_path).unwrap());
    assert_eq!(header[0], "t");
    let last = rows.last().unwrap();
    assert_eq!(rows[0][0], 0.0);
    // The last sample is the last grid point before the state passed the limit.
    assert!(last[0] < t && last[0] > t - 0.01, "{} vs {t}", last[0]);
    assert!(last[1..3].iter().all(|x| x.is_finite() && x.abs() <= 1e6));
    assert!(last[1..3].iter().any(|x| x.abs() > 1e5), "{last:?}");
    #[cfg(feature = "plots")]
    for plot in ["states", "control", "errors", "lyapunov", "phase"] {
        let svg = out_dir.join(format!("unstable_drift_{plot}.svg"));
        assert!(svg.exists(), "{}", svg.display());
        assert!(wrote.contains(&svg.display().to_string()), "{wrote}");
    }

    // The textbook law on the same system (as the file has it) converges.
    let out = cli(&[
        "simulate",
        "examples/baclns_failures/unstable_drift.toml",
        "-o",
        out_dir.to_str().unwrap(),
        "--method",
        "backstepping",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.starts_with("unstable_drift: backstepping law, closed loop, rk4"),
        "{stdout}"
    );
    assert!(stdout.contains("non-increasing: yes"), "{stdout}");
    // A bad method is a usage error.
    assert_eq!(
        cli(&["simulate", file.to_str().unwrap(), "--method", "lqr"])
            .status
            .code(),
        Some(2)
    );
}

/// Splits CSV text into its header and its rows of numbers.
fn parse_csv(csv: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = csv.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse::<f64>().unwrap_or_else(|e| panic!("{c}: {e}")))
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn csv_and_json_from_the_command_line_round_trip() {
    let dir = temp_dir("export");
    let d = dir.to_str().unwrap();
    let first = cli(&["simulate", "examples/pendulum.toml", "-o", d]);
    assert_eq!(first.status.code(), Some(0), "{}", text(&first.stderr));
    assert!(first.stderr.is_empty(), "{}", text(&first.stderr));
    let stdout = text(&first.stdout);
    for needle in [
        "pendulum: backstepping law, closed loop, rk4, dt = 0.001, t_final = 10, 10000 steps",
        "theta",
        "omega",
        "z1",
        "peak |tau|",
        "non-increasing: yes",
        "eigenvalues {-2.5 ± 0.866i}",
    ] {
        assert!(stdout.contains(needle), "{needle}: {stdout}");
    }
    let csv = std::fs::read_to_string(dir.join("pendulum.csv")).unwrap();
    let (header, rows) = parse_csv(&csv);
    assert_eq!(
        header,
        ["t", "theta", "omega", "u", "reference", "z1", "z2", "V"]
    );
    assert_eq!(rows.len(), 10_001);

    // The same run in process gives the same bits.
    let mut sys = load("examples/pendulum.toml");
    let traj = run(&mut sys, Method::Backstepping, false).unwrap();
    for (k, row) in rows.iter().enumerate().step_by(997) {
        let mut expected = vec![traj.t[k]];
        expected.extend_from_slice(traj.state(k));
        expected.extend([traj.u[k], traj.reference[k]]);
        expected.extend_from_slice(traj.errors(k));
        expected.push(traj.v[k]);
        assert!(
            row.iter()
                .zip(&expected)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "row {k}: {row:?} vs {expected:?}"
        );
    }

    // JSON: the same columns, the metrics, the law.
    let out = cli(&[
        "simulate",
        "examples/pendulum.toml",
        "-o",
        d,
        "--format",
        "json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("pendulum.json")).unwrap()).unwrap();
    assert_eq!(json["system"], "pendulum");
    assert_eq!(json["method"], "backstepping");
    assert!(json["law"].as_str().unwrap().starts_with("tau = "));
    let cols: Vec<&str> = json["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(cols, header);
    let data = json["data"].as_array().unwrap();
    for (j, col) in data.iter().enumerate() {
        let col = col.as_array().unwrap();
        assert_eq!(col.len(), rows.len());
        for (k, v) in col.iter().enumerate().step_by(101) {
            assert_eq!(
                v.as_f64().unwrap().to_bits(),
                rows[k][j].to_bits(),
                "column {j}, row {k}"
            );
        }
    }
    let m = &json["metrics"];
    assert_eq!(m["lyapunov"]["non_increasing"], true);
    assert!(m["states"]["theta"]["final_value"].as_f64().unwrap().abs() < 1e-6);

    // A rerun is byte-identical and leaves the files alone.
    let stamp = |f: &str| std::fs::metadata(dir.join(f)).unwrap().modified().unwrap();
    let before = (
        stamp("pendulum.csv"),
        stamp("pendulum_states.svg"),
        std::fs::read(dir.join("pendulum.csv")).unwrap(),
    );
    std::thread::sleep(std::time::Duration::from_millis(20));
    let again = cli(&["simulate", "examples/pendulum.toml", "-o", d]);
    assert_eq!(again.stdout, first.stdout);
    let after = (
        stamp("pendulum.csv"),
        stamp("pendulum_states.svg"),
        std::fs::read(dir.join("pendulum.csv")).unwrap(),
    );
    assert_eq!(before, after);
}

/// The stroke colors of the polylines of `svg` with at least `min_points` points, and its text.
fn inspect(name: &str, svg: &str, min_points: usize) -> (BTreeSet<String>, String) {
    let doc = roxmltree::Document::parse(svg)
        .unwrap_or_else(|e| panic!("{name}: not well-formed XML: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg", "{name}");
    let mut strokes = BTreeSet::new();
    let mut text = String::new();
    for node in doc.descendants() {
        match node.tag_name().name() {
            "polyline"
                if node
                    .attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .count()
                    >= min_points =>
            {
                strokes.insert(node.attribute("stroke").unwrap_or("").to_uppercase());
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

fn hex(i: usize) -> String {
    let c = color(i);
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

#[test]
fn the_command_line_plots_are_well_formed_with_a_path_per_series() {
    for (rel, name, plots, n) in [
        (
            "examples/pendulum.toml",
            "pendulum",
            vec!["states", "control", "errors", "lyapunov", "phase"],
            2,
        ),
        (
            "examples/jerk_tracking.toml",
            "jerk_tracking",
            vec!["states", "control", "errors", "lyapunov", "trajectory3d"],
            3,
        ),
    ] {
        let dir = temp_dir(name);
        let out = cli(&["simulate", rel, "-o", dir.to_str().unwrap(), "--open-loop"]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        assert!(text(&out.stdout).contains("open loop (u = 0)"));
        let mut written: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        written.sort();
        let mut expected: Vec<String> = plots.iter().map(|p| format!("{name}_{p}.svg")).collect();
        expected.push(format!("{name}.csv"));
        expected.sort();
        assert_eq!(written, expected);
        for p in plots {
            let svg = std::fs::read_to_string(dir.join(format!("{name}_{p}.svg"))).unwrap();
            let (strokes, text) = inspect(p, &svg, 50);
            let series = match p {
                "states" | "errors" => n,
                _ => 1,
            };
            for i in 0..series {
                assert!(
                    strokes.contains(&hex(i)),
                    "{name}_{p}.svg: no data path in {}: {strokes:?}",
                    hex(i)
                );
            }
            assert!(text.contains(name), "{name}_{p}.svg: {text}");
        }
    }
}
