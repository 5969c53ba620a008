//! Hand-built systems and helpers shared by the code generation tests.
//!
//! The parser is not in this branch yet, so the systems are built with the `Pool`
//! constructors. Each owns its pool; `input()` borrows it as a `CodegenInput`.
#![allow(dead_code)]

use baclns_codegen::internal::codegen::Header;
use baclns_codegen::internal::expr::{ExprId, Func, Node, Pool, SymId};
use baclns_codegen::internal::program::{lower_law, Construction, LawSpec, Lowered, Slot};
use num_traits::ToPrimitive;

pub mod harness;

/// A system with everything the lowering (`LawSpec`) needs.
#[derive(Clone)]
pub struct System {
    pub pool: Pool,
    pub name: String,
    pub description: Option<String>,
    /// The law as the header prints it, without `u =`.
    pub law_text: String,
    pub states: Vec<String>,
    pub input: String,
    pub parameters: Vec<(String, f64)>,
    pub gains: Vec<f64>,
    pub time: bool,
    pub reference: bool,
    pub control: ExprId,
    pub dynamics: Vec<ExprId>,
    pub control_expanded: Option<ExprId>,
    /// Alternative (expanded) forms of the plant equations, as `CodegenInput` takes them.
    pub dynamics_expanded: Vec<Option<ExprId>>,
    /// The Taylor-mode form of the law, offered to the lowering selection.
    pub control_taylor: Option<ExprId>,
    /// Why the law has no symbolic form, when it has none.
    pub symbolic_unavailable: Option<String>,
    /// The design method named in the header comment.
    pub method: String,
    /// The system file named in the header comment.
    pub source_file: String,
    /// The SHA-256 of the system file (zeros for the hand-built systems).
    pub source_sha256: String,
    /// The SPDX license of the generated files.
    pub license: Option<String>,
    /// `[controller] input_limits`: the clamp applied to the law's `u`.
    pub input_limits: Option<(f64, f64)>,
    /// The header's deployment notes (assumptions, sampled-data analysis).
    pub deployment_notes: Vec<String>,
    /// `[controller] reference_filter` bandwidth.
    pub reference_filter: Option<f64>,
    /// The range random test states are drawn from, per state: `[-1, 1]`, or a range of
    /// width 2 on the allowed side of an `[controller] assume` bound (a law with
    /// `sqrt(w)` is tested where `w > 0`).
    pub state_ranges: Vec<(f64, f64)>,
}

impl System {
    pub fn sym(&self, name: &str) -> SymId {
        self.pool
            .lookup_symbol(name)
            .unwrap_or_else(|| panic!("no symbol {name}"))
    }

    pub fn gain_names(&self) -> Vec<String> {
        (1..=self.gains.len()).map(|i| format!("k{i}")).collect()
    }

    /// The header of the files generated from this system.
    pub fn header(&self) -> Header {
        Header {
            name: self.name.clone(),
            description: self.description.clone(),
            source_file: self.source_file.clone(),
            source_sha256: self.source_sha256.clone(),
            license: self.license.clone(),
            method: self.method.clone(),
            law_text: Some(self.law_text.clone()),
            law_nodes: self.pool.dag_size(&[self.control]),
            deployment_notes: self.deployment_notes.clone(),
        }
    }

    pub fn input(&self) -> LawSpec<'_> {
        let sym = |n: &str| self.sym(n);
        LawSpec {
            pool: &self.pool,
            reference_filter: self.reference_filter,
            setpoint: None,
            states: self.states.iter().map(|s| (s.clone(), sym(s))).collect(),
            input: (self.input.clone(), sym(&self.input)),
            parameters: self
                .parameters
                .iter()
                .map(|(n, v)| (n.clone(), sym(n), *v))
                .collect(),
            gains: self
                .gain_names()
                .iter()
                .zip(&self.gains)
                .map(|(n, v)| (n.clone(), sym(n), *v))
                .collect(),
            time: self
                .pool
                .lookup_symbol("t")
                .unwrap_or_else(|| sym(&self.input)),
            uses_time: self.time,
            reference: self.reference.then(|| {
                (0..=self.states.len())
                    .map(|j| sym(&format!("yr{j}")))
                    .collect()
            }),
            control: self.control,
            control_expanded: self.control_expanded,
            dynamics: self.dynamics.clone(),
            dynamics_expanded: self.dynamics_expanded.clone(),
            control_taylor: self.control_taylor,
            symbolic_unavailable: self.symbolic_unavailable.clone(),
            errors: Vec::new(),
            reference_signal: None,
            input_limits: self.input_limits,
            adaptation: None,
        }
    }

    /// The law and the plant lowered with `construction`.
    pub fn lowered_with(&self, construction: Construction) -> Lowered {
        lower_law(&self.input(), construction).expect("the test system lowers")
    }

    /// The law and the plant lowered with the automatic choice.
    pub fn lowered(&self) -> Lowered {
        self.lowered_with(Construction::Auto)
    }

    /// The value of every slot: `t`, states, `yr`, the input, parameters, gains.
    pub fn slot_value(&self, slot: Slot, case: &Case) -> f64 {
        match slot {
            Slot::Time => case.t,
            Slot::State(i) => case.x[i],
            Slot::Reference(j) => case.yr[j],
            Slot::Input => case.u,
            Slot::Param(i) => case.params[i],
            Slot::Gain(i) => case.params[self.parameters.len() + i],
            Slot::Estimate(_) | Slot::AdaptationGain(_) => {
                panic!("the test systems here are not adaptive")
            }
        }
    }

    /// Random cases (deterministic): states, reference and input in [-1, 1], parameters
    /// and gains within ±20 % of nominal.
    pub fn cases(&self, count: usize, seed: u64) -> Vec<Case> {
        let mut rng = Rng(seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407));
        let n = self.states.len();
        (0..count)
            .map(|_| Case {
                t: rng.range(0.0, 10.0),
                x: (0..n)
                    .map(|i| {
                        let (lo, hi) = self.state_ranges.get(i).copied().unwrap_or((-1.0, 1.0));
                        rng.range(lo, hi)
                    })
                    .collect(),
                yr: (0..=n).map(|_| rng.range(-1.0, 1.0)).collect(),
                u: rng.range(-1.0, 1.0),
                params: self
                    .parameters
                    .iter()
                    .map(|p| p.1)
                    .chain(self.gains.iter().copied())
                    .map(|v| v * rng.range(0.8, 1.2))
                    .collect(),
            })
            .collect()
    }

    /// The reference values of the law and the plant at `case`, by direct evaluation of
    /// the canonical expressions (independent of the lowering).
    pub fn reference_values(&self, case: &Case) -> (f64, Vec<f64>) {
        let mut env: Vec<(SymId, f64)> = Vec::new();
        if self.time {
            env.push((self.sym("t"), case.t));
        }
        for (i, s) in self.states.iter().enumerate() {
            env.push((self.sym(s), case.x[i]));
        }
        if self.reference {
            for j in 0..=self.states.len() {
                env.push((self.sym(&format!("yr{j}")), case.yr[j]));
            }
        }
        env.push((self.sym(&self.input), case.u));
        for (i, p) in self.parameters.iter().enumerate() {
            env.push((self.sym(&p.0), case.params[i]));
        }
        for (i, g) in self.gain_names().iter().enumerate() {
            env.push((self.sym(g), case.params[self.parameters.len() + i]));
        }
        let u = eval(&self.pool, self.control, &env);
        let dx = self
            .dynamics
            .iter()
            .map(|&d| eval(&self.pool, d, &env))
            .collect();
        (u, dx)
    }
}

/// One evaluation point.
#[derive(Clone, Debug)]
pub struct Case {
    pub t: f64,
    pub x: Vec<f64>,
    pub yr: Vec<f64>,
    pub u: f64,
    /// Parameters in file order, then gains.
    pub params: Vec<f64>,
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        // xorshift64*
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        (x.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// Direct evaluation of a canonical expression in `f64`, children first.
pub fn eval(pool: &Pool, root: ExprId, env: &[(SymId, f64)]) -> f64 {
    let order = pool.reachable(&[root]);
    let mut val: std::collections::BTreeMap<ExprId, f64> = std::collections::BTreeMap::new();
    for id in order {
        let v = match &pool[id] {
            Node::Num(r) => r.to_f64().unwrap(),
            Node::Pi => std::f64::consts::PI,
            Node::Sym(s) => {
                env.iter()
                    .find(|(k, _)| k == s)
                    .unwrap_or_else(|| panic!("unbound {}", pool.name(*s)))
                    .1
            }
            Node::Add(xs) => xs.iter().map(|x| val[x]).sum(),
            Node::Mul(xs) => xs.iter().map(|x| val[x]).product(),
            Node::Pow(b, e) => val[b].powf(val[e]),
            Node::Call(f, xs) => {
                let a = val[&xs[0]];
                match f {
                    Func::Sin => a.sin(),
                    Func::Cos => a.cos(),
                    Func::Tan => a.tan(),
                    Func::Asin => a.asin(),
                    Func::Acos => a.acos(),
                    Func::Atan => a.atan(),
                    Func::Sinh => a.sinh(),
                    Func::Cosh => a.cosh(),
                    Func::Tanh => a.tanh(),
                    Func::Exp => a.exp(),
                    Func::Log => a.ln(),
                    Func::Abs => a.abs(),
                    Func::Sign => {
                        if a > 0.0 {
                            1.0
                        } else if a < 0.0 {
                            -1.0
                        } else {
                            a
                        }
                    }
                    Func::Atan2 => a.atan2(val[&xs[1]]),
                    Func::Min => a.min(val[&xs[1]]),
                    Func::Max => a.max(val[&xs[1]]),
                }
            }
        };
        val.insert(id, v);
    }
    val[&root]
}

/// Whether `a` and `b` agree to `tol`, relative to the larger magnitude (and to 1, so
/// values near zero compare absolutely).
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0)
}

/// An example system file, loaded, derived and bridged exactly as the CLI does
/// (`CodegenInput::from_law`), with its pool moved into a [`System`].
pub fn example(path: &std::path::Path) -> System {
    let sys = baclns_codegen::internal::system::System::from_file(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    derived(sys)
}

/// A system file's contents, loaded as if read from `path`, derived and bridged as
/// [`example`] does.
pub fn from_source(src: &str, path: &std::path::Path) -> System {
    let sys = baclns_codegen::internal::system::System::from_str(src, path)
        .unwrap_or_else(|e| panic!("{}: {e}\n{src}", path.display()));
    derived(sys)
}

/// Derives `sys` and moves it, with its law bridged as the library bridges it
/// (`internal::spec`), into a [`System`].
fn derived(mut sys: baclns_codegen::internal::system::System) -> System {
    let path = sys.file.clone();
    let law = baclns_codegen::internal::design::derive(&mut sys)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = baclns_codegen::internal::header(&sys, &law);
    let spec = baclns_codegen::internal::spec(&sys, &law);
    assert!(
        spec.gains
            .iter()
            .enumerate()
            .all(|(i, g)| g.0 == format!("k{}", i + 1)),
        "gains are named k1..kn"
    );
    let built = System {
        name: header.name.clone(),
        description: header.description.clone(),
        law_text: header.law_text.clone().unwrap_or_default(),
        states: spec.states.iter().map(|s| s.0.clone()).collect(),
        input: spec.input.0.clone(),
        parameters: spec.parameters.iter().map(|p| (p.0.clone(), p.2)).collect(),
        gains: spec.gains.iter().map(|g| g.2).collect(),
        time: spec.uses_time,
        reference: spec.reference.is_some(),
        control: spec.control,
        control_expanded: spec.control_expanded,
        dynamics: spec.dynamics.clone(),
        dynamics_expanded: spec.dynamics_expanded.clone(),
        control_taylor: spec.control_taylor,
        symbolic_unavailable: spec.symbolic_unavailable.clone(),
        method: header.method.clone(),
        source_file: header.source_file.clone(),
        source_sha256: header.source_sha256.clone(),
        license: header.license.clone(),
        input_limits: spec.input_limits,
        deployment_notes: header.deployment_notes.clone(),
        reference_filter: spec.reference_filter,
        state_ranges: sys
            .states
            .iter()
            .map(|st| {
                let mut range = (-1.0, 1.0);
                for a in sys.assumptions.iter().filter(|a| a.sym == st.sym) {
                    use baclns_codegen::internal::system::Comparison;
                    range = match a.op {
                        Comparison::Greater | Comparison::GreaterEq => {
                            (a.bound + 0.1, a.bound + 2.1)
                        }
                        Comparison::Less | Comparison::LessEq => (a.bound - 2.1, a.bound - 0.1),
                    };
                }
                range
            })
            .collect(),
        pool: baclns_codegen::internal::expr::Pool::new(),
    };
    drop(spec);
    System {
        pool: sys.pool,
        ..built
    }
}

/// Every top-level example system file (`examples/*.toml`), in name order.
pub fn example_files() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// Every example, loaded by its path relative to the crate root (the tests' working
/// directory), so headers name `examples/NAME.toml` as the CLI does when run from there.
pub fn examples() -> Vec<System> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    example_files()
        .iter()
        .map(|p| example(p.strip_prefix(root).unwrap()))
        .collect()
}

/// Systems whose states and parameters are every reserved word of every target (those the
/// system-file format accepts as names), plus names that start with underscores and the
/// names the generated code of each system defines for itself: chains of up to 32 states
/// `x_i' = x_(i+1)`, `x_n' = u`, then one system with every such word as a parameter.
pub fn reserved_word_systems() -> Vec<System> {
    use baclns_codegen::internal::codegen::ident;
    let path = std::path::Path::new("tests/systems/reserved_words.toml");
    let accepted =
        |src: &str| baclns_codegen::internal::system::System::from_str(src, path).is_ok();
    let mut words: Vec<String> = ident::all_reserved()
        .iter()
        .map(|w| w.to_string())
        .collect();
    words.extend(["_", "_1", "__x", "_Foo", "_tmp0", "tmp0", "v_"].map(String::from));
    let mut systems = Vec::new();
    let mut states: Vec<String> = Vec::new();
    let mut chunks: Vec<Vec<String>> = Vec::new();
    for w in &words {
        let one = format!(
            "name = \"probe\"\nstates = [\"{w}\"]\ninput = \"u\"\n[dynamics]\n{w} = \"u\"\n[controller]\ngains = [1.0]\n"
        );
        if accepted(&one) {
            states.push(w.clone());
        }
    }
    for chunk in states.chunks(32) {
        chunks.push(chunk.to_vec());
    }
    for (k, chunk) in chunks.iter().enumerate() {
        let name = format!("reserved_{k}");
        // The names this system's own code defines are states too.
        let mut chunk = chunk.clone();
        if k == 0 {
            chunk.truncate(32 - 4);
            let upper = name.to_uppercase();
            chunk.extend([
                format!("{upper}_N"),
                format!("{upper}_PARAMS_DEFAULT"),
                format!("{name}_control"),
                format!("{name}_params"),
            ]);
        }
        let list: Vec<String> = chunk.iter().map(|s| format!("\"{s}\"")).collect();
        let mut src = format!(
            "name = \"{name}\"\nstates = [{}]\ninput = \"u\"\n\n[dynamics]\n",
            list.join(", ")
        );
        for (i, s) in chunk.iter().enumerate() {
            let rhs = chunk.get(i + 1).cloned().unwrap_or_else(|| "u".into());
            src.push_str(&format!("{s} = \"{rhs}\"\n"));
        }
        let gains: Vec<&str> = chunk.iter().map(|_| "1.0").collect();
        src.push_str(&format!("\n[controller]\ngains = [{}]\n", gains.join(", ")));
        systems.push(from_source(&src, path));
    }
    let params: Vec<&String> = words
        .iter()
        .filter(|w| {
            accepted(&format!(
                "name = \"probe\"\nstates = [\"y\"]\ninput = \"v\"\n[parameters]\n{w} = 0.5\n[dynamics]\ny = \"{w}*v\"\n[controller]\ngains = [1.0]\n"
            ))
        })
        .collect();
    let mut src = String::from(
        "name = \"reserved_params\"\nstates = [\"y\"]\ninput = \"v\"\n\n[parameters]\n",
    );
    for w in &params {
        src.push_str(&format!("{w} = 0.001\n"));
    }
    let sum: Vec<&str> = params.iter().map(|w| w.as_str()).collect();
    src.push_str(&format!(
        "\n[dynamics]\ny = \"({})*y + v\"\n\n[controller]\ngains = [1.0]\n",
        sum.join(" + ")
    ));
    systems.push(from_source(&src, path));
    systems
}

/// The pendulum of the spec: states theta, omega; input tau; parameters m, l, b, g.
pub fn pendulum() -> System {
    let mut p = Pool::new();
    let (theta, omega, tau) = (p.var("theta"), p.var("omega"), p.var("tau"));
    let (m, l, b, g) = (p.var("m"), p.var("l"), p.var("b"), p.var("g"));
    let (k1, k2) = (p.var("k1"), p.var("k2"));
    // u = b*omega + m*g*l*sin(theta) - m*l^2*((1 + k1*k2)*theta + (k1 + k2)*omega)
    let sin_theta = p.call(Func::Sin, &[theta]);
    let bo = p.mul(&[b, omega]);
    let mgl_sin = p.mul(&[m, g, l, sin_theta]);
    let one = p.one();
    let k1k2 = p.mul(&[k1, k2]);
    let c1 = p.add(&[one, k1k2]);
    let c1t = p.mul(&[c1, theta]);
    let c2 = p.add(&[k1, k2]);
    let c2o = p.mul(&[c2, omega]);
    let inner = p.add(&[c1t, c2o]);
    let l2 = p.powi(l, 2);
    let ml2 = p.mul(&[m, l2]);
    let fb = p.mul(&[ml2, inner]);
    let fbn = p.neg(fb);
    let control = p.add(&[bo, mgl_sin, fbn]);
    // omega' = (tau - b*omega - m*g*l*sin(theta)) / (m*l^2)
    let bon = p.neg(bo);
    let mgln = p.neg(mgl_sin);
    let num = p.add(&[tau, bon, mgln]);
    let acc = p.div(num, ml2);
    let _t = p.symbol("t");
    System {
        pool: p,
        name: "pendulum".into(),
        description: Some("Simple pendulum with viscous damping, torque at the pivot".into()),
        law_text: "b*omega + m*g*l*sin(theta) - m*l^2*((1 + k1*k2)*theta + (k1 + k2)*omega)".into(),
        states: vec!["theta".into(), "omega".into()],
        input: "tau".into(),
        parameters: vec![
            ("m".into(), 1.0),
            ("l".into(), 1.0),
            ("b".into(), 0.1),
            ("g".into(), 9.81),
        ],
        gains: vec![2.0, 3.0],
        time: false,
        reference: false,
        control,
        dynamics: vec![omega, acc],
        control_expanded: None,
        dynamics_expanded: Vec::new(),
        control_taylor: None,
        symbolic_unavailable: None,
        method: "backstepping".into(),
        source_file: "tests/systems/pendulum.toml".into(),
        source_sha256: "0".repeat(64),
        license: None,
        input_limits: None,
        deployment_notes: Vec::new(),
        reference_filter: None,
        state_ranges: Vec::new(),
    }
}

/// A time-varying third-order chain tracking an external reference:
/// x1' = x2, x2' = x3, x3' = a*x1 - b*x2 - c*x3 - x1^2 - x2^2 + (2 + sin(t))*u.
pub fn tracking() -> System {
    let mut p = Pool::new();
    let (x1, x2, x3, u) = (p.var("x1"), p.var("x2"), p.var("x3"), p.var("u"));
    let (a, b, c) = (p.var("a"), p.var("b"), p.var("c"));
    let (k1, k2, k3) = (p.var("k1"), p.var("k2"), p.var("k3"));
    let t = p.var("t");
    let yr: Vec<ExprId> = (0..=3).map(|j| p.var(&format!("yr{j}"))).collect();
    let ax1 = p.mul(&[a, x1]);
    let bx2 = p.mul(&[b, x2]);
    let cx3 = p.mul(&[c, x3]);
    let x1s = p.powi(x1, 2);
    let x2s = p.powi(x2, 2);
    let nb = p.neg(bx2);
    let nc = p.neg(cx3);
    let n1 = p.neg(x1s);
    let n2 = p.neg(x2s);
    let f = p.add(&[ax1, nb, nc, n1, n2]);
    let sin_t = p.call(Func::Sin, &[t]);
    let two = p.int(2);
    let gt = p.add(&[two, sin_t]);
    let gu = p.mul(&[gt, u]);
    let x3dot = p.add(&[f, gu]);
    // u = (yr3 - f - (k1+k2+k3)*e3 - (k1*k2 + k2*k3 + k1*k3)*e2 - k1*k2*k3*e1) / (2 + sin(t))
    let e1 = p.sub(x1, yr[0]);
    let e2 = p.sub(x2, yr[1]);
    let e3 = p.sub(x3, yr[2]);
    let s1 = p.add(&[k1, k2, k3]);
    let k12 = p.mul(&[k1, k2]);
    let k23 = p.mul(&[k2, k3]);
    let k13 = p.mul(&[k1, k3]);
    let s2 = p.add(&[k12, k23, k13]);
    let s3 = p.mul(&[k1, k2, k3]);
    let t3 = p.mul(&[s1, e3]);
    let t2 = p.mul(&[s2, e2]);
    let t1 = p.mul(&[s3, e1]);
    let nf = p.neg(f);
    let nt3 = p.neg(t3);
    let nt2 = p.neg(t2);
    let nt1 = p.neg(t1);
    let v = p.add(&[yr[3], nf, nt3, nt2, nt1]);
    let control = p.div(v, gt);
    System {
        pool: p,
        name: "jerk_tracking".into(),
        description: None,
        law_text: "(yr3 - (a*x1 - b*x2 - c*x3 - x1^2 - x2^2) - (k1 + k2 + k3)*(x3 - yr2) - (k1*k2 + k2*k3 + k1*k3)*(x2 - yr1) - k1*k2*k3*(x1 - yr0))/(2 + sin(t))".into(),
        states: vec!["x1".into(), "x2".into(), "x3".into()],
        input: "u".into(),
        parameters: vec![("a".into(), 1.0), ("b".into(), 2.7), ("c".into(), 1.2)],
        gains: vec![4.0, 4.0, 4.0],
        time: true,
        reference: true,
        control,
        dynamics: vec![x2, x3, x3dot],
        control_expanded: None,
        dynamics_expanded: Vec::new(),
        control_taylor: None,
        symbolic_unavailable: None,
        method: "backstepping".into(),
        source_file: "tests/systems/jerk_tracking.toml".into(),
        source_sha256: "0".repeat(64),
        license: None,
        input_limits: None,
        deployment_notes: Vec::new(),
        reference_filter: None,
        state_ranges: Vec::new(),
    }
}

/// Every function, power form and constant, over names that are keywords somewhere:
/// state `type` (Rust), parameters `lambda` (Python), `end` (MATLAB), `int` (C).
pub fn coverage() -> System {
    let mut p = Pool::new();
    let (x1, ty, u) = (p.var("x1"), p.var("type"), p.var("u"));
    let (a, lambda, end, int) = (p.var("a"), p.var("lambda"), p.var("end"), p.var("int"));
    let (k1, k2) = (p.var("k1"), p.var("k2"));
    let one = p.one();
    let two = p.int(2);
    let x1s = p.powi(x1, 2);
    let tys = p.powi(ty, 2);
    let one_x1s = p.add(&[one, x1s]);
    let one_tys = p.add(&[one, tys]);
    let mut terms = Vec::new();
    // -int*x1^3
    let x13 = p.powi(x1, 3);
    let t = p.mul(&[int, x13]);
    terms.push(p.neg(t));
    // lambda*sin(type)/(1 + x1^2)
    let s = p.call(Func::Sin, &[ty]);
    let t = p.mul(&[lambda, s]);
    terms.push(p.div(t, one_x1s));
    // pi*cos(x1)*end
    let pi = p.pi();
    let c = p.call(Func::Cos, &[x1]);
    terms.push(p.mul(&[pi, c, end]));
    // -sqrt(1 + type^2)
    let sq = p.sqrt(one_tys);
    terms.push(p.neg(sq));
    // exp(-x1^2)*atan(type)
    let nx1s = p.neg(x1s);
    let ex = p.call(Func::Exp, &[nx1s]);
    let at = p.call(Func::Atan, &[ty]);
    terms.push(p.mul(&[ex, at]));
    // log(1 + x1^2)/3
    let lg = p.call(Func::Log, &[one_x1s]);
    let third = p.frac(1, 3);
    terms.push(p.mul(&[third, lg]));
    // abs(x1)*sign(type)
    let ab = p.call(Func::Abs, &[x1]);
    let sg = p.call(Func::Sign, &[ty]);
    terms.push(p.mul(&[ab, sg]));
    // min(x1, type) - max(x1, 2*type)
    terms.push(p.call(Func::Min, &[x1, ty]));
    let t2 = p.mul(&[two, ty]);
    let mx = p.call(Func::Max, &[x1, t2]);
    terms.push(p.neg(mx));
    // atan2(x1, type)
    terms.push(p.call(Func::Atan2, &[x1, ty]));
    // asin(tanh(x1)) + acos(tanh(type))
    let th1 = p.call(Func::Tanh, &[x1]);
    terms.push(p.call(Func::Asin, &[th1]));
    let th2 = p.call(Func::Tanh, &[ty]);
    terms.push(p.call(Func::Acos, &[th2]));
    // tan(x1/4)
    let q = p.frac(1, 4);
    let x14 = p.mul(&[q, x1]);
    terms.push(p.call(Func::Tan, &[x14]));
    // sinh(x1/2)*cosh(type/3)
    let h = p.frac(1, 2);
    let x12 = p.mul(&[h, x1]);
    let sh = p.call(Func::Sinh, &[x12]);
    let ty3 = p.mul(&[third, ty]);
    let ch = p.call(Func::Cosh, &[ty3]);
    terms.push(p.mul(&[sh, ch]));
    // (1 + x1^2)^(1/3), (2 + type^2)^(-1/2), (1 + x1^2)^(3/2), (1 + type^2)^-3
    terms.push(p.pow(one_x1s, third));
    let two_tys = p.add(&[two, tys]);
    let mh = p.frac(-1, 2);
    terms.push(p.pow(two_tys, mh));
    let th = p.frac(3, 2);
    terms.push(p.pow(one_x1s, th));
    let m3 = p.int(-3);
    let inv3 = p.pow(one_tys, m3);
    terms.push(p.mul(&[a, inv3]));
    // e*x1, x1^20/(1 + type^20)
    let e = p.e();
    terms.push(p.mul(&[e, x1]));
    let x20 = p.powi(x1, 20);
    let ty20 = p.powi(ty, 20);
    let d20 = p.add(&[one, ty20]);
    terms.push(p.div(x20, d20));
    // pow(2, type), -x1 - type (a sum of negative terms inside a product)
    let pw = p.pow(two, ty);
    terms.push(pw);
    let nx1 = p.neg(x1);
    let nty = p.neg(ty);
    let negsum = p.add(&[nx1, nty]);
    let cx = p.call(Func::Cos, &[x1]);
    terms.push(p.mul(&[negsum, cx]));
    // -k1*x1 - k2*type
    let t = p.mul(&[k1, x1]);
    terms.push(p.neg(t));
    let t = p.mul(&[k2, ty]);
    terms.push(p.neg(t));
    let control = p.add(&terms);
    // x1' = type - a*x1^2 ; type' = u*(1 + sin(x1)/2) - lambda*type
    let ax = p.mul(&[a, x1s]);
    let nax = p.neg(ax);
    let d1 = p.add(&[ty, nax]);
    let s1 = p.call(Func::Sin, &[x1]);
    let hs = p.mul(&[h, s1]);
    let g = p.add(&[one, hs]);
    let gu = p.mul(&[u, g]);
    let lt = p.mul(&[lambda, ty]);
    let nlt = p.neg(lt);
    let d2 = p.add(&[gu, nlt]);
    System {
        pool: p,
        name: "coverage".into(),
        description: Some(
            "Every function of the grammar, over names that are keywords in some target".into(),
        ),
        law_text: "(a law using every function of the grammar)".into(),
        states: vec!["x1".into(), "type".into()],
        input: "u".into(),
        parameters: vec![
            ("a".into(), 0.5),
            ("lambda".into(), 2.0),
            ("end".into(), 0.3),
            ("int".into(), 1.5),
        ],
        gains: vec![1.0, 2.0],
        time: false,
        reference: false,
        control,
        dynamics: vec![d1, d2],
        control_expanded: None,
        dynamics_expanded: Vec::new(),
        control_taylor: None,
        symbolic_unavailable: None,
        method: "backstepping".into(),
        source_file: "tests/systems/coverage.toml".into(),
        source_sha256: "0".repeat(64),
        license: None,
        input_limits: None,
        deployment_notes: Vec::new(),
        reference_filter: None,
        state_ranges: Vec::new(),
    }
}

/// Whether a tool can be run; when it cannot, prints a skip reason, or panics when
/// `BACLNS_REQUIRE_ALL_TOOLS=1`.
pub fn have_tool(program: &str, args: &[&str], test: &str) -> bool {
    let ok = std::process::Command::new(program)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !ok {
        skip(test, &format!("`{program}` is not available"));
    }
    ok
}

/// Prints a skip reason, or panics when `BACLNS_REQUIRE_ALL_TOOLS=1`.
pub fn skip(test: &str, reason: &str) {
    if std::env::var("BACLNS_REQUIRE_ALL_TOOLS").is_ok_and(|v| v == "1") {
        panic!("{test}: {reason}, and BACLNS_REQUIRE_ALL_TOOLS=1");
    }
    eprintln!("SKIPPED {test}: {reason}");
}
