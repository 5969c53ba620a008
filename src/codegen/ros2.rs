//! The ROS 2 back end: an ament_cmake package `NAME_controller` with the law as a C++
//! header, an rclcpp node, a launch file, a parameter file and a README.

use serde::Serialize;

use super::c::{functions, CLang};
use super::lang::Lang;
use super::{Field, Float, Function, Job, Model, Options};

#[derive(Serialize)]
struct Context {
    preamble: Vec<String>,
    /// The preamble lines made safe inside an XML or Markdown comment (no `--`).
    xml_preamble: Vec<String>,
    name: String,
    package: String,
    class: String,
    guard: String,
    header: String,
    description: String,
    /// The package's `<license>`: the system file's, or the placeholder of
    /// `ros2 pkg create`.
    license: String,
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
    /// The update law of an adaptive law, and its call in the node.
    adapt: Option<Function>,
    adapt_call: String,
    /// The number of unknowns (0 unless adaptive).
    p: usize,
    /// The nominal values of the unknowns, the node's initial estimates, as C++ literals.
    nominal_estimates: String,
    /// The estimates' names, for comments.
    estimates: String,
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Parameters rclcpp declares on every node itself: a system parameter of that name is
/// declared under its renamed spelling instead.
const RCLCPP_PARAMETERS: &[&str] = &["use_sim_time", "start_type_description_service"];

/// The fields as the node declares them: under their system-file names, except that a
/// name rclcpp owns gets `_` appended until it is the name of no other field (a system
/// with both `use_sim_time` and `use_sim_time_` declares `use_sim_time__` for the first).
fn ros_parameters(mut fields: Vec<Field>) -> Vec<Field> {
    let mut taken: Vec<String> = fields.iter().map(|f| f.name.clone()).collect();
    for f in &mut fields {
        if RCLCPP_PARAMETERS.contains(&f.name.as_str()) {
            let mut name = format!("{}_", f.name);
            while taken.contains(&name) {
                name.push('_');
            }
            taken.push(name.clone());
            f.name = name;
        }
    }
    fields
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
    let base = m.header.name.to_lowercase();
    let package = format!("{base}_controller");
    let (control, dynamics, adapt) = functions(m, &lang, "N", "Params", "");
    let mut call_args = Vec::new();
    if m.has_time() {
        call_args.push("t");
    }
    call_args.push("x.data()");
    if m.has_reference() {
        call_args.push("reference_.data()");
    }
    if m.is_adaptive() {
        call_args.push("theta_hat_.data()");
    }
    call_args.push("params_");
    let preamble = m.header();
    let xml_preamble = preamble
        .iter()
        .map(|l| {
            // Inside a comment only `--` matters (markup characters stay as they are).
            let mut s = l.clone();
            while s.contains("--") {
                s = s.replace("--", "- -");
            }
            s
        })
        .collect();
    let description = xml_escape(&match m.description() {
        Some(d) => format!(
            "{} controller for {}: {}",
            m.header.method, m.header.name, d
        ),
        None => format!("{} controller for {}", m.header.method, m.header.name),
    });
    let ctx = Context {
        preamble,
        xml_preamble,
        name: base.clone(),
        class: class_name(&base),
        guard: format!("{}__{}_HPP_", package.to_uppercase(), base.to_uppercase()),
        header: format!("{package}/{base}.hpp"),
        description,
        license: xml_escape(
            m.header
                .license
                .as_deref()
                .unwrap_or("TODO: License declaration"),
        ),
        n: m.n(),
        states: m.state_list(),
        input: i.input.clone(),
        fields: ros_parameters(names.fields(i, |v| lang.literal(v))),
        has_time: m.has_time(),
        has_reference: m.has_reference(),
        sign: m.calls_sign(),
        control,
        dynamics,
        control_call: format!("control({})", call_args.join(", ")),
        adapt_call: format!("adapt({}, dtheta_hat.data())", call_args.join(", ")),
        adapt,
        p: m.p_count(),
        nominal_estimates: i
            .adaptation
            .iter()
            .flat_map(|a| &a.nominal)
            .map(|&v| lang.literal(v))
            .collect::<Vec<_>>()
            .join(", "),
        estimates: i
            .adaptation
            .as_ref()
            .map(|a| a.estimates.join(", "))
            .unwrap_or_default(),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn field(name: &str, ident: &str) -> Field {
        Field {
            name: name.into(),
            ident: ident.into(),
            value: "1.0".into(),
            kind: "parameter",
            description: String::new(),
        }
    }

    #[test]
    fn rclcpp_owned_names_get_a_name_no_other_field_has() {
        // The namer gives `use_sim_time` the ident `use_sim_time_` first, and the system's
        // own `use_sim_time_` becomes `use_sim_time__`; the ROS names must differ too.
        let fields = ros_parameters(vec![
            field("use_sim_time", "use_sim_time_"),
            field("use_sim_time_", "use_sim_time__"),
            field(
                "start_type_description_service",
                "start_type_description_service_",
            ),
            field("k1", "k1"),
        ]);
        let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "use_sim_time__",
                "use_sim_time_",
                "start_type_description_service_",
                "k1"
            ]
        );
    }
}
