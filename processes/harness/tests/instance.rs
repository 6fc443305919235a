//! Instances on real iceoryx2 shared memory: the longest name works, files
//! are owner-only, one instance's clean-up never touches another's, and an
//! instance is held by one set at a time.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use pico_harness::{Instance, InstanceError, Node, NodeArgs};
use pico_ipc_types::topics;
use std::os::unix::fs::MetadataExt;

fn unique(tag: &str, len: usize) -> String {
    let mut name = format!("{tag}{}", std::process::id());
    while name.len() < len {
        name.push('y');
    }
    name.truncate(len);
    name
}

#[test]
fn the_longest_name_works_and_its_files_are_owner_only() {
    let max = Instance::max_name_len();
    let name = unique("L", max);
    assert_eq!(name.len(), max);
    let instance = Instance::new(&name).unwrap();
    {
        let mut node = Node::new(&NodeArgs::for_tests(&name, "longest"), topics::roles::OTHER)
            .unwrap_or_else(|e| panic!("a {max}-character name: {e}"));
        let mut publisher = node.publisher(&topics::ODOMETRY).unwrap();
        let mut subscriber = node.subscribe(&topics::ODOMETRY).unwrap();
        publisher.publish(Default::default()).unwrap();
        assert!(subscriber.receive().unwrap().is_some());
        let entries = instance.shm_entries();
        assert!(!entries.is_empty());
        for e in &entries {
            let mode = std::fs::metadata(format!("/dev/shm/{e}")).unwrap().mode() & 0o777;
            assert_eq!(mode & 0o077, 0, "/dev/shm/{e} has mode {mode:o}");
        }
        let root = instance.root_dir();
        let mode = std::fs::metadata(&root).unwrap().mode() & 0o777;
        assert_eq!(mode, 0o700, "{}", root.display());
        let base = std::fs::metadata(Instance::base_dir()).unwrap().mode() & 0o777;
        assert_eq!(base, 0o700);
    }
    instance.remove_leftovers().unwrap();
    assert!(instance.shm_entries().is_empty());
}

#[test]
fn one_instance_s_clean_up_leaves_a_similar_name_alone() {
    let q = unique("q", 10);
    let qx = format!("{q}_x");
    let other = Instance::new(&qx).unwrap();
    let _node = Node::new(&NodeArgs::for_tests(&qx, "other"), topics::roles::OTHER).unwrap();
    let before = other.shm_entries();
    assert!(!before.is_empty());
    // A set in `q` that ends cleans its own instance only.
    let mine = Instance::new(&q).unwrap();
    drop(Node::new(&NodeArgs::for_tests(&q, "mine"), topics::roles::OTHER).unwrap());
    mine.remove_leftovers().unwrap();
    assert_eq!(other.shm_entries(), before);
    assert!(other.root_dir().is_dir());
    drop(_node);
    other.remove_leftovers().unwrap();
}

#[test]
fn an_instance_is_held_by_one_set_at_a_time() {
    let name = unique("k", 12);
    let instance = Instance::new(&name).unwrap();
    let lock = instance.lock().unwrap();
    assert!(instance.is_locked());
    // A second holder, as another process would be, is refused at once.
    assert!(matches!(instance.lock(), Err(InstanceError::Locked(n)) if n == name));
    drop(lock);
    assert!(!instance.is_locked());
    let again = instance.lock().unwrap();
    drop(again);
    instance.remove_leftovers().unwrap();
}

#[test]
fn a_link_in_place_of_the_instance_directory_is_refused() {
    let name = unique("s", 12);
    let instance = Instance::new(&name).unwrap();
    let victim = tempfile::tempdir().unwrap();
    instance.prepare().unwrap();
    std::fs::remove_dir(instance.root_dir()).unwrap();
    std::os::unix::fs::symlink(victim.path(), instance.root_dir()).unwrap();
    let e = instance.lock().unwrap_err();
    assert!(e.to_string().contains("symbolic link"), "{e}");
    let e = instance
        .write_file("set.json", b"{}")
        .unwrap_err()
        .to_string();
    assert!(e.contains("symbolic link"), "{e}");
    assert_eq!(std::fs::read_dir(victim.path()).unwrap().count(), 0);
    // Clean-up removes the link, never what it points at.
    instance.remove_leftovers().unwrap();
    std::fs::remove_file(instance.root_dir()).unwrap();
    assert!(victim.path().is_dir());
}
