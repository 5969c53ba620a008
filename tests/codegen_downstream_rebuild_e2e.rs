//! The build.rs contract, end to end with the real `cargo`: a copy of
//! `examples/downstream` in a temporary folder is built again and again, and
//!
//! - a build that changes nothing reruns nothing and rewrites no generated file,
//! - changing a system file regenerates its controller (and only its) and rebuilds the crate,
//! - a bad system file fails the build with the file, key and column, in the message the
//!   command line prints, and fixing it makes the next build pass.
//!
//! The builds use their own target folder, `target/downstream-rebuild`, so they never wait
//! for the workspace's lock and later runs are incremental: only the first run compiles the
//! library's dependencies for the build script (without default features).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, SystemTime};

use baclns_codegen::internal::system::System;
use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A temporary copy of the downstream crate, as its own workspace, depending on this
/// checkout of the library by absolute path; removed on drop.
struct Downstream {
    dir: PathBuf,
}

impl Downstream {
    fn new() -> Downstream {
        let src = Path::new(ROOT).join("examples/downstream");
        let dir = std::env::temp_dir().join(format!("baclns-downstream-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for sub in ["src", "controllers"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        for file in [
            "build.rs",
            "src/lib.rs",
            "controllers/pendulum.toml",
            "controllers/jerk_tracking.toml",
        ] {
            std::fs::copy(src.join(file), dir.join(file)).unwrap();
        }
        let manifest = std::fs::read_to_string(src.join("Cargo.toml")).unwrap();
        let relative = "path = \"../..\"";
        assert!(manifest.contains(relative), "{manifest}");
        let root = ROOT.replace('\\', "/");
        let manifest = manifest.replace(relative, &format!("path = \"{root}\""))
            + "\n# A workspace of its own, so the copy is not taken for part of another one.\n[workspace]\n";
        std::fs::write(dir.join("Cargo.toml"), manifest).unwrap();
        // The workspace's lock file: the same dependency versions, and no resolution.
        std::fs::copy(Path::new(ROOT).join("Cargo.lock"), dir.join("Cargo.lock")).unwrap();
        Downstream { dir }
    }

    fn path(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }

    fn edit(&self, file: &str, from: &str, to: &str) {
        let path = self.path(file);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains(from), "{file} has no `{from}`");
        // Coarse file systems keep whole seconds: make sure the edit is newer than the last
        // build by Cargo's comparison.
        std::thread::sleep(Duration::from_millis(1100));
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    }

    /// `cargo build` with JSON messages on stdout.
    fn build(&self) -> Output {
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let target_dir = Path::new(ROOT).join("target/downstream-rebuild");
        Command::new(cargo)
            .args(["build", "--offline", "--message-format=json"])
            .current_dir(&self.dir)
            .env("CARGO_TARGET_DIR", target_dir)
            .env_remove("RUSTFLAGS")
            .env("CARGO_TERM_COLOR", "never")
            .output()
            .expect("cargo runs")
    }

    /// A build that must succeed: what Cargo reported about the downstream package.
    fn build_ok(&self) -> Build {
        let out = self.build();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "cargo build failed:\n{stderr}");
        let mut build = Build {
            out_dir: None,
            fresh: Vec::new(),
            stderr,
        };
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let Ok(msg) = serde_json::from_str::<Value>(line) else {
                continue;
            };
            let ours = msg["package_id"]
                .as_str()
                .is_some_and(|id| id.contains("baclns-downstream"));
            if !ours {
                continue;
            }
            match msg["reason"].as_str() {
                Some("build-script-executed") => {
                    build.out_dir = msg["out_dir"].as_str().map(PathBuf::from);
                }
                Some("compiler-artifact") => {
                    let kind = msg["target"]["kind"][0].as_str().unwrap_or("?").to_string();
                    build.fresh.push((kind, msg["fresh"].as_bool().unwrap()));
                }
                _ => {}
            }
        }
        build
    }
}

impl Drop for Downstream {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// What one successful build did to the downstream package.
struct Build {
    out_dir: Option<PathBuf>,
    /// (target kind, fresh) for each artifact: the build script (`custom-build`) and the
    /// library (`lib`).
    fresh: Vec<(String, bool)>,
    stderr: String,
}

impl Build {
    fn out(&self, file: &str) -> PathBuf {
        self.out_dir
            .as_ref()
            .expect("the build script ran (or was replayed)")
            .join(file)
    }

    fn lib_fresh(&self) -> bool {
        self.fresh
            .iter()
            .find(|(kind, _)| kind == "lib")
            .unwrap_or_else(|| panic!("no lib artifact in {:?}\n{}", self.fresh, self.stderr))
            .1
    }
}

fn mtime(path: &Path) -> SystemTime {
    std::fs::metadata(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .modified()
        .unwrap()
}

#[test]
fn downstream_rebuilds_exactly_when_a_system_file_changes() {
    let crate_ = Downstream::new();

    // 1. First build: generates both controllers.
    let first = crate_.build_ok();
    let pendulum = first.out("pendulum.rs");
    let jerk = first.out("jerk_tracking.rs");
    let code = std::fs::read_to_string(&pendulum).unwrap();
    assert!(code.starts_with("// @generated by baclns-codegen from pendulum.toml — do not edit"));
    assert!(code.contains("k2: 3.0,"), "{code}");
    let (p0, j0) = (mtime(&pendulum), mtime(&jerk));

    // 2. Nothing changed: every artifact is fresh and no generated file was touched.
    let second = crate_.build_ok();
    assert!(
        second.fresh.iter().all(|(_, fresh)| *fresh),
        "a rebuild without changes rebuilt {:?}\n{}",
        second.fresh,
        second.stderr
    );
    assert_eq!(second.out_dir, first.out_dir);
    assert_eq!((mtime(&pendulum), mtime(&jerk)), (p0, j0));

    // 3. A changed gain: the pendulum controller is regenerated and the library rebuilt;
    //    the jerk controller's file keeps its modification time.
    crate_.edit(
        "controllers/pendulum.toml",
        "gains = [2.0, 3.0]",
        "gains = [2.0, 4.0]",
    );
    let third = crate_.build_ok();
    assert!(
        !third.lib_fresh(),
        "the library was not rebuilt\n{}",
        third.stderr
    );
    let code = std::fs::read_to_string(third.out("pendulum.rs")).unwrap();
    assert!(code.contains("k2: 4.0,"), "{code}");
    assert!(mtime(&third.out("pendulum.rs")) > p0);
    assert_eq!(mtime(&third.out("jerk_tracking.rs")), j0);

    // 4. A bad expression: the build fails with the command line's message.
    crate_.edit("controllers/pendulum.toml", "sin(theta)", "sin(theta))");
    let bad = std::fs::read_to_string(crate_.path("controllers/pendulum.toml")).unwrap();
    let expected = System::from_str(&bad, Path::new("controllers/pendulum.toml"))
        .expect_err("the edit makes the file invalid")
        .to_string();
    assert!(
        expected.starts_with("controllers/pendulum.toml: dynamics.omega, column "),
        "{expected}"
    );
    let out = crate_.build();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "the build passed with a bad system file"
    );
    assert!(
        stderr.contains(&format!("Error: {expected}")),
        "expected `Error: {expected}` in:\n{stderr}"
    );

    // 5. Fixed again: the next build passes (the failed script still asked Cargo to watch
    //    the file, so it reruns).
    crate_.edit("controllers/pendulum.toml", "sin(theta))", "sin(theta)");
    let fixed = crate_.build_ok();
    assert!(std::fs::read_to_string(fixed.out("pendulum.rs"))
        .unwrap()
        .contains("k2: 4.0,"));
}
