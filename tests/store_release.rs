//! What an interrupted run releases before it exits (`Store::release_own`). A test binary of
//! its own: the release is for the rest of the process, so it must not share one with tests
//! that still create temp dirs and leases.

use arlpipe::pipeline::lease::{self, Acquire};
use arlpipe::pipeline::{Store, StageKey};
use std::time::Duration;

#[test]
fn after_release_own_nothing_of_this_process_is_left_and_no_temp_dir_or_lease_is_created() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(dir.path()).unwrap();
    let ttl = Duration::from_secs(30);
    let held = StageKey([7; 32]);
    let Ok(Acquire::Got(lease)) = lease::acquire(&store.lease_dir(), &held, ttl) else { panic!("lease not taken") };
    let staging = store.staging(&held).unwrap();
    std::fs::write(staging.join("half.bin"), [1u8; 8]).unwrap();
    // A heartbeat half-written by a process that died (beyond pid_max): the cleaning knows it.
    let beat = store.lease_dir().join(format!("{}.beat.4194305.0.tmp", held.hex()));
    std::fs::write(&beat, b"{}").unwrap();

    assert_eq!(store.release_own(), 2, "this process's temp dir and lease");
    assert!(!staging.exists() && !lease.path().exists());
    // A worker thread that had not yet started its stage: refused, and nothing appears.
    let late = StageKey([8; 32]);
    assert!(store.staging(&late).is_err());
    let refused = lease::acquire(&store.lease_dir(), &late, ttl).unwrap_err();
    assert_eq!(refused.kind(), std::io::ErrorKind::Interrupted);
    // The heartbeat of the lease still held in memory does not bring its file back.
    lease.heartbeat();
    assert!(!lease.path().exists());
    let tmp: Vec<_> = std::fs::read_dir(dir.path().join("tmp")).unwrap().collect();
    assert!(tmp.is_empty(), "{tmp:?}");

    assert_eq!(store.clean_stale_temps(), 1, "the dead process's heartbeat file");
    let leases: Vec<_> = std::fs::read_dir(store.lease_dir()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(leases.is_empty(), "{leases:?}");
}
