//! The integrators against exact solutions, the BaCLNS update rule, and divergence.
#![cfg(feature = "sim")]

mod sim_support;

use baclns_codegen::internal::sim::{
    simulate, simulate_partial, ClosedLoop, Integrator, Metrics, SimError, SimOptions,
};
use sim_support::{double_integrator, exact, triple_integrator_tracking, Closures};

fn options(integrator: Integrator, t_final: f64, dt: f64, x0: &[f64]) -> SimOptions {
    SimOptions {
        t_final,
        dt,
        integrator,
        initial_state: x0.to_vec(),
        ..SimOptions::default()
    }
}

/// max_i |x_i(t_final) − exact_i|.
fn final_error(integrator: Integrator, dt: f64) -> f64 {
    let x0 = [1.0, -0.5];
    let run = simulate(&double_integrator(), &options(integrator, 2.0, dt, &x0)).unwrap();
    assert_eq!(*run.t.last().unwrap(), 2.0);
    let want = exact(2.0, &x0);
    run.final_state()
        .iter()
        .zip(want.iter())
        .fold(0.0, |m: f64, (a, b)| m.max((a - b).abs()))
}

#[test]
fn rk4_error_drops_sixteenfold_when_dt_halves() {
    let dts = [0.1, 0.05, 0.025, 0.0125];
    let errs: Vec<f64> = dts
        .iter()
        .map(|&dt| final_error(Integrator::Rk4, dt))
        .collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        println!("rk4 errors {:.3e} -> {:.3e}: ratio {ratio:.3}", w[0], w[1]);
        assert!(
            (ratio - 16.0).abs() <= 2.0,
            "ratio {ratio} for errors {errs:?}"
        );
    }
}

#[test]
fn euler_error_halves_when_dt_halves() {
    let dts = [0.01, 0.005, 0.0025];
    let errs: Vec<f64> = dts
        .iter()
        .map(|&dt| final_error(Integrator::Euler, dt))
        .collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (ratio - 2.0).abs() <= 0.2,
            "ratio {ratio} for errors {errs:?}"
        );
    }
}

#[test]
fn dopri5_honours_its_tolerances_at_every_output() {
    let x0 = [1.0, -0.5];
    let mut previous = f64::INFINITY;
    for (rtol, atol) in [(1e-4, 1e-7), (1e-6, 1e-9), (1e-9, 1e-12), (1e-11, 1e-14)] {
        let o = SimOptions {
            rtol,
            atol,
            ..options(Integrator::Dopri5, 5.0, 0.01, &x0)
        };
        let run = simulate(&double_integrator(), &o).unwrap();
        assert_eq!(run.len(), 501);
        // The worst error at any output, in units of the local tolerance scale
        // atol + rtol·|x|. A global error of a few local tolerances is what error-per-step
        // control delivers on a contracting problem.
        let mut worst: f64 = 0.0;
        let mut worst_abs: f64 = 0.0;
        for k in 0..run.len() {
            let want = exact(run.t[k], &x0);
            for (a, b) in run.state(k).iter().zip(want.iter()) {
                worst = worst.max((a - b).abs() / (atol + rtol * b.abs()));
                worst_abs = worst_abs.max((a - b).abs());
            }
        }
        println!(
            "dopri5 rtol {rtol:e}: {} steps, {} rejected, worst error {worst_abs:.2e} = {worst:.2} tolerances",
            run.stats.steps, run.stats.rejected
        );
        assert!(worst <= 10.0, "rtol {rtol}: error {worst} tolerances");
        assert!(
            worst_abs < previous,
            "tighter tolerances must not be less accurate"
        );
        previous = worst_abs;
        if rtol >= 1e-6 {
            // The steps are the method's, not the output grid's.
            assert!(run.stats.steps < 200, "{} steps", run.stats.steps);
        }
    }
}

#[test]
fn euler_reproduces_the_baclns_update_by_hand() {
    // x_{k+1} = x_k + dt·f(x_k, u(x_k)) with u = −7 x1 − 5 x2, dt = 0.1, x0 = (1, 0):
    //   u0 = −7,                       x1 = (1, 0 + 0.1·(−7))         = (1, −0.7)
    //   u1 = −7 + 3.5 = −3.5,          x2 = (1 − 0.07, −0.7 − 0.35)   = (0.93, −1.05)
    //   u2 = −6.51 + 5.25 = −1.26
    let run = simulate(
        &double_integrator(),
        &options(Integrator::Euler, 0.2, 0.1, &[1.0, 0.0]),
    )
    .unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * (1.0 + b.abs());
    assert_eq!(run.t, [0.0, 0.1, 0.2]);
    for (got, want) in run.x.iter().zip([1.0, 0.0, 1.0, -0.7, 0.93, -1.05]) {
        assert!(close(*got, want), "{:?}", run.x);
    }
    for (got, want) in run.u.iter().zip([-7.0, -3.5, -1.26]) {
        assert!(close(*got, want), "{:?}", run.u);
    }
    assert_eq!(run.stats.steps, 2);
}

#[test]
fn euler_evaluates_at_t_k_equal_k_dt() {
    // The same loop with a time-varying plant ẋ2 = u + t: step 1 now adds dt·t1 = 0.01:
    //   x2 = (0.93, −0.7 + 0.1·(−3.5 + 0.1)) = (0.93, −1.04).
    let sys = Closures {
        n: 2,
        control: |_t: f64, x: &[f64]| -7.0 * x[0] - 5.0 * x[1],
        dynamics: |t: f64, x: &[f64], u: f64, dx: &mut [f64]| {
            dx[0] = x[1];
            dx[1] = u + t;
        },
        errors: |_t: f64, x: &[f64], z: &mut [f64]| z.copy_from_slice(x),
        reference: |_| 0.0,
        names: vec!["x1".into(), "x2".into()],
    };
    let run = simulate(&sys, &options(Integrator::Euler, 0.2, 0.1, &[1.0, 0.0])).unwrap();
    let last = run.state(2);
    assert!(
        (last[0] - 0.93).abs() < 1e-15 && (last[1] + 1.04).abs() < 1e-15,
        "{last:?}"
    );
}

#[test]
fn closed_loops_converge_and_v_decreases_for_every_integrator() {
    for integrator in Integrator::ALL {
        let run = simulate(
            &double_integrator(),
            &options(integrator, 10.0, 0.001, &[0.5, 0.0]),
        )
        .unwrap();
        assert_eq!(run.len(), 10_001);
        let m = Metrics::compute(&run);
        assert!(m.lyapunov.non_increasing, "{integrator}: {:?}", m.lyapunov);
        assert!(m.z1.final_value.abs() < 1e-7, "{integrator}");
        assert!(m.states[0].settling_time > 1.0 && m.states[0].settling_time < 4.0);

        let track = simulate(
            &triple_integrator_tracking(),
            &options(integrator, 10.0, 0.001, &[1.0, 0.0, 0.0]),
        )
        .unwrap();
        let m = Metrics::compute(&track);
        assert!(m.lyapunov.non_increasing, "{integrator}: {:?}", m.lyapunov);
        assert!(
            m.z1.final_value.abs() < 1e-3,
            "{integrator}: {}",
            m.z1.final_value
        );
        // The state follows the reference, so its own final value is the reference's.
        assert!((track.final_state()[0] - 0.5 * 10f64.sin()).abs() < 1e-3);
    }
}

#[test]
fn open_loop_applies_no_control() {
    // ẋ1 = x2, ẋ2 = 0: x1 = 1 + 0.5 t exactly (RK4 integrates it without error).
    let o = SimOptions {
        open_loop: true,
        ..options(Integrator::Rk4, 2.0, 0.01, &[1.0, 0.5])
    };
    let run = simulate(&double_integrator(), &o).unwrap();
    assert!(run.u.iter().all(|&u| u == 0.0));
    assert_eq!(run.stats.control_evals, 0);
    assert!((run.final_state()[0] - 2.0).abs() < 1e-12);
    assert!(!Metrics::compute(&run).lyapunov.non_increasing);
}

#[test]
fn the_output_grid_ends_at_t_final_and_honours_output_every() {
    let sys = double_integrator();
    let run = simulate(&sys, &options(Integrator::Rk4, 1.05, 0.1, &[1.0, 0.0])).unwrap();
    assert_eq!(run.len(), 12);
    assert_eq!(run.t[10], 1.0);
    assert_eq!(run.t[11], 1.05);
    for integrator in Integrator::ALL {
        let o = SimOptions {
            output_every: 3,
            ..options(integrator, 1.0, 0.1, &[1.0, 0.0])
        };
        let run = simulate(&sys, &o).unwrap();
        let want = [0.0, 0.30000000000000004, 0.6000000000000001, 0.9, 1.0];
        assert_eq!(run.t, want, "{integrator}");
        assert_eq!(run.x.len(), 10);
    }
    // Every output stride gives the same states at the common samples.
    let all = simulate(&sys, &options(Integrator::Rk4, 1.0, 0.1, &[1.0, 0.0])).unwrap();
    let o = SimOptions {
        output_every: 3,
        ..options(Integrator::Rk4, 1.0, 0.1, &[1.0, 0.0])
    };
    let some = simulate(&sys, &o).unwrap();
    assert_eq!(some.state(1), all.state(3));
    assert_eq!(some.final_state(), all.final_state());
}

#[test]
fn runs_through_a_trait_object_and_are_deterministic() {
    let sys = double_integrator();
    let dynamic: &dyn ClosedLoop = &sys;
    for integrator in Integrator::ALL {
        let o = options(integrator, 3.0, 0.01, &[0.3, -0.2]);
        let a = simulate(dynamic, &o).unwrap();
        let b = simulate(&sys, &o).unwrap();
        assert_eq!(a, b);
    }
}

#[test]
fn the_state_matrix_view_is_n_by_len() {
    let run = simulate(
        &double_integrator(),
        &options(Integrator::Rk4, 1.0, 0.5, &[1.0, 0.0]),
    )
    .unwrap();
    let m = run.states();
    assert_eq!((m.nrows(), m.ncols()), (2, 3));
    assert_eq!(m[(1, 2)], run.state(2)[1]);
    assert_eq!(run.error_matrix().column(0).as_slice(), run.errors(0));
}

/// ẋ = g(t, x) with n = 1, u unused.
fn scalar(f: fn(f64, f64) -> f64) -> impl ClosedLoop {
    Closures {
        n: 1,
        control: |_t: f64, _x: &[f64]| 0.0,
        dynamics: move |t: f64, x: &[f64], _u: f64, dx: &mut [f64]| dx[0] = f(t, x[0]),
        errors: |_t: f64, x: &[f64], z: &mut [f64]| z[0] = x[0],
        reference: |_| 0.0,
        names: vec!["q".into()],
    }
}

fn diverged_at(
    r: Result<baclns_codegen::internal::sim::Trajectory, SimError>,
) -> (f64, String, f64) {
    match r {
        Err(SimError::Diverged {
            t, state, value, ..
        }) => (t, state, value),
        other => panic!("expected a divergence, got {other:?}"),
    }
}

#[test]
fn exponential_growth_is_reported_when_it_passes_the_limit() {
    // x = e^t passes 1e6 at t = ln 1e6 ≈ 13.8155.
    for integrator in Integrator::ALL {
        let r = simulate(&scalar(|_, x| x), &options(integrator, 20.0, 0.001, &[1.0]));
        let (t, state, value) = diverged_at(r);
        assert_eq!(state, "q");
        assert!(value > 1e6 && value < 2e6, "{integrator}: {value}");
        assert!((13.81..13.9).contains(&t), "{integrator}: t = {t}");
    }
}

#[test]
fn finite_time_blow_up_is_an_error_not_a_panic() {
    // ẋ = x², x(0) = 1: x = 1 / (1 − t) blows up at t = 1.
    for integrator in Integrator::ALL {
        let r = simulate(
            &scalar(|_, x| x * x),
            &options(integrator, 2.0, 0.001, &[1.0]),
        );
        let (t, _, _) = diverged_at(r);
        assert!((0.99..1.05).contains(&t), "{integrator}: t = {t}");
    }
    let e = simulate(
        &scalar(|_, x| x * x),
        &options(Integrator::Rk4, 2.0, 0.001, &[1.0]),
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("the simulation diverged at t = 1.0"), "{e}");
    assert!(e.contains("state q = "), "{e}");
}

#[test]
fn a_diverged_run_keeps_its_samples_up_to_the_divergence() {
    // x = e^t passes 1e6 at t ≈ 13.8155; output every 10th point of dt = 0.001.
    for integrator in Integrator::ALL {
        let o = SimOptions {
            output_every: 10,
            ..options(integrator, 20.0, 0.001, &[1.0])
        };
        let stopped = simulate_partial(&scalar(|_, x| x), &o).unwrap_err();
        let SimError::Diverged { t, .. } = stopped.error else {
            panic!("{integrator}: {:?}", stopped.error);
        };
        let partial = stopped.partial.expect("samples before the divergence");
        let last = *partial.t.last().unwrap();
        assert_eq!(partial.t[0], 0.0);
        // Within a fixed step's output spacing (dopri5: within its last step).
        assert!(last < t && last > t - 0.5, "{integrator}: {last} vs {t}");
        if integrator != Integrator::Dopri5 {
            assert!(last > t - 0.011, "{integrator}: {last} vs {t}");
        }
        let x = partial.final_state()[0];
        assert!(x <= 1e6 && x > 0.5e6, "{integrator}: {x}");
        assert_eq!(partial.len(), partial.v.len());
        assert!(partial.stats.steps > 0 && partial.stats.dynamics_evals > 0);
        assert!(!Metrics::compute(&partial).lyapunov.non_increasing);
    }
    // Stopped before the first sample: nothing to keep.
    let o = SimOptions {
        dt: -1.0,
        ..options(Integrator::Rk4, 1.0, 0.1, &[1.0])
    };
    assert_eq!(
        simulate_partial(&scalar(|_, x| x), &o).unwrap_err().partial,
        None
    );
    let o = options(Integrator::Rk4, 1.0, 0.1, &[2e6]);
    assert_eq!(
        simulate_partial(&scalar(|_, x| x), &o).unwrap_err().partial,
        None
    );
}

#[test]
fn nan_from_the_plant_is_a_divergence() {
    // sqrt of a negative number from t = 0.5 on.
    for integrator in Integrator::ALL {
        let r = simulate(
            &scalar(|t, x| -x + (0.5 - t).sqrt()),
            &options(integrator, 1.0, 0.01, &[1.0]),
        );
        let (t, state, value) = diverged_at(r);
        assert!(value.is_nan() && state == "q");
        assert!((0.49..=0.53).contains(&t), "{integrator}: t = {t}");
    }
}

#[test]
fn a_nan_control_is_blamed_on_the_control() {
    let sys = Closures {
        n: 1,
        control: |t: f64, x: &[f64]| if t < 0.3 { -x[0] } else { f64::NAN },
        dynamics: |_t: f64, _x: &[f64], u: f64, dx: &mut [f64]| dx[0] = u,
        errors: |_t: f64, x: &[f64], z: &mut [f64]| z[0] = x[0],
        reference: |_| 0.0,
        names: vec!["q".into()],
    };
    for integrator in [Integrator::Rk4, Integrator::Euler] {
        match simulate(&sys, &options(integrator, 1.0, 0.01, &[1.0])) {
            Err(SimError::NonFinite { t, quantity, value }) => {
                assert_eq!(quantity, "u");
                assert!(value.is_nan());
                assert!((0.29..=0.31).contains(&t), "{integrator}: t = {t}");
            }
            other => panic!("{integrator}: {other:?}"),
        }
    }
    // Dopri5 shrinks its steps against t = 0.3 until it cannot, then blames the law too.
    match simulate(&sys, &options(Integrator::Dopri5, 1.0, 0.01, &[1.0])) {
        Err(SimError::NonFinite { t, quantity, .. }) => {
            assert_eq!(quantity, "u");
            assert!((0.29..=0.31).contains(&t), "dopri5: t = {t}");
        }
        other => panic!("dopri5: {other:?}"),
    }
}

#[test]
fn bad_options_name_their_key() {
    let sys = double_integrator();
    let cases = [
        (
            SimOptions {
                dt: 0.0,
                ..SimOptions::default()
            },
            "simulation.dt: must be a finite number > 0, got 0",
        ),
        (
            SimOptions {
                t_final: f64::NAN,
                ..SimOptions::default()
            },
            "simulation.t_final: must be a finite number > 0, got NaN",
        ),
        (
            SimOptions {
                initial_state: vec![1.0, 2.0, 3.0],
                ..SimOptions::default()
            },
            "simulation.initial_state: has 3 entries, but the system has 2 states",
        ),
        (
            SimOptions {
                initial_state: vec![1.0, f64::INFINITY],
                ..SimOptions::default()
            },
            "simulation.initial_state: entry 2 is inf, not a finite number",
        ),
        (
            SimOptions {
                dt: 1e-12,
                ..SimOptions::default()
            },
            "simulation.dt: t_final / dt would store",
        ),
    ];
    for (o, want) in cases {
        let e = simulate(&sys, &o).unwrap_err().to_string();
        assert!(e.starts_with(want), "{e}");
    }
    assert_eq!("dopri5".parse::<Integrator>().unwrap(), Integrator::Dopri5);
    assert_eq!(
        "ode45".parse::<Integrator>().unwrap_err().to_string(),
        "unknown integrator `ode45`, expected one of rk4, dopri5, euler"
    );
}

#[test]
fn default_initial_state_is_zero() {
    let run = simulate(
        &double_integrator(),
        &options(Integrator::Rk4, 1.0, 0.1, &[]),
    )
    .unwrap();
    assert!(run.x.iter().all(|&x| x == 0.0));
    assert!(run.v.iter().all(|&v| v == 0.0));
}

/// `inner` with its stage cost declared as `stage_ops` operations.
struct Heavy<C> {
    inner: C,
    stage_ops: usize,
}

impl<C: ClosedLoop> ClosedLoop for Heavy<C> {
    fn n(&self) -> usize {
        self.inner.n()
    }
    fn control(&self, t: f64, x: &[f64]) -> f64 {
        self.inner.control(t, x)
    }
    fn dynamics(&self, t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        self.inner.dynamics(t, x, u, dx)
    }
    fn reference(&self, t: f64) -> f64 {
        self.inner.reference(t)
    }
    fn errors(&self, t: f64, x: &[f64], z: &mut [f64]) {
        self.inner.errors(t, x, z)
    }
    fn stage_ops(&self) -> usize {
        self.stage_ops
    }
}

/// `ẋ_i = -x_i` with `n` states, in open loop.
fn decay(n: usize) -> impl ClosedLoop {
    Closures {
        n,
        control: |_t: f64, _x: &[f64]| 0.0,
        dynamics: |_t: f64, x: &[f64], _u: f64, dx: &mut [f64]| {
            for (d, &xi) in dx.iter_mut().zip(x) {
                *d = -xi;
            }
        },
        errors: |_t: f64, x: &[f64], z: &mut [f64]| z.copy_from_slice(x),
        reference: |_| 0.0,
        names: (1..=n).map(|i| format!("x{i}")).collect(),
    }
}

/// The storage bound counts the values of a sample (`2n + 4` of them), so it refuses at
/// n = 32 a run that stores far fewer samples than the old bound of 50 M samples allowed.
#[test]
fn storage_bound_counts_every_stored_column_and_refuses_up_front() {
    let o = options(Integrator::Rk4, 10.0, 1e-5, &[]);
    match simulate(&decay(32), &o) {
        Err(SimError::InvalidOption { key, message }) => {
            assert_eq!(key, "simulation.dt");
            assert!(
                message.contains("samples of 68 values") && message.contains("raise simulation.dt"),
                "{message}"
            );
        }
        other => panic!("expected a refusal, got {:?}", other.map(|r| r.len())),
    }
}

/// Fixed-step work is steps × the programs' size, checked before the run starts.
#[test]
fn fixed_step_work_bound_scales_with_program_size() {
    let o = options(Integrator::Rk4, 10.0, 0.001, &[1.0, 0.0]);
    let light = Heavy {
        inner: double_integrator(),
        stage_ops: 1_000,
    };
    assert!(simulate(&light, &o).is_ok());
    let heavy = Heavy {
        inner: double_integrator(),
        stage_ops: 1_000_000,
    };
    match simulate(&heavy, &o) {
        Err(SimError::InvalidOption { key, message }) => {
            assert_eq!(key, "simulation.dt");
            assert!(message.contains("operations"), "{message}");
        }
        other => panic!("expected a refusal, got {:?}", other.map(|r| r.len())),
    }
}

/// Dopri5's step budget shrinks with the size of its programs, and the error names the
/// keys to change.
#[test]
fn dopri5_step_budget_follows_the_work_bound() {
    let o = options(Integrator::Dopri5, 10.0, 0.01, &[1.0, 0.0]);
    let heavy = Heavy {
        inner: double_integrator(),
        stage_ops: 1_000_000_000,
    };
    match simulate(&heavy, &o) {
        Err(e @ SimError::TooManySteps { steps: 1, .. }) => {
            let text = e.to_string();
            assert!(text.contains("simulation.rtol"), "{text}");
        }
        other => panic!("expected too many steps, got {:?}", other.map(|r| r.len())),
    }
}

/// The zero-order hold against the exact sampled map `x⁺ = (Φ + Γ K) x` of the double
/// integrator, for every integrator, with `u` constant between ticks.
#[test]
fn a_sampled_run_holds_u_and_follows_the_exact_zero_order_hold_map() {
    use baclns_codegen::internal::design::sampled::LinearLoop;
    use nalgebra::{DMatrix, DVector};
    let (k1, k2) = (2.0, 3.0);
    let linear = LinearLoop {
        a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
        b: DVector::from_row_slice(&[0.0, 1.0]),
        k: DVector::from_row_slice(&[-(1.0 + k1 * k2), -(k1 + k2)]),
    };
    let (ts, dt) = (0.1, 0.01);
    let map = linear.sampled(ts);
    let x0 = [1.0, -0.5];
    for (integrator, tol) in [
        (Integrator::Rk4, 1e-12),
        (Integrator::Dopri5, 1e-8),
        (Integrator::Euler, 5e-2),
    ] {
        let mut o = options(integrator, 2.0, dt, &x0);
        o.sample_period = Some(ts);
        let run = simulate(&double_integrator(), &o).unwrap();
        let mut x = DVector::from_column_slice(&x0);
        for tick in 0..20 {
            let k = tick * 10;
            let u = run.u[k];
            // Held over the period: every sample of the period has the tick's u.
            for j in k..k + 10 {
                assert_eq!(
                    run.u[j], u,
                    "{integrator:?}: u changes inside period {tick}"
                );
            }
            assert!((u - linear.k.dot(&x)).abs() <= tol * 10.0, "{integrator:?}");
            for i in 0..2 {
                assert!(
                    (run.state(k)[i] - x[i]).abs() <= tol,
                    "{integrator:?}: tick {tick}, x{}: {} vs {}",
                    i + 1,
                    run.state(k)[i],
                    x[i]
                );
            }
            x = &map * x;
        }
    }
}
