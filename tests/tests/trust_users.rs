//! Another local user can neither read, break nor hijack a set (issue 19,
//! items 2, 5 and 11): a real second user, created and removed here, plants
//! links and shared memory, and asks for the set. Needs root; skipped with a
//! message otherwise.
#![allow(clippy::unwrap_used, clippy::expect_used)] // failed expectations are failed tests
#![allow(clippy::print_stderr)] // a skipped test and a measured figure say so

use pico_tests::{bin, fresh_instance, status, status_and_text, stop, up, workspace};
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::Path;
use std::process::Command;

/// A local user made for this test and removed after it.
struct OtherUser {
    name: String,
    uid: u32,
}

impl OtherUser {
    fn create() -> Option<Self> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            pico_tests::cannot_run_here("creating a second user needs root");
            return None;
        }
        let name = format!("picot{}", std::process::id() % 100_000);
        let made = Command::new("useradd")
            .args(["--no-create-home", "--shell", "/usr/sbin/nologin", &name])
            .status();
        if !made.is_ok_and(|s| s.success()) {
            pico_tests::cannot_run_here("useradd failed");
            return None;
        }
        let out = Command::new("id").args(["-u", &name]).output().unwrap();
        let uid = String::from_utf8_lossy(&out.stdout).trim().parse().unwrap();
        Some(Self { name, uid })
    }

    /// Runs `cmd args` as this user: (status, stdout + stderr).
    fn run(&self, cmd: &str, args: &[&str], env: &[(&str, &str)]) -> (Option<i32>, String) {
        let out = Command::new("setpriv")
            .args([
                &format!("--reuid={}", self.uid),
                &format!("--regid={}", self.uid),
                "--clear-groups",
                "--",
                cmd,
            ])
            .args(args)
            .envs(env.iter().copied())
            .output()
            .unwrap();
        status_and_text(&out)
    }
}

impl Drop for OtherUser {
    fn drop(&mut self) {
        let _ = Command::new("userdel").arg(&self.name).status();
    }
}

/// `pico` run as root with `TMPDIR` set (so its instances live there), in
/// a scratch folder of its own (a run's default output goes below it).
fn pico_with_tmp(tmp: &Path, args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(bin("pico"))
        .arg("--config-dir")
        .arg(workspace().join("config"))
        .args(args)
        .current_dir(tmp)
        .env("TMPDIR", tmp)
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    status_and_text(&out)
}

#[test]
fn another_user_cannot_plant_links_memory_or_reach_a_set() {
    let Some(other) = OtherUser::create() else {
        return;
    };
    let scenario = workspace().join("config/scenarios/hospital-2019-open.toml");
    let scenario = scenario.to_str().unwrap();
    let victim_dir = tempfile::tempdir().unwrap();
    let victim = victim_dir.path().join("victim");
    std::fs::write(&victim, "keep me").unwrap();
    // A /tmp of our own: sticky and writable by everyone, like /tmp.
    let tmp = tempfile::Builder::new()
        .prefix("pt")
        .tempdir_in("/tmp")
        .unwrap();
    std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o1777)).unwrap();
    let base = tmp.path().join("pico-0");
    let base_s = base.to_str().unwrap();

    // 1. The other user puts a link where root's base directory goes.
    let (code, out) = other.run(
        "ln",
        &["-s", victim_dir.path().to_str().unwrap(), base_s],
        &[],
    );
    assert_eq!(code, Some(0), "{out}");
    let (code, out) = pico_with_tmp(
        tmp.path(),
        &["run", scenario, "--cabinets", "0", "--instance", "p5"],
    );
    assert_eq!(code, Some(2), "{out}");
    assert!(out.contains("symbolic link"), "{out}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    assert_eq!(
        std::fs::read_dir(victim_dir.path()).unwrap().count(),
        1,
        "nothing written through the link"
    );
    std::fs::remove_file(&base).unwrap();

    // 2. … or a directory of their own there.
    let (code, out) = other.run("mkdir", &["-m", "0777", base_s], &[]);
    assert_eq!(code, Some(0), "{out}");
    let (code, out) = pico_with_tmp(
        tmp.path(),
        &["run", scenario, "--cabinets", "0", "--instance", "p5"],
    );
    assert_eq!(code, Some(2), "refused as bad input: {out}");
    assert!(
        out.contains(&format!("belongs to uid {}", other.uid)),
        "{out}"
    );
    std::fs::remove_dir(&base).unwrap();

    // 3. Once root's base exists, the other user cannot enter it at all.
    let (code, out) = pico_with_tmp(
        tmp.path(),
        &["run", scenario, "--cabinets", "0", "--instance", "p5"],
    );
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(std::fs::metadata(&base).unwrap().mode() & 0o777, 0o700);
    let (code, out) = other.run(
        "ln",
        &["-s", victim.to_str().unwrap(), &format!("{base_s}/p5")],
        &[],
    );
    assert_ne!(code, Some(0), "a link inside root's base: {out}");

    // 4. Shared memory planted under an instance's prefix is refused.
    let planted = format!("/dev/shm/pico_q{}.iceoryx2.global_mgmt", std::process::id());
    let (code, out) = other.run("touch", &[&planted], &[]);
    assert_eq!(code, Some(0), "{out}");
    let instance = format!("q{}", std::process::id());
    let (code, out) = pico_with_tmp(
        tmp.path(),
        &["run", scenario, "--cabinets", "0", "--instance", &instance],
    );
    let _ = std::fs::remove_file(&planted);
    assert_eq!(code, Some(2), "refused as bad input: {out}");
    assert!(
        out.contains(&format!("belongs to uid {}", other.uid)),
        "{out}"
    );

    // 5. A running set's memory is its owner's alone, and the other user is
    //    told so rather than that nothing runs.
    let instance = fresh_instance("users");
    let set = up("hospital", &instance);
    let inst = pico_harness::Instance::new(&instance).unwrap();
    let entries = inst.shm_entries();
    assert!(
        entries.iter().any(|e| e.ends_with("global_mgmt")),
        "{entries:?}"
    );
    for e in &entries {
        let path = format!("/dev/shm/{e}");
        // A short-lived client's connection may be gone by now.
        let Ok(meta) = std::fs::metadata(&path) else {
            continue;
        };
        assert_eq!(meta.mode() & 0o077, 0, "{path}");
        let (code, _) = other.run(
            "dd",
            &[
                "if=/dev/zero",
                &format!("of={path}"),
                "bs=16",
                "count=1",
                // nocreat: a short-lived segment (a `pico status` client's
                // connection) that vanished meanwhile is not recreated.
                "conv=notrunc,nocreat",
            ],
            &[],
        );
        assert_ne!(code, Some(0), "the other user wrote into {path}");
    }
    let (code, out) = other.run(
        bin("pico").to_str().unwrap(),
        &["status", "--instance", &instance],
        &[],
    );
    assert_ne!(code, Some(0), "{out}");
    assert!(out.contains("permission denied"), "{out}");
    assert!(status(&instance).any_running(), "the set still runs");
    stop(&instance, set);
}
