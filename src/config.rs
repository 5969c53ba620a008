//! [`Config`]: generating controllers from a build script (or any program), the way
//! `prost-build` generates protobuf code, on top of the [pipeline](crate::pipeline).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::codegen::{self, Float, GeneratedFile, Options, Target};
use crate::error::{Error, Location, Result};
use crate::pipeline::{check_f32, Derived, Warning};
use crate::program::Construction;
use crate::system::Method;
use crate::write;

/// How to turn system files into source code: the target, the float type, the design
/// method, where the files go and what to tell Cargo.
///
/// Setters take `&mut self` and return `&mut Self`, so a build script chains them:
///
/// ```no_run
/// # fn main() -> Result<(), baclns_codegen::Error> {
/// use baclns_codegen::{Config, Float, Target};
///
/// Config::new()
///     .target(Target::Rust)
///     .float(Float::F32)
///     .no_std(true)
///     .compile(&["controllers/pendulum.toml"])?;
/// # Ok(())
/// # }
/// ```
///
/// [`Config::generate`] returns the files in memory and touches nothing;
/// [`Config::compile`] writes them to [`Config::out_dir`] (by default Cargo's `OUT_DIR`),
/// leaving files whose content did not change alone, so their modification times stay put
/// and nothing that `include!`s them rebuilds.
#[derive(Clone, Debug)]
pub struct Config {
    target: Target,
    options: Options,
    method: Option<Method>,
    out_dir: Option<PathBuf>,
    emit_rerun_if_changed: bool,
}

impl Default for Config {
    fn default() -> Config {
        Config::new()
    }
}

impl Config {
    /// A configuration with the defaults: [`Target::Rust`], [`Float::F64`], `std` math,
    /// each file's own `[controller] method`, the embedded templates, output to `OUT_DIR`,
    /// and `cargo:rerun-if-changed` lines on.
    pub fn new() -> Config {
        Config {
            target: Target::Rust,
            options: Options::default(),
            method: None,
            out_dir: None,
            emit_rerun_if_changed: true,
        }
    }

    /// The language to emit (default [`Target::Rust`]).
    ///
    /// Every target works here; for C the files are `NAME.h` and `NAME.c`, for Rust
    /// `NAME.rs`, for ROS 2 the package folder `NAME_controller/`.
    pub fn target(&mut self, target: Target) -> &mut Self {
        self.target = target;
        self
    }

    /// The floating-point type of the generated code (default [`Float::F64`]; `F32` is
    /// available for the C and Rust targets only).
    pub fn float(&mut self, float: Float) -> &mut Self {
        self.options.float = float;
        self
    }

    /// Rust target: call `libm` instead of the `std` float methods, so the code compiles
    /// in a `#![no_std]` crate that depends on `libm` (default `false`).
    pub fn no_std(&mut self, no_std: bool) -> &mut Self {
        self.options.no_std = no_std;
        self
    }

    /// Which construction of each law to emit (default [`Construction::Auto`]: the
    /// symbolic or the Taylor-mode program, whichever takes fewer operations).
    pub fn construction(&mut self, construction: Construction) -> &mut Self {
        self.options.construction = construction;
        self
    }

    /// Emit one self-contained file per system instead of the target's file set (default
    /// `false`): for C a header of `static inline` functions, for MATLAB the three
    /// functions one after another; not available for ROS 2, whose package is a folder.
    pub fn single_file(&mut self, single_file: bool) -> &mut Self {
        self.options.single_file = single_file;
        self
    }

    /// Derive every law with `method` instead of each file's `[controller] method`.
    pub fn method(&mut self, method: Method) -> &mut Self {
        self.method = Some(method);
        self
    }

    /// The folder [`Config::compile`] writes to. Without it, `compile` uses the `OUT_DIR`
    /// environment variable that Cargo sets for build scripts, and fails when it is unset.
    pub fn out_dir(&mut self, dir: impl Into<PathBuf>) -> &mut Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Whether [`Config::compile`] prints `cargo:rerun-if-changed=` for every system file
    /// and for the templates folder (default `true`).
    ///
    /// With these lines Cargo reruns the build script exactly when one of them changes (or
    /// the build script itself). Note that they *narrow* Cargo's default, which reruns the
    /// script when any file of the package changes: if your build script has other inputs,
    /// print `cargo:rerun-if-changed` lines for them too, or turn this off.
    pub fn emit_rerun_if_changed(&mut self, emit: bool) -> &mut Self {
        self.emit_rerun_if_changed = emit;
        self
    }

    /// A folder whose `<target>/<template>` files replace the embedded templates of the
    /// same name (`rust/NAME.rs.tera`, …); the templates it lacks stay embedded.
    pub fn templates_dir(&mut self, dir: impl Into<PathBuf>) -> &mut Self {
        self.options.templates_dir = Some(dir.into());
        self
    }

    /// Reads, validates and derives every system file in `paths`, and returns the
    /// generated files, without touching the disk.
    ///
    /// The files come in the order of `paths`, each system's files in path order; every
    /// [`GeneratedFile::path`] is relative to the output folder. The same input always
    /// gives byte-identical output.
    ///
    /// # Errors
    /// The first problem, as the command line would report it: [`Error::Read`] for a file
    /// that cannot be read, [`Error::Invalid`] (file, TOML key and, for expressions,
    /// column) for a file that breaks a rule of the spec or has no backstepping law, or
    /// when two systems would generate the same file (give them distinct `name`s),
    /// [`Error::Unsupported`] for an option the target does not offer (`F32` for Python).
    ///
    /// # Examples
    ///
    /// ```
    /// # fn main() -> Result<(), Box<dyn std::error::Error>> {
    /// use baclns_codegen::{Config, Target};
    ///
    /// let dir = std::env::temp_dir().join(format!("baclns-doc-generate-{}", std::process::id()));
    /// std::fs::create_dir_all(&dir)?;
    /// let file = dir.join("integrator.toml");
    /// std::fs::write(
    ///     &file,
    ///     r#"
    /// name = "integrator"
    /// states = ["x"]
    /// input = "u"
    ///
    /// [dynamics]
    /// x = "u"
    ///
    /// [controller]
    /// gains = [2.0]
    /// "#,
    /// )?;
    ///
    /// let files = Config::new().target(Target::C).generate(&[&file])?;
    /// let names: Vec<_> = files.iter().map(|f| f.path.display().to_string()).collect();
    /// assert_eq!(names, ["integrator.c", "integrator.h"]);
    /// assert!(files[1].contents.contains("integrator_control"));
    /// # std::fs::remove_dir_all(&dir)?;
    /// # Ok(())
    /// # }
    /// ```
    pub fn generate(&self, paths: &[impl AsRef<Path>]) -> Result<Vec<GeneratedFile>> {
        Ok(self.generate_with_warnings(paths)?.0)
    }

    /// [`Config::generate`], then writes the files to [`Config::out_dir`] (or `OUT_DIR`),
    /// replacing only those whose content changed.
    ///
    /// In a build script it also prints `cargo:rerun-if-changed=` for each system file
    /// and for the templates folder (unless [`Config::emit_rerun_if_changed`] is off), and
    /// `cargo:warning=` for the design warnings (a coefficient that can vanish, …). Those
    /// lines are printed even when generation fails, so Cargo reruns the script once the
    /// file is fixed.
    ///
    /// # Errors
    /// As for [`Config::generate`]; [`Error::Config`] when no output folder is set and
    /// `OUT_DIR` is unset; [`Error::Write`] when a file cannot be written.
    ///
    /// # Examples
    ///
    /// ```
    /// # fn main() -> Result<(), Box<dyn std::error::Error>> {
    /// use baclns_codegen::Config;
    ///
    /// let dir = std::env::temp_dir().join(format!("baclns-doc-compile-{}", std::process::id()));
    /// std::fs::create_dir_all(&dir)?;
    /// let file = dir.join("cart.toml");
    /// std::fs::write(
    ///     &file,
    ///     r#"
    /// name = "cart"
    /// states = ["p", "v"]
    /// input = "f"
    ///
    /// [parameters]
    /// m = 2.0
    ///
    /// [dynamics]
    /// p = "v"
    /// v = "f / m"
    ///
    /// [controller]
    /// gains = [1.0, 2.0]
    /// "#,
    /// )?;
    ///
    /// let out = dir.join("out");
    /// Config::new()
    ///     .out_dir(&out)
    ///     .emit_rerun_if_changed(false)
    ///     .compile(&[&file])?;
    /// let code = std::fs::read_to_string(out.join("cart.rs"))?;
    /// assert!(code.contains("pub mod cart"));
    /// assert!(code.contains("pub fn control(x: &[f64; N], p: &Params) -> f64"));
    /// # std::fs::remove_dir_all(&dir)?;
    /// # Ok(())
    /// # }
    /// ```
    pub fn compile(&self, paths: &[impl AsRef<Path>]) -> Result<()> {
        if self.emit_rerun_if_changed {
            for p in paths {
                println!("cargo:rerun-if-changed={}", p.as_ref().display());
            }
            if let Some(dir) = &self.options.templates_dir {
                println!("cargo:rerun-if-changed={}", dir.display());
            }
        }
        let out_dir = match &self.out_dir {
            Some(dir) => dir.clone(),
            None => std::env::var_os("OUT_DIR")
                .map(PathBuf::from)
                .ok_or_else(|| Error::Config {
                    message:
                        "no output folder: OUT_DIR is not set, and Config::out_dir was not called"
                            .into(),
                    hint: Some(
                        "Cargo sets OUT_DIR for build scripts; outside one, call Config::out_dir"
                            .into(),
                    ),
                })?,
        };
        let (files, warnings) = self.generate_with_warnings(paths)?;
        for w in warnings {
            println!("cargo:warning={w}");
        }
        write::write_files(&out_dir, &files)?;
        Ok(())
    }

    /// [`Config::generate`], with the design warnings of every file (a coefficient that
    /// can vanish, an unstable linearization, …).
    ///
    /// # Errors
    /// As for [`Config::generate`].
    pub fn generate_with_warnings(
        &self,
        paths: &[impl AsRef<Path>],
    ) -> Result<(Vec<GeneratedFile>, Vec<Warning>)> {
        let mut files = Vec::new();
        let mut warnings = Vec::new();
        // Output path → the system file that generates it.
        let mut owners: BTreeMap<PathBuf, PathBuf> = BTreeMap::new();
        // The embedded templates are parsed on a second thread while the first law is
        // derived (on a small system parsing takes longer than deriving); without a thread
        // (or with `--templates`), `codegen::generate` parses them itself.
        let target = self.target;
        let mut preload = if self.options.templates_dir.is_none() {
            std::thread::Builder::new()
                .name("baclns-templates".into())
                .spawn(move || codegen::preload_templates(target))
                .ok()
        } else {
            None
        };
        for path in paths {
            let path = path.as_ref();
            let derived = Derived::load(path, self.method)?;
            warnings.extend(derived.warnings());
            let lowered = derived.lower(self.options.construction)?;
            if self.options.float == Float::F32 {
                check_f32(&lowered, path)?;
            }
            if let Some(thread) = preload.take() {
                // A panic there would repeat in `generate`, which reports it.
                let _ = thread.join();
            }
            let generated =
                codegen::generate(&lowered, &derived.header(), self.target, &self.options)
                    .map_err(|e| Error::from(e).in_file(path))?;
            for f in generated {
                if let Some(first) = owners.get(&f.path) {
                    return Err(Error::invalid_hint(
                        Location::key(path, "name"),
                        format!(
                            "the system generates `{}`, which {} generates too",
                            f.path.display(),
                            first.display()
                        ),
                        "give every system file a distinct `name`, and list each file once",
                    ));
                }
                owners.insert(f.path.clone(), path.to_path_buf());
                files.push(f);
            }
        }
        Ok((files, warnings))
    }
}

/// Generates code for the system files in `paths` into `OUT_DIR`, for a build script: the
/// one-call form of `Config::new().target(target).compile(paths)`.
///
/// A Rust file `NAME.rs` holds `pub mod NAME`; pull it in with
/// `include!(concat!(env!("OUT_DIR"), "/NAME.rs"));`. Prints `cargo:rerun-if-changed=` for
/// each system file (see [`Config::emit_rerun_if_changed`]).
///
/// # Errors
/// As for [`Config::compile`]: the message names the file, the TOML key and the column,
/// exactly as the command line prints it, so a build script can just `?` it.
///
/// # Example build.rs
///
/// ```no_run
/// fn main() -> Result<(), baclns_codegen::Error> {
///     baclns_codegen::compile(
///         &["controllers/pendulum.toml", "controllers/jerk_tracking.toml"],
///         baclns_codegen::Target::Rust,
///     )
/// }
/// ```
pub fn compile(paths: &[impl AsRef<Path>], target: Target) -> Result<()> {
    Config::new().target(target).compile(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("baclns-config-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    const PENDULUM: &str = include_str!("../examples/pendulum.toml");

    #[test]
    fn two_systems_with_one_name_are_an_error() {
        let dir = temp_dir("dup");
        let a = dir.join("a.toml");
        let b = dir.join("b.toml");
        std::fs::write(&a, PENDULUM).unwrap();
        std::fs::write(&b, PENDULUM).unwrap();
        let err = Config::new().generate(&[&a, &b]).unwrap_err().to_string();
        assert_eq!(
            err,
            format!(
                "{}: name: the system generates `pendulum.rs`, which {} generates too\n  hint: give every system file a distinct `name`, and list each file once",
                b.display(),
                a.display()
            )
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn files_follow_the_order_of_the_paths() {
        let dir = temp_dir("order");
        let a = dir.join("a.toml");
        let b = dir.join("b.toml");
        std::fs::write(&a, PENDULUM.replace("\"pendulum\"", "\"zeta\"")).unwrap();
        std::fs::write(&b, PENDULUM.replace("\"pendulum\"", "\"alpha\"")).unwrap();
        let files = Config::new().target(Target::C).generate(&[&a, &b]).unwrap();
        let names: Vec<_> = files.iter().map(|f| f.path.display().to_string()).collect();
        assert_eq!(names, ["zeta.c", "zeta.h", "alpha.c", "alpha.h"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn method_override_and_unsupported_option() {
        let dir = temp_dir("method");
        let a = dir.join("pendulum.toml");
        std::fs::write(&a, PENDULUM).unwrap();
        let files = Config::new()
            .method(Method::Baclns)
            .generate(&[&a])
            .unwrap();
        assert!(
            files[0].contents.contains("Method: baclns"),
            "{}",
            files[0].contents
        );
        let err = Config::new()
            .target(Target::Python)
            .float(Float::F32)
            .generate(&[&a])
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(&format!(
                "{}: single precision is not available for the python target",
                a.display()
            )),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn compile_writes_only_changes_and_needs_an_out_dir() {
        let dir = temp_dir("compile");
        let a = dir.join("pendulum.toml");
        std::fs::write(&a, PENDULUM).unwrap();
        let out = dir.join("out");
        let mut config = Config::new();
        config.out_dir(&out).emit_rerun_if_changed(false);
        config.compile(&[&a]).unwrap();
        let file = out.join("pendulum.rs");
        let before = std::fs::metadata(&file).unwrap().modified().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
        config.compile(&[&a]).unwrap();
        assert_eq!(
            std::fs::metadata(&file).unwrap().modified().unwrap(),
            before
        );
        std::fs::remove_dir_all(&dir).unwrap();

        if std::env::var_os("OUT_DIR").is_none() {
            let err = Config::new()
                .emit_rerun_if_changed(false)
                .compile(&["missing.toml"])
                .unwrap_err();
            assert!(matches!(err, Error::Config { .. }), "{err}");
        }
    }

    /// `--float f32`: a value beyond the f32 range would print as `inf`, a non-zero one
    /// below it as `0.0f`; both are refused, naming the key (issue #12 item 7).
    #[test]
    fn f32_range_is_checked_with_the_key() {
        let dir = temp_dir("f32");
        let base = "name = \"s\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n";
        let cases = [
            (
                "[parameters]\nm = 1e39\n[dynamics]\nx1 = \"x2\"\nx2 = \"u/m\"\n",
                "parameters.m: parameter 'm' = 1e39 is beyond the range of f32",
            ),
            (
                "[parameters]\nm = 1e-50\n[dynamics]\nx1 = \"x2\"\nx2 = \"u + m*x1\"\n",
                "parameters.m: parameter 'm' = 1e-50 is not 0 but rounds to 0 in f32",
            ),
            (
                "[dynamics]\nx1 = \"x2\"\nx2 = \"u\"\n[controller]\ngains = [1.0, 1e-46]\n",
                "controller.gains: gain k2 (entry 2) = 1e-46 is not 0 but rounds to 0 in f32",
            ),
            (
                "[dynamics]\nx1 = \"x2\"\nx2 = \"u\"\n[controller]\ngains = [1e39, 1.0]\n",
                "controller.gains: gain k1 (entry 1) = 1e39 is beyond the range of f32",
            ),
            (
                "[dynamics]\nx1 = \"x2\"\nx2 = \"u + 1e40*x1\"\n",
                "dynamics.x2: the plant model has the constant 1e40, which is beyond the range of f32",
            ),
            (
                "[dynamics]\nx1 = \"x2\"\nx2 = \"u + 1e-50*x1\"\n",
                "dynamics.x2: the plant model has the constant 1e-50, which is not 0 but rounds to 0 in f32",
            ),
        ];
        for (i, (rest, want)) in cases.iter().enumerate() {
            let file = dir.join(format!("s{i}.toml"));
            std::fs::write(&file, format!("{base}{rest}")).unwrap();
            // f64 is fine.
            Config::new().target(Target::C).generate(&[&file]).unwrap();
            for target in [Target::C, Target::Rust] {
                let err = Config::new()
                    .target(target)
                    .float(Float::F32)
                    .generate(&[&file])
                    .unwrap_err()
                    .to_string();
                assert!(
                    err.starts_with(&format!("{}: {want}", file.display())),
                    "{err}"
                );
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bad_file_reports_file_key_and_column() {
        let dir = temp_dir("bad");
        let a = dir.join("pendulum.toml");
        std::fs::write(&a, PENDULUM.replace("sin(theta)", "sin(theta))")).unwrap();
        let err = Config::new().generate(&[&a]).unwrap_err().to_string();
        assert!(
            err.starts_with(&format!("{}: dynamics.omega, column ", a.display())),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
