//! The ROS 2 back end: an ament_cmake package `NAME_controller` with the law as a C++
//! header, an rclcpp node, a launch file, a parameter file and a README.

use serde::Serialize;

use super::c::{functions, uses_sign, CLang};
use super::{Field, Float, Function, Job, Model, Options};

#[derive(Serialize)]
struct Context {
    preamble: Vec<String>,
    /// The preamble lines made safe inside an XML comment (no `--`).
    xml_preamble: Vec<String>,
    name: String,
    package: String,
    class: String,
    guard: String,
    header: String,
    description: String,
    n: usize,
    states: String,
    input: String,
    fields: Vec<Field>,
    has_time: bool,
    has_reference: bool,
    sign: bool,
    control: Function,
    dynamics: Function,
    control_call: String,
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Parameters rclcpp declares on every node itself: a system parameter of that name is
/// declared under its renamed spelling instead.
const RCLCPP_PARAMETERS: &[&str] = &["use_sim_time", "start_type_description_service"];

/// A field as the node declares it: under its system-file name, unless rclcpp owns that.
fn ros_parameter(mut f: Field) -> Field {
    if RCLCPP_PARAMETERS.contains(&f.name.as_str()) {
        f.name = f.ident.clone();
    }
    f
}

/// The node's class: `pendulum_cart` → `PendulumCartControllerNode`. A C++ identifier
/// cannot start with a digit, so a name like `_1` gets `System` in front.
fn class_name(base: &str) -> String {
    let camel = camel(base);
    let head = if camel.starts_with(|c: char| c.is_ascii_alphabetic()) {
        ""
    } else {
        "System"
    };
    format!("{head}{camel}ControllerNode")
}

/// `pendulum_cart` → `PendulumCart`.
fn camel(s: &str) -> String {
    s.split('_')
        .filter(|w| !w.is_empty())
        .map(|w| {
            let mut c = w.chars();
            match c.next() {
                Some(f) => f.to_uppercase().chain(c).collect::<String>(),
                None => String::new(),
            }
        })
        .collect()
}

pub(super) fn files(m: &Model, _opts: &Options) -> Vec<Job> {
    let names = m.names();
    let lang = CLang {
        names: &names,
        float: Float::F64,
        cpp: true,
        sign: "sign".into(),
    };
    let i = m.input;
    // ROS package names are lowercase.
    let base = i.name.to_lowercase();
    let package = format!("{base}_controller");
    let (control, dynamics) = functions(m, &lang, "N", "Params", "");
    let mut call_args = Vec::new();
    if m.has_time() {
        call_args.push("t");
    }
    call_args.push("x.data()");
    if m.has_reference() {
        call_args.push("reference_.data()");
    }
    call_args.push("params_");
    let preamble = m.header();
    let xml_preamble = preamble
        .iter()
        .map(|l| {
            let mut s = xml_escape(l);
            while s.contains("--") {
                s = s.replace("--", "- -");
            }
            s
        })
        .collect();
    let description = xml_escape(&match m.description() {
        Some(d) => format!("{} controller for {}: {}", i.method, i.name, d),
        None => format!("{} controller for {}", i.method, i.name),
    });
    let ctx = Context {
        preamble,
        xml_preamble,
        name: base.clone(),
        class: class_name(&base),
        guard: format!("{}__{}_HPP_", package.to_uppercase(), base.to_uppercase()),
        header: format!("{package}/{base}.hpp"),
        description,
        n: m.n(),
        states: m.state_list(),
        input: i.input.clone(),
        fields: names
            .fields(i, |v| super::Lang::literal(&lang, v))
            .into_iter()
            .map(ros_parameter)
            .collect(),
        has_time: m.has_time(),
        has_reference: m.has_reference(),
        sign: uses_sign(&m.control) || uses_sign(&m.dynamics),
        control,
        dynamics,
        control_call: format!("control({})", call_args.join(", ")),
        package: package.clone(),
    };
    let context = tera::Context::from_serialize(&ctx).expect("the ROS 2 context serialises");
    let job = |template: &'static str, path: String| Job {
        template,
        path: format!("{package}/{path}"),
        context: context.clone(),
    };
    vec![
        job("ros2/CMakeLists.txt.tera", "CMakeLists.txt".into()),
        job("ros2/README.md.tera", "README.md".into()),
        job(
            "ros2/config/NAME_controller.yaml.tera",
            format!("config/{package}.yaml"),
        ),
        job(
            "ros2/include/NAME_controller/NAME.hpp.tera",
            format!("include/{package}/{base}.hpp"),
        ),
        job(
            "ros2/launch/NAME_controller.launch.py.tera",
            format!("launch/{package}.launch.py"),
        ),
        job("ros2/package.xml.tera", "package.xml".into()),
        job(
            "ros2/src/NAME_controller_node.cpp.tera",
            format!("src/{package}_node.cpp"),
        ),
    ]
}
